// The calibration wizard (studio/calibration_wizard.h): a wand take whose coverage of every camera's
// image fills in live (the grid `glint calibrate wand` reports), the wand calibration with its
// progress, the result (RMS per camera, wand length error; the calibrated frusta in the 3D view), the
// floor from an L-frame take, and saving the rig file. Board mode: a board take (recorded from the
// page, or the one replayed) calibrated as `glint calibrate board` does, each camera's frames with
// the board and the corners' coverage filling in while it is detected, then RMS per camera and the
// cameras that failed with why.

const pct = (x) => `${Math.round(100 * x)}%`;
const escape = (text) => text.replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);

function drawGrid(canvas, cam, grid) {
  const ctx = canvas.getContext('2d');
  const w = canvas.width, h = canvas.height;
  ctx.fillStyle = '#111'; ctx.fillRect(0, 0, w, h);
  const cw = w / grid.cols, ch = h / grid.rows;
  const max = Math.max(1, ...cam.counts);
  cam.counts.forEach((n, i) => {
    if (n === 0) return;
    const x = (i % grid.cols) * cw, y = Math.floor(i / grid.cols) * ch;
    const a = 0.25 + 0.75 * Math.min(1, n / Math.max(5, max * 0.5));
    ctx.fillStyle = cam.enough ? `rgba(53,224,107,${a})` : `rgba(255,159,26,${a})`;
    ctx.fillRect(x + 1, y + 1, cw - 2, ch - 2);
  });
  ctx.strokeStyle = '#2a2f3a';
  for (let i = 0; i <= grid.cols; i++) { ctx.beginPath(); ctx.moveTo(i * cw, 0); ctx.lineTo(i * cw, h); ctx.stroke(); }
  for (let j = 0; j <= grid.rows; j++) { ctx.beginPath(); ctx.moveTo(0, j * ch); ctx.lineTo(w, j * ch); ctx.stroke(); }
}

export class Wizard {
  // request: (body) => Promise of the answer; say: a line for the messages; showRig(cameras): the
  // calibrated cameras into the 3D view.
  constructor(root, request, say, showRig) {
    this.root = root;
    this.request = request;
    this.say = say;
    this.showRig = showRig;
    this.cells = new Map();  // camera name -> {canvas, label}: the wand take's coverage
    this.boardCells = new Map();  // ... the board take's detection
    this.shownResult = null;
    const q = (id) => root.querySelector(id);
    const act = (body) => this.request({ type: 'wizard', ...body }).then((r) => this.say(r.message), (e) => { this.say(`error: ${e.message}`); q('#wizard-error').textContent = e.message; });
    q('#wizard-record').addEventListener('click', () => {
      const wand = q('#wizard-wand').value.trim();
      act({ action: 'record_wand', ...(wand ? { wand } : {}) });
    });
    q('#wizard-stop').addEventListener('click', () => act({ action: 'stop_wand' }));
    q('#wizard-calibrate').addEventListener('click', () => {
      const focal = q('#wizard-focal').value.trim();
      act({ action: 'calibrate', ...(focal ? { focal: Number(focal) } : {}) });
    });
    q('#wizard-lframe').addEventListener('click', () => act({ action: 'lframe' }));
    q('#wizard-board-calibrate').addEventListener('click', () => {
      const board = q('#wizard-board').value.trim() || q('#wizard-board').placeholder;
      act({ action: 'calibrate_board', board, intrinsics: q('#wizard-board-intrinsics').checked });
    });
    q('#wizard-save').addEventListener('click', () => act({ action: 'save' }));
  }

  update(s) {
    const q = (id) => this.root.querySelector(id);
    const phases = { idle: 'idle', wand: 'recording the wand take', calibrating: 'calibrating', lframe: 'recording the L-frame', board: 'board calibration' };
    q('#wizard-phase').textContent = `${phases[s.phase] ?? s.phase}; ${s.frames} frames` +
      `; enough = ${s.enough_samples} samples over ${pct(s.enough_coverage)} of the image`;
    q('#wizard-record').classList.toggle('recording', s.phase === 'wand');
    q('#wizard-error').textContent = s.error;
    const bar = q('#wizard-progress');
    const busy = s.phase === 'calibrating' || s.phase === 'board';
    bar.hidden = !busy;
    bar.max = Math.max(1, s.progress.total);
    bar.value = s.progress.done;
    q('#wizard-progress-label').textContent = busy ? `${s.progress.stage} ${s.progress.done} / ${s.progress.total}` : '';
    q('#wizard-board-take').textContent = s.board_take ? `board take: ${s.board_take}` : 'board take: none yet (record one, or glint studio --recording DIR)';
    this.grids('#wizard-cameras', this.cells, s.cameras, s.grid, (cam) =>
      `${cam.name}: ${cam.samples} samples, ${pct(cam.coverage)} ${cam.enough ? '\u2714 enough' : 'not yet'}`);
    // Board mode: the cameras' detection, once a board calibration started.
    const board = s.board.cameras.map((c) => ({ ...c, enough: c.state === 'done' }));
    this.grids('#wizard-board-cameras', this.boardCells, board, s.board.grid, (c) =>
      `${c.name}: board in ${c.found} of ${c.frames_done}${c.frames_total ? `/${c.frames_total}` : ''} frames, ${pct(c.coverage)} ` +
      (c.state === 'failed' ? `\u2716 ${c.error}` : c.state === 'done' ? '\u2714' : c.state));
    this.result(s);
  }

