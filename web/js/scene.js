// The camera views of Fig. 4, drawn with three.js from one displayed state (pose + marks):
//  - inboard: a perspective from the bow camera (body x forward), seabed with a grid texture,
//    the marks as posts with buoys at the working depth, fog and a water-column gradient as
//    horizon and depth cues;
//  - external: a fixed camera above and behind the mission area that sees the vehicle model and
//    every mark.
// Frames: NED on the wire (x north, y east, z down); three.js here is X = east, Y = up,
// Z = south, so a NED vector (x, y, z) is (y, -z, -x). The same change of basis C turns the
// body frame (x fwd, y stbd, z down) into three's camera frame (-Z fwd, +X right, +Y up), so the
// camera's world rotation is C R_nb C^T.
import * as THREE from '../vendor/three-0.187.0/three.module.min.js';  // a relative path: this module also runs in a worker, where import maps do not apply
import { hasMovingTarget } from './tracking.js';

// a 2D canvas for textures, on the page or in a worker
function canvas2d(w, hgt) {
  if (typeof document !== 'undefined') {
    const c = document.createElement('canvas');
    c.width = w; c.height = hgt;
    return c;
  }
  return new OffscreenCanvas(w, hgt);
}

export const SEABED_BELOW = 3.0;       // seabed this far below the working depth [m] (display only)
export const BOW_OFFSET = [0.24, 0, 0.02];  // camera position in the body frame [m]
export const EXTERNAL_MODEL_SCALE = 4;      // the vehicle drawn larger in the external view (stated in the HUD)
const INBOARD_FOV = 58;   // vertical field of view [deg]
const EXTERNAL_FOV = 45;
const EXTERNAL_MARK_SCALE = 2;  // buoys and numbers drawn larger in the external view (not the reach rings)
const DEG = Math.PI / 180;

const nedToThree = (x, y, z) => new THREE.Vector3(y, -z, -x);

// R_nb (zyx Euler) in three's basis: C R C^T, with C = [[0,1,0],[0,0,-1],[-1,0,0]]
function bodyQuaternion(phi, theta, psi) {
  const cph = Math.cos(phi), sph = Math.sin(phi), cth = Math.cos(theta), sth = Math.sin(theta), cps = Math.cos(psi), sps = Math.sin(psi);
  const R = [
    [cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * cph * sth],
    [sps * cth, cps * cph + sph * sth * sps, -cps * sph + sth * sps * cph],
    [-sth, cth * sph, cth * cph],
  ];
  const C = [[0, 1, 0], [0, 0, -1], [-1, 0, 0]];
  const mul = (A, B) => A.map((r, i) => B[0].map((_, j) => r.reduce((s, _v, k) => s + A[i][k] * B[k][j], 0)));
  const Ct = [[0, 0, -1], [1, 0, 0], [0, -1, 0]];
  const M = mul(mul(C, R), Ct);
  const m4 = new THREE.Matrix4().set(
    M[0][0], M[0][1], M[0][2], 0,
    M[1][0], M[1][1], M[1][2], 0,
    M[2][0], M[2][1], M[2][2], 0,
    0, 0, 0, 1);
  return new THREE.Quaternion().setFromRotationMatrix(m4);
}

function seabedTexture(maxAniso) {
  // one tile = 10 m: fine lines every metre, a strong line every 5 m, sandy noise between
  const n = 512, c = canvas2d(n, n);
  const g = c.getContext('2d');
  g.fillStyle = '#6f6a52';
  g.fillRect(0, 0, n, n);
  let seed = 7;
  const rnd = () => ((seed = (seed * 16807) % 2147483647) / 2147483647);
  for (let i = 0; i < 9000; i++) {
    const v = 80 + Math.floor(rnd() * 70);
    g.fillStyle = `rgba(${v + 20},${v + 14},${v - 10},${0.25 + rnd() * 0.35})`;
    const s = 1 + rnd() * 4;
    g.fillRect(rnd() * n, rnd() * n, s, s);
  }
  for (let i = 0; i <= 10; i++) {
    const p = (i * n) / 10;
    g.strokeStyle = i % 5 === 0 ? 'rgba(20,24,22,0.75)' : 'rgba(30,34,30,0.38)';
    g.lineWidth = i % 5 === 0 ? 5 : 2;
    g.beginPath(); g.moveTo(p, 0); g.lineTo(p, n); g.stroke();
    g.beginPath(); g.moveTo(0, p); g.lineTo(n, p); g.stroke();
  }
  const t = new THREE.CanvasTexture(c);
  t.wrapS = t.wrapT = THREE.RepeatWrapping;
  t.anisotropy = maxAniso;
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
}

