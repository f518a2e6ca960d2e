// One tile per camera: its latest picture with the detected blobs drawn over it (centroid cross and
// a circle of the blob's area; flagged blobs - saturated, at the border, split, masked - in orange),
// fps, drops, blob count and the detector threshold, and what the live camera monitor says of it
// (learning, in use, moved: left out and re-estimating, back in use with its new pose). A click opens the camera at full size, where
// the wheel zooms and dragging pans.

const FLAG_NAMES = ['saturated', 'border', 'split', 'refined', 'masked'];

export function flagText(flags) {
  return FLAG_NAMES.filter((_, i) => flags & (1 << i)).join(', ');
}

// Draws picture + blobs into a canvas; `view` = {zoom, x, y} (image pixels at the canvas centre).
export function drawPicture(canvas, bitmap, header, view) {
  const ctx = canvas.getContext('2d');
  const w = canvas.width, h = canvas.height;
  ctx.fillStyle = '#111';
  ctx.fillRect(0, 0, w, h);
  if (!bitmap) return;
  const fit = Math.min(w / header.width, h / header.height);
  const zoom = fit * (view?.zoom ?? 1);
  const cx = view?.x ?? header.width / 2, cy = view?.y ?? header.height / 2;
  // image pixel (u, v) -> canvas ((u - cx) * zoom + w / 2, ...)
  const toX = (u) => (u - cx) * zoom + w / 2;
  const toY = (v) => (v - cy) * zoom + h / 2;
  ctx.imageSmoothingEnabled = (view?.zoom ?? 1) < 4;
  ctx.drawImage(bitmap, toX(-0.5), toY(-0.5), header.width * zoom, header.height * zoom);
  ctx.lineWidth = 1.5;
  for (const [x, y, area, flags] of header.blobs) {
    const r = Math.max(4, Math.sqrt(area / Math.PI) * zoom + 2);
    ctx.strokeStyle = flags & ~8 ? '#ff9f1a' : '#35e06b';
    ctx.beginPath();
    ctx.arc(toX(x), toY(y), r, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(toX(x) - 3, toY(y));
    ctx.lineTo(toX(x) + 3, toY(y));
    ctx.moveTo(toX(x), toY(y) - 3);
    ctx.lineTo(toX(x), toY(y) + 3);
    ctx.stroke();
  }
}

// One line for a camera's monitor state; the residual level is the last 2 s window's excess over
// the camera's own normal level.
export function watchText(w) {
  const above = `residuals ${w.excess_px.toFixed(2)} px above normal`;
  const turned = `moved ${w.moved_mm.toFixed(2)} mm, turned ${w.turned_deg.toFixed(3)} deg`;
  switch (w.state) {
    case 'learning': return 'watch: learning its normal residuals';
    case 'ok': return `in use: ${above}`;
    case 'moved': return `MOVED at ${w.since_s.toFixed(1)} s: left out, re-estimating its pose (${above})`;
    case 'confirming': return `MOVED: left out, pose re-estimated (${turned}), confirming it: ${w.pose_pairs} clean matches (${above})`;
    case 're-estimated': return `back in use since ${w.since_s.toFixed(1)} s with its re-estimated pose (${turned}; ${above})`;
    default: return `watch: ${w.state}`;
  }
}

export class Tiles {
  constructor(root, cameras, actions) {
    this.root = root;
    this.actions = actions;  // { setThreshold(camera, value), setControl(camera, control, value), mask(camera, action), view(camera|null) }
    this.tiles = new Map();
    root.innerHTML = '';
    for (const cam of cameras) this.add(cam);
  }

  add(cam) {
    const el = document.createElement('div');
    el.className = 'tile';
    el.dataset.camera = cam.name;
    el.innerHTML = `
      <div class="tile-head"><b>${cam.name}</b><span class="state"></span></div>
      <canvas width="320" height="256"></canvas>
      <div class="tile-foot">
        <span class="fps">- fps</span><span class="drops">0 drops</span><span class="blobs">- blobs</span>
        <label>threshold <input class="threshold" type="number" min="1" max="65535" value="${cam.threshold}"></label>
      </div>
      <div class="tile-controls"></div>
      <div class="tile-mask">
        <button class="mask-learn" title="count the bright pixels of the next frames: keep the wand out of view">learn mask</button>
        <button class="mask-clear">clear mask</button>
        <span class="mask-state">no mask</span>
      </div>
      <div class="tile-watch"><span class="watch">watch: -</span>
        <button class="save-refined" hidden title="write the rig with this camera's re-estimated pose to the refined rig file (not the rig file)">save refined rig</button></div>
      <div class="tile-error"></div>`;
    // Device controls (a camera, not recorded footage): applied while it runs, saved in the rig.
    const units = cam.backend === 'aravis' ? { exposure: 'us', gain: '', frame_rate: 'fps' } : { exposure: 'x100 us', gain: '', frame_rate: 'fps' };
    const fields = { exposure: cam.backend === 'aravis' ? 'exposure_us' : 'exposure', gain: 'gain', frame_rate: 'frame_rate' };
    const controls = el.querySelector('.tile-controls');
    if (cam.backend === 'v4l2' || cam.backend === 'aravis') {
      for (const name of ['exposure', 'gain', 'frame_rate']) {
        const label = document.createElement('label');
        const saved = cam.controls?.[fields[name]];
        label.innerHTML = `${name.replace('_', ' ')} <input class="control" data-control="${name}" type="number" min="0" step="any" value="${saved ?? ''}"> ${units[name]}`;
        const input = label.querySelector('input');
        input.addEventListener('change', async () => {
          const err = el.querySelector('.tile-error');
          err.textContent = '';
          try {
            const r = await this.actions.setControl(cam.name, name, Number(input.value));
            input.value = r.data.value;  // what the device reads back
          } catch (e) {
            err.textContent = e.message;
          }
        });
        controls.appendChild(label);
      }
    }
    for (const [cls, action] of [['.mask-learn', 'learn'], ['.mask-clear', 'clear']]) {
      el.querySelector(cls).addEventListener('click', async () => {
        const err = el.querySelector('.tile-error');
        err.textContent = '';
        try {
          await this.actions.mask(cam.name, action);
          if (action === 'learn') el.querySelector('.mask-state').textContent = 'learning...';
        } catch (e) {
          err.textContent = e.message;
        }
      });
    }
    const canvas = el.querySelector('canvas');
    canvas.width = 320;
    canvas.height = Math.round(320 * cam.height / cam.width);
    const input = el.querySelector('.threshold');
    input.addEventListener('change', async () => {
      const err = el.querySelector('.tile-error');
      err.textContent = '';
      try {
        await this.actions.setThreshold(cam.name, Number(input.value));
      } catch (e) {
        err.textContent = e.message;
      }
    });
    canvas.addEventListener('click', () => this.actions.view(cam.name));
    el.querySelector('.save-refined').addEventListener('click', async () => {
      const err = el.querySelector('.tile-error');
      err.textContent = '';
      try {
        await this.actions.saveRefinedRig();
      } catch (e) {
        err.textContent = e.message;
      }
    });
    this.root.appendChild(el);
    this.tiles.set(cam.name, { el, canvas, cam, bitmap: null, header: null });
  }

  async picture(header, jpeg) {
    const t = this.tiles.get(header.name);
    if (!t) return;
    const bitmap = await createImageBitmap(jpeg);
    t.bitmap?.close?.();
    t.bitmap = bitmap;
    t.header = header;
    drawPicture(t.canvas, bitmap, header, null);
    t.el.querySelector('.blobs').textContent = `${header.blobs.length} blobs`;
  }

  mask(name, masked) {
    const t = this.tiles.get(name);
    if (t) t.el.querySelector('.mask-state').textContent = masked > 0 ? `mask: ${masked} px` : 'no mask';
  }

  // The camera monitor's state per camera (protocol.h "watch").
  watch(entries) {
    for (const w of entries ?? []) {
      const t = this.tiles.get(w.name);
      if (!t) continue;
      t.el.querySelector('.watch').textContent = watchText(w);
      t.el.classList.toggle('moved', w.left_out);
      t.el.classList.toggle('reestimated', w.state === 're-estimated');
      t.el.querySelector('.save-refined').hidden = w.state !== 're-estimated';
    }
  }

  status(cameras) {
    for (const c of cameras) {
      const t = this.tiles.get(c.name);
      if (!t) continue;
      t.el.querySelector('.fps').textContent = `${c.fps.toFixed(1)} fps`;
      t.el.querySelector('.drops').textContent = `${c.drops} drops`;
      t.el.querySelector('.state').textContent = c.state;
      t.el.classList.toggle('gone', c.state === 'disconnected' || c.state === 'failed' || c.state === 'stalled');
      const input = t.el.querySelector('.threshold');
      if (document.activeElement !== input) input.value = c.threshold;
    }
  }
}

// The full-size view of one camera: wheel zooms about the pointer, drag pans, Escape closes.
export class FullView {
  constructor(root, onClose) {
    this.root = root;
    this.onClose = onClose;
    this.canvas = root.querySelector('canvas');
    this.title = root.querySelector('.full-title');
    this.view = { zoom: 1, x: 0, y: 0 };
    this.camera = null;
    root.querySelector('.full-close').addEventListener('click', () => this.close());
    this.canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      if (!this.header) return;
      const factor = e.deltaY < 0 ? 1.25 : 0.8;
      this.view.zoom = Math.min(64, Math.max(1, this.view.zoom * factor));
      this.redraw();
    });
    let drag = null;
    this.canvas.addEventListener('mousedown', (e) => { drag = { x: e.clientX, y: e.clientY }; });
    window.addEventListener('mouseup', () => { drag = null; });
    this.canvas.addEventListener('mousemove', (e) => {
      if (!drag || !this.header) return;
      const fit = Math.min(this.canvas.width / this.header.width, this.canvas.height / this.header.height);
      const k = fit * this.view.zoom;
      this.view.x -= (e.clientX - drag.x) / k;
      this.view.y -= (e.clientY - drag.y) / k;
      drag = { x: e.clientX, y: e.clientY };
      this.redraw();
    });
    window.addEventListener('keydown', (e) => { if (e.key === 'Escape') this.close(); });
  }

  open(cam) {
    this.camera = cam.name;
    this.header = null;
    this.view = { zoom: 1, x: cam.width / 2, y: cam.height / 2 };
    this.title.textContent = `${cam.name} - ${cam.width} x ${cam.height} (wheel: zoom, drag: pan, Esc: close)`;
    this.root.hidden = false;
    this.canvas.width = Math.min(1280, window.innerWidth - 40);
    this.canvas.height = Math.round(this.canvas.width * cam.height / cam.width);
  }

  close() {
    if (this.root.hidden) return;
    this.root.hidden = true;
    this.camera = null;
    this.onClose();
  }

  async picture(header, jpeg) {
    if (header.name !== this.camera) return;
    const bitmap = await createImageBitmap(jpeg);
    this.bitmap?.close?.();
    this.bitmap = bitmap;
    this.header = header;
    this.redraw();
  }

  redraw() {
    if (this.header) drawPicture(this.canvas, this.bitmap, this.header, this.view);
  }
}
