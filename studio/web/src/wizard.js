// The calibration wizard (studio/calibration_wizard.h): a wand take whose coverage of every camera's
// image fills in live (the grid `glint calibrate wand` reports), the wand calibration with its
// progress, the result (RMS per camera, wand length error; the calibrated frusta in the 3D view), the
// floor from an L-frame take, and saving the rig file.

const pct = (x) => `${Math.round(100 * x)}%`;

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
    this.cells = new Map();  // camera name -> {canvas, label}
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
    q('#wizard-save').addEventListener('click', () => act({ action: 'save' }));
  }

  update(s) {
    const q = (id) => this.root.querySelector(id);
    const phases = { idle: 'idle', wand: 'recording the wand take', calibrating: 'calibrating', lframe: 'recording the L-frame' };
    q('#wizard-phase').textContent = `${phases[s.phase] ?? s.phase}; ${s.frames} frames` +
      `; enough = ${s.enough_samples} samples over ${pct(s.enough_coverage)} of the image`;
    q('#wizard-record').classList.toggle('recording', s.phase === 'wand');
    q('#wizard-error').textContent = s.error;
    const bar = q('#wizard-progress');
    bar.hidden = s.phase !== 'calibrating';
    bar.max = Math.max(1, s.progress.total);
    bar.value = s.progress.done;
    q('#wizard-progress-label').textContent = s.phase === 'calibrating' ? `${s.progress.stage} ${s.progress.done} / ${s.progress.total}` : '';
    this.coverage(s);
    this.result(s);
  }

  coverage(s) {
    const box = this.root.querySelector('#wizard-cameras');
    for (const cam of s.cameras) {
      let cell = this.cells.get(cam.name);
      if (!cell) {
        const div = document.createElement('div');
        div.className = 'wizard-cam';
        div.dataset.camera = cam.name;
        div.innerHTML = '<canvas width="160" height="120"></canvas><div class="wizard-label"></div>';
        box.appendChild(div);
        cell = { div, canvas: div.querySelector('canvas'), label: div.querySelector('.wizard-label') };
        this.cells.set(cam.name, cell);
      }
      drawGrid(cell.canvas, cam, s.grid);
      cell.div.classList.toggle('enough', cam.enough);
      cell.label.textContent = `${cam.name}: ${cam.samples} samples, ${pct(cam.coverage)} ${cam.enough ? '\u2714 enough' : 'not yet'}`;
    }
  }

  result(s) {
    const r = s.result, f = s.floor;
    const out = this.root.querySelector('#wizard-result');
    if (!r && !f) { out.innerHTML = ''; return; }
    let html = '';
    if (r) {
      html += `<div>RMS ${r.rms_px.toFixed(3)} px over ${r.frames} frames, scale from the ${r.scale}, ${r.seconds.toFixed(2)} s; ` +
        `wand length error ${r.wand_check_mean_mm.toFixed(2)} \u00b1 ${r.wand_check_std_mm.toFixed(2)} mm (${r.wand_check_samples} frames re-triangulated)</div>`;
      html += '<table><thead><tr><th>camera</th><th>samples</th><th>rejected</th><th>coverage</th><th>RMS px</th><th>f px</th><th>centre (m)</th></tr></thead><tbody>' +
        r.cameras.map((c) => `<tr><td>${c.name}</td><td>${c.samples}</td><td>${c.rejected}</td><td>${pct(c.coverage)}</td><td>${c.rms_px.toFixed(3)}</td><td>${c.fx.toFixed(1)}</td><td>${c.centre.map((v) => v.toFixed(3)).join(', ')}</td></tr>`).join('') +
        '</tbody></table>';
    }
    if (f) html += `<div>floor from the L-frame: ${f.markers_found} markers, fit residual ${f.rms_mm.toFixed(2)} mm (z up, origin at its corner)</div>`;
    out.innerHTML = html;
    const rig = f ? f.rig : r.rig;
    const key = JSON.stringify(rig);
    if (this.shownResult !== key) { this.shownResult = key; this.showRig(rig); }
  }
}
