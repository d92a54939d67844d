// The teleoperation view, one template for teleop.html and experiment.html: the delayed camera
// with its HUD, the Run, Joystick and Diagnostics panels and the gamepad calibration dialog. A page
// marks where it goes with <div data-teleop-view>; what differs between the pages comes from that
// element: <template data-slot="setup"> (a panel before Run: teleop.html's session set-up),
// <template data-slot="after-view"> (under the view: teleop.html's run summary), and the attributes
// data-controls-label (the aside's label) and data-start-hint (the hint under Start and Stop).
// Importing this module fills every such element, before teleop.js (which imports it first) looks
// up its elements by id.

// the content of the root's <template data-slot="name">, or nothing
function slot(root, name) {
  const t = root.querySelector(`:scope > template[data-slot="${name}"]`);
  return t ? t.innerHTML : '';
}

// the root's data attribute, escaped for HTML text and attribute values, or the default
function attr(root, key, fallback) {
  const v = root.dataset[key] ?? fallback;
  return v.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;').replace(/"/g, '&quot;');
}

// fills root with the view; the element's slots and attributes say what differs
export function TeleopView(root) {
  root.innerHTML = `
<div class="teleop">
  <section aria-label="Camera view">
    <div class="viewport" id="viewport" tabindex="-1">
      <canvas id="view" aria-label="Delayed camera view of the vehicle" role="img"></canvas>
      <div class="hud" id="hud" aria-hidden="true" hidden>
        <div class="tl">
          <div class="lbl">time</div><div class="big" id="hud-time">—</div>
          <div class="lbl">marks reached</div><div class="big" id="hud-marks">—</div>
          <div id="hud-next"></div>
          <div id="hud-ref" class="ref-colour"></div>
        </div>
        <div class="tr">
          <div class="big" id="hud-camera">—</div>
          <div class="lbl">measured delay</div>
          <div class="big" id="hud-delay">—</div>
          <div id="hud-delay-own"></div>
        </div>
        <div class="bl">
          <div id="hud-heading">HDG —</div>
          <div id="hud-depth">DEPTH —</div>
          <div id="hud-input">INPUT —</div>
        </div>
        <div class="alert" id="hud-alert" hidden></div>
        <div class="br">
          <div><span class="lamp" id="hud-sat" data-on="false">THRUSTERS SATURATED</span></div>
          <div id="hud-video"></div>
        </div>
      </div>
      <div class="overlay-note" id="view-note">Choose a scenario and create a session to see the camera.</div>
    </div>
    <div class="buttons">
      <button type="button" id="fullscreen">Full screen (F)</button>
      <span class="hint" id="view-hint">The view is what the camera saw one video delay ago; it is interpolated between frames, never predicted.</span>
    </div>
    <p class="hint" id="track-hint"><span class="ref-colour">What to follow:</span> <span id="track-text">the magenta pacer (path of marks) or target (random path, multisine), with its heading.</span></p>
${slot(root, 'after-view')}      </section>

  <aside id="controls" aria-label="${attr(root, 'controlsLabel', 'Session controls')}">
${slot(root, 'setup')}        <section class="panel" aria-labelledby="run-title">
      <h2 id="run-title">Run</h2>
      <p><span class="pill" id="conn" data-tone="" role="status" aria-live="polite">not connected</span></p>
      <dl class="kv" id="session-info"></dl>
      <div class="buttons">
        <button type="button" class="go" id="start" disabled>Start</button>
        <button type="button" class="danger" id="stop" disabled>Stop</button>
      </div>
      <p class="hint">${attr(root, 'startHint', 'Start begins the clock. Stop ends the run early and stores it as completed.')}</p>
    </section>

    <section class="panel" aria-labelledby="input-title">
      <h2 id="input-title">Joystick</h2>
      <label for="source">Input device</label>
      <select id="source">
        <option value="auto">gamepad if connected, else keyboard</option>
        <option value="gamepad">gamepad only</option>
        <option value="keyboard">keyboard only</option>
        <option value="stick">on-screen stick (mouse or touch)</option>
      </select>
      <p id="pad-name" class="hint" aria-live="polite">No gamepad detected.</p>
      <div class="axes" id="axes" aria-label="Joystick axes sent to the server">
        <span>surge</span><div class="axis-bar"><div class="fill" id="bar-0"></div></div><span class="mono" id="val-0">0.00</span>
        <span>sway</span><div class="axis-bar"><div class="fill" id="bar-1"></div></div><span class="mono" id="val-1">0.00</span>
        <span>yaw</span><div class="axis-bar"><div class="fill" id="bar-2"></div></div><span class="mono" id="val-2">0.00</span>
      </div>
      <div class="buttons"><button type="button" id="calibrate">Calibrate gamepad…</button></div>
      <div class="stick-wrap" aria-label="On-screen stick">
        <div class="stick" id="stick" role="slider" aria-label="On-screen stick: drag up and down for surge, left and right for sway" aria-valuemin="-1" aria-valuemax="1"><div class="knob"></div></div>
        <div>
          <div class="stick yaw" id="stick-yaw" role="slider" aria-label="On-screen yaw: drag left and right to turn" aria-valuemin="-1" aria-valuemax="1"><div class="knob"></div></div>
          <p class="stick-labels">Drag the round pad (forward/back, left/right) and the strip (turn) with the mouse or a finger; they spring back when released.</p>
        </div>
      </div>
      <p class="hint">Keyboard: <kbd>W</kbd>/<kbd>S</kbd> or <kbd>↑</kbd>/<kbd>↓</kbd> surge, <kbd>A</kbd>/<kbd>D</kbd> sway,
        <kbd>Q</kbd>/<kbd>E</kbd> or <kbd>←</kbd>/<kbd>→</kbd> yaw. A held key deflects more the longer it is held (up to 60 % of full stick); a released key returns to centre.</p>
    </section>

    <section class="panel" aria-labelledby="diag-title">
      <h3 id="diag-title">Diagnostics</h3>
      <dl class="kv" id="diag">
        <dt>frames received</dt><dd id="d-frames">0</dd>
        <dt>inputs sent</dt><dd id="d-inputs">0</dd>
        <dt>input rate</dt><dd id="d-rate">—</dd>
        <dt>round trip</dt><dd id="d-rtt">—</dd>
        <dt>playout offset</dt><dd id="d-playout">—</dd>
        <dt>graphics</dt><dd id="d-renderer">—</dd>
        <dt>render scale</dt><dd id="d-scale">—</dd>
      </dl>
    </section>
  </aside>
</div>

<dialog id="cal-dialog" aria-labelledby="cal-title">
  <h2 id="cal-title">Calibrate the gamepad</h2>
  <p id="cal-pad" class="hint"></p>
  <ol>
    <li>Let go of both sticks, then press <em>Measure centre</em>.</li>
    <li>Press <em>Measure range</em>, move both sticks slowly around their full circle, then press <em>Done</em>.</li>
    <li>Check the mapping below: push the stick you want for each motion and watch its bar.</li>
  </ol>
  <div class="buttons">
    <button type="button" id="cal-centre">Measure centre</button>
    <button type="button" id="cal-range">Measure range</button>
  </div>
  <p id="cal-status" role="status" aria-live="polite" class="hint"></p>
  <table id="cal-map">
    <caption>Axis mapping (raw axis values update live)</caption>
    <thead><tr><th>motion</th><th>pad axis</th><th>invert</th><th class="num">output</th></tr></thead>
    <tbody></tbody>
  </table>
  <label for="cal-deadzone">Dead zone (fraction of full deflection)</label>
  <input type="number" id="cal-deadzone" min="0" max="0.5" step="0.01">
  <div class="buttons">
    <button type="button" class="primary" id="cal-save">Save</button>
    <button type="button" id="cal-reset">Reset to defaults</button>
    <button type="button" id="cal-close">Close</button>
  </div>
</dialog>
`;
  root.dataset.mounted = 'true';
  return root;
}

for (const root of document.querySelectorAll('[data-teleop-view]:not([data-mounted])')) TeleopView(root);