function labelSprite(text) {
  const c = canvas2d(128, 128);
  const g = c.getContext('2d');
  g.fillStyle = 'rgba(5,15,22,0.8)';
  g.beginPath(); g.arc(64, 64, 54, 0, 2 * Math.PI); g.fill();
  g.strokeStyle = '#ffffff'; g.lineWidth = 6; g.stroke();
  g.fillStyle = '#ffffff';
  g.font = 'bold 64px sans-serif'; g.textAlign = 'center'; g.textBaseline = 'middle';
  g.fillText(text, 64, 68);
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: t, depthWrite: false, fog: true }));
  return s;
}

function waterColumn() {
  // a large sphere around the scene: light from the surface above, dark below the horizon
  const geo = new THREE.SphereGeometry(900, 32, 16);
  const top = new THREE.Color('#3b8ea6'), mid = new THREE.Color('#0f4a5a'), bot = new THREE.Color('#04161d');
  const colors = [];
  const pos = geo.attributes.position;
  for (let i = 0; i < pos.count; i++) {
    const yN = pos.getY(i) / 900;
    const c = yN > 0 ? mid.clone().lerp(top, Math.pow(yN, 0.7)) : mid.clone().lerp(bot, Math.pow(-yN, 0.5));
    colors.push(c.r, c.g, c.b);
  }
  geo.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
  return new THREE.Mesh(geo, new THREE.MeshBasicMaterial({ vertexColors: true, side: THREE.BackSide, fog: false, depthWrite: false }));
}

// a BlueROV2-Heavy-like model built in three's body convention (-Z forward, +X starboard, +Y up)
function vehicleModel() {
  const g = new THREE.Group();
  const frame = new THREE.MeshStandardMaterial({ color: '#1e2328', roughness: 0.7 });
  const float = new THREE.MeshStandardMaterial({ color: '#2f6fd6', roughness: 0.5 });
  const tube = new THREE.MeshStandardMaterial({ color: '#c9ced3', metalness: 0.4, roughness: 0.35 });
  const nose = new THREE.MeshStandardMaterial({ color: '#ff9a2e', emissive: '#803c00', roughness: 0.4 });
  const L = 0.457, W = 0.575, H = 0.254;
  for (const sx of [-1, 1]) {
    const side = new THREE.Mesh(new THREE.BoxGeometry(0.02, H, L), frame);
    side.position.set(sx * (W / 2 - 0.01), 0, 0);
    g.add(side);
  }
  const top = new THREE.Mesh(new THREE.BoxGeometry(W - 0.06, 0.07, L * 0.9), float);
  top.position.set(0, H / 2 - 0.035, 0);
  g.add(top);
  const body = new THREE.Mesh(new THREE.CylinderGeometry(0.05, 0.05, L * 0.95, 16), tube);
  body.rotation.x = Math.PI / 2;
  body.position.set(0, -0.03, 0);
  g.add(body);
  const dome = new THREE.Mesh(new THREE.SphereGeometry(0.05, 16, 8, 0, 2 * Math.PI, 0, Math.PI / 2), nose);
  dome.rotation.x = -Math.PI / 2;
  dome.position.set(0, -0.03, -L * 0.475);
  g.add(dome);
  const thr = new THREE.MeshStandardMaterial({ color: '#111416', roughness: 0.6 });
  for (const [x, z] of [[-0.2, -0.17], [0.2, -0.17], [-0.2, 0.17], [0.2, 0.17]]) {
    const t = new THREE.Mesh(new THREE.CylinderGeometry(0.045, 0.045, 0.06, 12), thr);
    t.position.set(x, 0.02, z);
    g.add(t);
  }
  // heading arrow above the model so the direction reads from far away
  const arrow = new THREE.Mesh(new THREE.ConeGeometry(0.06, 0.2, 12), nose);
  arrow.rotation.x = -Math.PI / 2;
  arrow.position.set(0, H / 2 + 0.05, -L * 0.5);
  g.add(arrow);
  return g;
}