  // A cell per camera in `box` (its grid shaded by count, green when `enough`) and its label.
  grids(box, cells, cameras, grid, label) {
    const root = this.root.querySelector(box);
    for (const cam of cameras) {
      let cell = cells.get(cam.name);
      if (!cell) {
        const div = document.createElement('div');
        div.className = 'wizard-cam';
        div.dataset.camera = cam.name;
        div.innerHTML = '<canvas width="160" height="120"></canvas><div class="wizard-label"></div>';
        root.appendChild(div);
        cell = { div, canvas: div.querySelector('canvas'), label: div.querySelector('.wizard-label') };
        cells.set(cam.name, cell);
      }
      drawGrid(cell.canvas, cam, grid);
      cell.div.classList.toggle('enough', cam.enough);
      cell.div.classList.toggle('failed', cam.state === 'failed');
      cell.label.textContent = label(cam);
    }
  }

  result(s) {
    const r = s.result, f = s.floor, b = s.board_result;
    const out = this.root.querySelector('#wizard-result');
    if (!r && !f && !b) { out.innerHTML = ''; return; }
    let html = '';
    if (r) {
      html += `<div>RMS ${r.rms_px.toFixed(3)} px over ${r.frames} frames, scale from the ${r.scale}, ${r.seconds.toFixed(2)} s; ` +
        `wand length error ${r.wand_check_mean_mm.toFixed(2)} \u00b1 ${r.wand_check_std_mm.toFixed(2)} mm (${r.wand_check_samples} frames re-triangulated)</div>`;
      html += '<table><thead><tr><th>camera</th><th>samples</th><th>rejected</th><th>coverage</th><th>RMS px</th><th>f px</th><th>centre (m)</th></tr></thead><tbody>' +
        r.cameras.map((c) => `<tr><td>${c.name}</td><td>${c.samples}</td><td>${c.rejected}</td><td>${pct(c.coverage)}</td><td>${c.rms_px.toFixed(3)}</td><td>${c.fx.toFixed(1)}</td><td>${c.centre.map((v) => v.toFixed(3)).join(', ')}</td></tr>`).join('') +
        '</tbody></table>';
    }
    if (b) {
      html += `<div>board ${b.board}: global RMS ${b.rms_px.toFixed(3)} px (${b.initial_rms_px.toFixed(3)} px before the bundle adjustment), ` +
        `${b.board_poses} board poses, ${b.seconds.toFixed(2)} s; world frame: ${b.world}'s</div>`;
      html += '<table><thead><tr><th>camera</th><th>board found</th><th>coverage</th><th>views</th><th>corners</th><th>RMS px</th><th>alone RMS px</th><th>f px</th><th>centre (m)</th></tr></thead><tbody>' +
        b.cameras.map((c) => `<tr><td>${c.name}</td><td>${c.found} / ${c.frames}</td><td>${pct(c.coverage)}</td><td>${c.views}</td><td>${c.corners}</td><td>${c.rms_px.toFixed(3)}</td><td>${c.alone_rms_px.toFixed(3)}</td><td>${c.fx.toFixed(1)}</td><td>${c.centre.map((v) => v.toFixed(3)).join(', ')}</td></tr>`).join('') +
        b.failed.map((c) => `<tr class="bad"><td>${c.name}</td><td colspan="8">not calibrated: ${escape(c.error)}</td></tr>`).join('') +
        '</tbody></table>';
    }
    if (f) html += `<div>floor from the L-frame: ${f.markers_found} markers, fit residual ${f.rms_mm.toFixed(2)} mm (z up, origin at its corner)</div>`;
    out.innerHTML = html;
    const rig = f ? f.rig : r ? r.rig : b.rig;
    const key = JSON.stringify(rig);
    if (this.shownResult !== key) { this.shownResult = key; this.showRig(rig); }
  }
}
