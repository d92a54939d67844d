// What a participant is asked to track, and when a trial can be identified. The identification
// (core/IDENTIFICATION.md) models an operator who tracks the intended point eta_h,r(t) — the
// frames' `target` (api/PROTOCOL.md): on a path of marks the pacer moving along the path at the
// cruise speed, on a random path or a multisine mission the moving target — with its heading. The views draw it in
// magenta (scene.js); these texts say so to the participant, the same words on the teleop page,
// in the experiment runner and in the default instructions of a new experiment.

// the identification job's default window (core/IDENTIFICATION.md: min(250 s, the run); the
// paper's 250 s of §3.2)
export const IDENT_WINDOW_S = 250;
// after the window, the non-identified interval of Table 2 needs at least one slowest closed-loop
// time constant of the paper's operator, 1 / (K_P,x Gamma_x) = 1 / (1.3301 * 0.033) = 23 s
// (Table 1), rounded up
export const VALIDATION_S = 25;
// the shortest trial that gives the paper's identification: the window plus that interval
export const MIN_TRIAL_S = IDENT_WINDOW_S + VALIDATION_S;

// the missions whose reference is one moving target (the frames' one mark), not a pacer on a path
export function hasMovingTarget(mission) {
  return mission === 'random' || mission === 'multisine';
}

// one sentence per mission: what to follow
export function trackingInstruction(mission) {
  if (mission === 'multisine') {
    return 'Keep the vehicle on the magenta target: match its position and point the vehicle the way its arrow points. The target may move, and the vehicle may be pushed off it: bring it back.';
  }
  if (mission === 'random') {
    return 'Keep the vehicle on the magenta target: it wanders slowly; match its position and point the vehicle the way its arrow points.';
  }
  if (mission === 'marks') {
    return 'Keep the vehicle on the magenta pacer: it moves along the path from mark to mark at the cruise speed, and its arrow shows the heading to hold. Stay with it — do not race ahead to the next mark, and do not wait at one.';
  }
  return 'There is nothing to track in this scenario: the thrusters follow a fixed schedule.';
}

// the default instructions of a new experiment (experiments.js)
export const DEFAULT_INSTRUCTIONS = [
  'Each trial shows the vehicle through a camera, one video delay late.',
  'Follow the magenta pacer (on a path of marks it moves along the path from mark to mark at the cruise speed; on a random path it is the moving target) and keep your heading along its arrow.',
  'Drive with the gamepad if there is one, else with the on-screen stick (mouse or touch); the keyboard works but gives coarse input.',
  `Each trial must last at least ${MIN_TRIAL_S} s for your run to be analysed.`,
].join(' ');

// the warnings before a trial (experiment runner, teleop page) for a device and a duration [s]:
// [{title, text}]; empty when nothing stands in the way of an identifiable run
export function trialWarnings({ device, duration, mission }) {
  const out = [];
  if (mission !== 'open_loop' && Number.isFinite(duration) && duration < MIN_TRIAL_S) {
    out.push({
      title: `This trial (${Math.round(duration)} s) is too short to be identified`,
      text: `An identifiable run needs at least ${MIN_TRIAL_S} s: the ${IDENT_WINDOW_S} s identification window and ${VALIDATION_S} s after it to check the model. The run is stored, but its analysis will be flagged.`,
    });
  }
  if (device === 'none') {
    out.push({ title: 'No input device', text: 'The vehicle receives zero input: plug the gamepad back in, or use the on-screen stick or the keyboard.' });
  } else if (device === 'keyboard') {
    out.push({
      title: 'The keyboard gives coarse input',
      text: 'Keys steer in steps that grow while you hold them; a gamepad or the on-screen stick (mouse or touch) gives the smooth input the analysis needs. If you keep the keyboard: short, gentle presses.',
    });
  }
  return out;
}

// the reference as seen from the vehicle (body axes of the frame's pose): "PACER 1.2 m ahead,
// 0.3 m left, heading 4° right"; '' without a target
export function referenceText(frame, mission) {
  const t = frame && frame.target, p = frame && frame.pose;
  if (!t || !p) return '';
  const psi = (p.psi_deg * Math.PI) / 180;
  const dx = t.x - p.x, dy = t.y - p.y;
  const ahead = Math.cos(psi) * dx + Math.sin(psi) * dy;
  const right = -Math.sin(psi) * dx + Math.cos(psi) * dy;
  const dpsi = (((t.psi_deg - p.psi_deg) % 360) + 540) % 360 - 180;
  const name = hasMovingTarget(mission) ? 'TARGET' : 'PACER';
  const m = (v, pos, neg) => `${Math.abs(v).toFixed(1)} m ${v >= 0 ? pos : neg}`;
  return `${name} ${m(ahead, 'ahead', 'behind')}, ${m(right, 'right', 'left')}, heading ${Math.abs(dpsi).toFixed(0)}° ${dpsi >= 0 ? 'right' : 'left'}`;
}