function pathRibbon(path, y, width, material) {
  const pos = [];
  for (let i = 0; i + 1 < path.length; i++) {
    const [x0, y0] = path[i], [x1, y1] = path[i + 1];
    const a = nedToThree(x0, y0, 0), b = nedToThree(x1, y1, 0);
    const d = new THREE.Vector3().subVectors(b, a);
    if (d.lengthSq() < 1e-8) continue;
    const nrm = new THREE.Vector3(-d.z, 0, d.x).normalize().multiplyScalar(width / 2);
    const p = [a.clone().add(nrm), a.clone().sub(nrm), b.clone().add(nrm), b.clone().sub(nrm)];
    for (const q of [p[0], p[1], p[2], p[2], p[1], p[3]]) pos.push(q.x, y, q.z);
  }
  const geo = new THREE.BufferGeometry();
  geo.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  return new THREE.Mesh(geo, material);
}

export const REFERENCE_COLOR = '#e040fb';  // the tracked reference (pacer / target): magenta, unlike the marks

// an arrow in the horizontal plane pointing along three's -Z (body forward), length L
function arrowShape(L) {
  const sh = new THREE.Shape();
  sh.moveTo(0, L * 0.5);            // the tip (shape y maps to -Z below)
  sh.lineTo(L * 0.32, -L * 0.5);
  sh.lineTo(0, -L * 0.25);
  sh.lineTo(-L * 0.32, -L * 0.5);
  sh.closePath();
  const geo = new THREE.ShapeGeometry(sh);
  geo.rotateX(-Math.PI / 2);  // shape plane XY -> XZ, shape +y -> -Z
  return geo;
}

// the tracked reference: a sphere at the point itself (the working depth), a ring and a heading
// arrow on a plate 0.6 m below it (seen from above also from the bow camera at the same depth),
// and a pole down to the seabed; the group's rotation.y is the heading
function referenceModel(poleLength) {
  const g = new THREE.Group();
  const mat = new THREE.MeshBasicMaterial({ color: REFERENCE_COLOR, transparent: true, opacity: 0.85, side: THREE.DoubleSide, depthWrite: false, fog: true });
  const plate = new THREE.Group();
  plate.position.y = -0.6;
  const ring = new THREE.Mesh(new THREE.RingGeometry(0.42, 0.5, 48), mat);
  ring.rotation.x = -Math.PI / 2;
  const arrow = new THREE.Mesh(arrowShape(0.8), mat);
  arrow.position.y = 0.01;
  plate.add(ring, arrow);
  const pole = new THREE.Mesh(new THREE.CylinderGeometry(0.025, 0.025, poleLength, 8), mat);
  pole.position.y = -poleLength / 2;
  const ball = new THREE.Mesh(new THREE.SphereGeometry(0.15, 16, 10), mat);
  g.add(plate, pole, ball);
  g.userData.parts = { plate, ball };
  return g;
}

function referenceShadow() {
  const mat = new THREE.MeshBasicMaterial({ color: REFERENCE_COLOR, transparent: true, opacity: 0.45, side: THREE.DoubleSide, depthWrite: false, fog: true });
  return new THREE.Mesh(arrowShape(1.6), mat);
}

// the GPU the browser draws with; software renderers (SwiftShader, llvmpipe) are slow
export function rendererInfo() {
  try {
    const gl = canvas2d(1, 1).getContext('webgl2') || canvas2d(1, 1).getContext('webgl');
    if (!gl) return { webgl: false, software: true, name: 'none' };
    const ext = gl.getExtension('WEBGL_debug_renderer_info');
    const name = String(ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
    return { webgl: true, software: /swiftshader|llvmpipe|softpipe|software|basic render/i.test(name), name };
  } catch { return { webgl: false, software: true, name: 'none' }; }
}

export function webglAvailable() {
  try {
    const c = canvas2d(1, 1);
    return !!(c.getContext('webgl2') || c.getContext('webgl'));
  } catch { return false; }
}

export class RovScene {
  // scenario: the hello message's scenario (marks, path, depth, reach_radius, camera)
  // canvas: an HTMLCanvasElement or an OffscreenCanvas; size: {width, height, dpr, software}
  // (CSS pixels, device pixel ratio, whether the GPU is a software renderer)
  constructor(canvas, scenario, size = { width: 640, height: 360, dpr: 1, software: false }) {
    this.canvas = canvas;
    // multisampling costs too much on a software renderer
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !size.software, powerPreference: 'high-performance' });
    this.size = size;
    this.scale = Math.min(size.dpr || 1, 2);  // pixel ratio in use; lowered when frames are slow
    this.renderer.setPixelRatio(this.scale);
    this.renderer.outputColorSpace = THREE.SRGBColorSpace;
    this.scene = new THREE.Scene();
    this.fogColor = new THREE.Color('#0f4a5a');
    this.scene.fog = new THREE.Fog(this.fogColor, 4, 60);
    this.scene.add(waterColumn());
    this.scene.add(new THREE.HemisphereLight('#bfefff', '#2a2a1c', 1.6));
    const sun = new THREE.DirectionalLight('#ffffff', 1.2);
    sun.position.set(10, 40, 5);
    this.scene.add(sun);

    this.depth = Number.isFinite(scenario.depth) ? scenario.depth : 5;
    this.seabedY = -(this.depth + SEABED_BELOW);
    this.reach = Number.isFinite(scenario.reach_radius) ? scenario.reach_radius : 0.5;
    this.marks = (scenario.marks || []).map((m, i) => ({ i, x: m.x, y: m.y }));
    this.path = scenario.path || [];

    // extent of the mission in NED
    const pts = [...this.marks.map((m) => [m.x, m.y]), ...this.path];
    if (!pts.length) pts.push([0, 0]);
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    this.bounds = { x0: Math.min(...xs), x1: Math.max(...xs), y0: Math.min(...ys), y1: Math.max(...ys) };

    // seabed
    const bedSize = Math.max(this.bounds.x1 - this.bounds.x0, this.bounds.y1 - this.bounds.y0) + 400;
    const tex = seabedTexture(this.renderer.capabilities.getMaxAnisotropy());
    tex.repeat.set(bedSize / 10, bedSize / 10);
    const bed = new THREE.Mesh(new THREE.PlaneGeometry(bedSize, bedSize), new THREE.MeshBasicMaterial({ map: tex }));
    bed.rotation.x = -Math.PI / 2;
    const cN = (this.bounds.x0 + this.bounds.x1) / 2, cE = (this.bounds.y0 + this.bounds.y1) / 2;
    bed.position.copy(nedToThree(cN, cE, this.depth + SEABED_BELOW));
    // keep the grid anchored to NED metres: offset the texture by the plane's corner
    tex.offset.set(((cE - bedSize / 2) / 10) % 1, ((cN - bedSize / 2) / 10) % 1);
    this.scene.add(bed);

    // the intended path on the seabed
    if (this.path.length > 1) {
      const mat = new THREE.MeshBasicMaterial({ color: '#e9f4f7', transparent: true, opacity: 0.5, depthWrite: false, fog: true, side: THREE.DoubleSide });
      this.scene.add(pathRibbon(this.path, this.seabedY + 0.03, 0.25, mat));
    }

    // marks: post from the seabed to the working depth, buoy, number, reach ring
    this.markMats = {
      next: new THREE.MeshStandardMaterial({ color: '#ff8a1f', emissive: '#a54500', roughness: 0.4 }),
      ahead: new THREE.MeshStandardMaterial({ color: '#f2d04b', emissive: '#4d3d00', roughness: 0.45 }),
      reached: new THREE.MeshStandardMaterial({ color: '#5f8f72', emissive: '#0c2015', roughness: 0.6 }),
    };
    const postMat = new THREE.MeshStandardMaterial({ color: '#d8d8d0', roughness: 0.6 });
    const ringMat = new THREE.MeshBasicMaterial({ color: '#ffffff', transparent: true, opacity: 0.35, side: THREE.DoubleSide, depthWrite: false });
    const postH = SEABED_BELOW - 0.3;
    this.markObjs = this.marks.map((m) => {
      const grp = new THREE.Group();
      const base = nedToThree(m.x, m.y, this.depth);
      grp.position.copy(base);
      const post = new THREE.Mesh(new THREE.CylinderGeometry(0.05, 0.07, postH, 10), postMat);
      post.position.y = -0.3 - postH / 2;
      grp.add(post);
      const buoy = new THREE.Mesh(new THREE.SphereGeometry(0.32, 20, 14), this.markMats.ahead);
      buoy.position.y = -0.3;
      grp.add(buoy);
      const label = labelSprite(String(m.i + 1));
      label.scale.set(0.55, 0.55, 0.55);
      label.position.y = 0.25;
      grp.add(label);
      const ring = new THREE.Mesh(new THREE.RingGeometry(Math.max(0.05, this.reach - 0.04), this.reach, 48), ringMat);
      ring.rotation.x = -Math.PI / 2;
      ring.position.y = -0.3;
      grp.add(ring);
      this.scene.add(grp);
      return { grp, buoy, label };
    });

    // the reference the identification assumes the person tracks (frames' `target`, the
    // intended point eta_h,r(t_sim) with its heading): on a path of marks the pacer moving
    // along the path at the cruise speed, on a random path or a multisine mission the target. Drawn in magenta, unlike
    // any mark: a ring with a heading arrow at the working depth, a pole down to the seabed
    // (visible from afar in the inboard view) and the arrow's shadow on the seabed.
    this.mission = scenario.mission || (this.marks.length ? 'marks' : 'random');
    this.reference = null;
    if (this.mission !== 'open_loop') this.reference = referenceModel(postH + 0.3);
    if (this.reference) {
      this.reference.visible = false;
      this.scene.add(this.reference);
      this.referenceShadow = referenceShadow();
      this.referenceShadow.visible = false;
      this.scene.add(this.referenceShadow);
    }
    this.target = this.reference;  // the older name (random missions)
    this.shownReference = null;     // {x, y, psi_deg} as drawn (NED), for the page and its tests

    // vehicle (external view only), its shadow and a plumb line to the seabed
    this.vehicle = vehicleModel();
    this.vehicle.scale.setScalar(EXTERNAL_MODEL_SCALE);
    this.scene.add(this.vehicle);
    this.shadow = new THREE.Mesh(new THREE.CircleGeometry(0.45 * EXTERNAL_MODEL_SCALE, 32),
      new THREE.MeshBasicMaterial({ color: '#000000', transparent: true, opacity: 0.35, depthWrite: false }));
    this.shadow.rotation.x = -Math.PI / 2;
    this.scene.add(this.shadow);
    const plumbGeo = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0), new THREE.Vector3(0, -1, 0)]);
    this.plumb = new THREE.Line(plumbGeo, new THREE.LineBasicMaterial({ color: '#ffffff', transparent: true, opacity: 0.5 }));
    this.scene.add(this.plumb);

    this.inboardCam = new THREE.PerspectiveCamera(INBOARD_FOV, 16 / 9, 0.05, 1200);
    this.externalCam = new THREE.PerspectiveCamera(EXTERNAL_FOV, 16 / 9, 0.5, 2000);
    this.placeExternalCamera();
    this.setCamera(scenario.camera === 'external' ? 'external' : 'inboard');
    this.resize(size);
  }

  // fixed, above and behind the start, looking at the middle of the mission; the distance is
  // the smallest that keeps the whole area (plus a margin) inside the picture at this aspect
  placeExternalCamera() {
    const b = this.bounds, margin = 3;
    const cN = (b.x0 + b.x1) / 2, cE = (b.y0 + b.y1) / 2;
    const start = this.marks[0] || (this.path[0] ? { x: this.path[0][0], y: this.path[0][1] } : { x: cN - 1, y: cE });
    let dN = start.x - cN, dE = start.y - cE;
    const len = Math.hypot(dN, dE) || 1;
    dN /= len; dE /= len;
    const elev = 55 * DEG;
    const target = nedToThree(cN, cE, this.depth);
    const corners = [[b.x0 - margin, b.y0 - margin], [b.x0 - margin, b.y1 + margin], [b.x1 + margin, b.y0 - margin], [b.x1 + margin, b.y1 + margin]]
      .map(([n, e]) => nedToThree(n, e, this.depth));
    const cam = this.externalCam;
    const place = (dist) => {
      cam.position.copy(nedToThree(cN + dN * dist * Math.cos(elev), cE + dE * dist * Math.cos(elev), this.depth - dist * Math.sin(elev)));
      cam.lookAt(target);
      cam.updateMatrixWorld();
      cam.updateProjectionMatrix();
    };
    const fits = () => corners.every((c) => { const p = c.clone().project(cam); return Math.abs(p.x) <= 0.96 && Math.abs(p.y) <= 0.96 && p.z < 1; });
    let lo = 2, hi = 2000;
    for (let i = 0; i < 40; i++) { const mid = (lo + hi) / 2; place(mid); if (fits()) hi = mid; else lo = mid; }
    place(hi);
  }

  setCamera(mode) {
    this.mode = mode === 'external' ? 'external' : 'inboard';
    this.camera = this.mode === 'external' ? this.externalCam : this.inboardCam;
    // the external camera looks from far away: thinner water so the whole area stays visible
    this.scene.fog.near = this.mode === 'external' ? 60 : 4;
    this.scene.fog.far = this.mode === 'external' ? 260 : 60;
    this.vehicle.visible = this.shadow.visible = this.plumb.visible = this.mode === 'external';
    const k = this.mode === 'external' ? EXTERNAL_MARK_SCALE : 1;
    for (const o of this.markObjs) { o.buoy.scale.setScalar(k); o.label.scale.setScalar(0.55 * k); o.label.position.y = -0.3 + 0.55 * k; }
    if (this.reference) {
      // larger from the external camera's distance (the pole keeps its length)
      const r = this.mode === 'external' ? 2.5 : 1;
      for (const part of Object.values(this.reference.userData.parts)) part.scale.setScalar(r);
      this.referenceShadow.scale.setScalar(this.mode === 'external' ? 2 : 1);
    }
  }

  resize(size = this.size) {
    this.size = size;
    const w = Math.max(1, size.width), hgt = Math.max(1, size.height);
    this.renderer.setPixelRatio(this.scale);
    this.renderer.setSize(w, hgt, false);
    for (const c of [this.inboardCam, this.externalCam]) { c.aspect = w / hgt; c.updateProjectionMatrix(); }
    this.placeExternalCamera();
  }

  // state: {pose: {x, y, z, phi_deg, theta_deg, psi_deg}, marks: [{i, reached}]}
  render(state) {
    if (state) {
      const p = state.pose;
      const q = bodyQuaternion(p.phi_deg * DEG, p.theta_deg * DEG, p.psi_deg * DEG);
      const pos = nedToThree(p.x, p.y, p.z);
      const bow = new THREE.Vector3(BOW_OFFSET[1], -BOW_OFFSET[2], -BOW_OFFSET[0]).applyQuaternion(q);
      this.inboardCam.position.copy(pos).add(bow);
      this.inboardCam.quaternion.copy(q);
      this.vehicle.position.copy(pos);
      this.vehicle.quaternion.copy(q);
      this.shadow.position.set(pos.x, this.seabedY + 0.02, pos.z);
      this.plumb.position.copy(pos);
      this.plumb.scale.set(1, pos.y - this.seabedY, 1);
      if (this.reference) {
        // the frame's target; a server before `target` sent the random mission's one mark
        const m = state.target || (hasMovingTarget(this.mission) ? (state.marks || [])[0] : null);
        this.reference.visible = this.referenceShadow.visible = !!m;
        if (m) {
          const psi = Number.isFinite(m.psi_deg) ? m.psi_deg : 0;
          this.reference.position.copy(nedToThree(m.x, m.y, this.depth));
          this.reference.rotation.set(0, -psi * DEG, 0);  // NED heading psi (clockwise from north) about three's +Y
          this.referenceShadow.position.copy(nedToThree(m.x, m.y, this.depth + SEABED_BELOW - 0.04));
          this.referenceShadow.rotation.set(0, -psi * DEG, 0);
          this.shownReference = { x: m.x, y: m.y, psi_deg: psi };
        } else {
          this.shownReference = null;
        }
      }
      const reached = new Set((state.marks || []).filter((m) => m.reached).map((m) => m.i));
      let next = -1;
      for (const m of this.marks) if (!reached.has(m.i)) { next = m.i; break; }
      for (const m of this.marks) {
        const o = this.markObjs[m.i];
        o.buoy.material = reached.has(m.i) ? this.markMats.reached : m.i === next ? this.markMats.next : this.markMats.ahead;
      }
    }
    this.renderer.render(this.scene, this.camera);
  }

  // adaptive resolution: given the measured interval between displayed frames [ms], lower the
  // pixel ratio while frames take longer than 40 ms and raise it back below 22 ms
  adapt(intervalMs) {
    this.ema = this.ema === undefined ? intervalMs : 0.9 * this.ema + 0.1 * intervalMs;
    this.adaptCount = (this.adaptCount || 0) + 1;
    if (this.adaptCount < 15) return;
    this.adaptCount = 0;
    const max = Math.min(this.size.dpr || 1, 2);
    let next = this.scale;
    if (this.ema > 40 && this.scale > 0.3) next = Math.max(0.3, this.scale * 0.8);
    else if (this.ema < 22 && this.scale < max) next = Math.min(max, this.scale * 1.15);
    if (next !== this.scale) { this.scale = next; this.resize(); }
  }

  dispose() {
    this.renderer.dispose();
  }
}
