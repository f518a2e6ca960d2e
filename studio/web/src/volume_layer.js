// The map of the volume in the 3D view (the server's "volume" message, studio/volume_layer.h): a dot
// at every grid point that two or more cameras see, coloured by the 3D precision the rig reaches
// there, from green (the best of this volume) through yellow to red (its worst; log scale): what
// `glint rig-map` draws as slices. The legend gives the range in mm. And the wand samples of the
// rig's calibration as points (makeWandLayer).
import * as THREE from 'three';

// Green -> yellow -> red for rms from best to worst (log scale).
export function precisionColour(rmsMm, best, worst) {
  const span = Math.log(Math.max(worst, best * 1.001) / best);
  const t = Math.min(1, Math.max(0, Math.log(rmsMm / best) / span));
  return new THREE.Color().setHSL((1 - t) / 3, 0.85, 0.5);
}

// The layer of message `v`: { object (THREE.Points, hidden until shown), summary (for the state
// hook and the legend) }.
export function makeVolumeLayer(v) {
  const seen = (i) => v.cameras[i] >= 2 && v.rms_mm[i] !== null;
  let seen2 = 0, best = Infinity, worst = 0, sum = 0;
  v.rms_mm.forEach((rms, i) => {
    if (!seen(i)) return;
    ++seen2;
    best = Math.min(best, rms);
    worst = Math.max(worst, rms);
    sum += rms;
  });
  const positions = [], colours = [];
  for (let iz = 0, i = 0; iz < v.nz; ++iz)
    for (let iy = 0; iy < v.ny; ++iy)
      for (let ix = 0; ix < v.nx; ++ix, ++i) {
        if (!seen(i)) continue;
        positions.push(v.origin[0] + ix * v.spacing, v.origin[1] + iy * v.spacing, v.origin[2] + iz * v.spacing);
        const c = precisionColour(v.rms_mm[i], best, worst);
        colours.push(c.r, c.g, c.b);
      }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
  geometry.setAttribute('color', new THREE.Float32BufferAttribute(colours, 3));
  const material = new THREE.PointsMaterial({ size: 0.08, vertexColors: true, transparent: true, opacity: 0.8, depthWrite: false });
  const object = new THREE.Points(geometry, material);
  object.visible = false;
  const summary = {
    points: v.cameras.length,
    triangulable: seen2,
    spacing: v.spacing,
    best_mm: seen2 ? best : null,
    worst_mm: seen2 ? worst : null,
    mean_mm: seen2 ? sum / seen2 : null,
  };
  return { object, summary };
}

// Where the wand of the rig's calibration was seen (the server's "wand_samples" message,
// studio/volume_layer.h): a magenta point per sample. With the map of the volume `v` (may be null) the
// summary also counts the map's points seen by 2+ cameras that no wand sample is nearest to: where
// to wave more.
export function makeWandLayer(w, v) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(w.positions, 3));
  const material = new THREE.PointsMaterial({ color: 0xff4fd8, size: 0.06, depthWrite: false });
  const object = new THREE.Points(geometry, material);
  object.visible = false;
  const box = [Infinity, Infinity, Infinity, -Infinity, -Infinity, -Infinity];  // of the drawn samples, m
  for (let k = 0; k + 2 < w.positions.length; k += 3)
    for (let a = 0; a < 3; ++a) {
      box[a] = Math.min(box[a], w.positions[k + a]);
      box[a + 3] = Math.max(box[a + 3], w.positions[k + a]);
    }
  const summary = { file: w.file, count: w.count, frames: w.frames, drawn: w.positions.length / 3, box, cells: null, cells_without: null };
  if (v) {
    const counts = new Uint32Array(v.cameras.length);
    for (let k = 0; k + 2 < w.positions.length; k += 3) {
      const ix = Math.round((w.positions[k] - v.origin[0]) / v.spacing);
      const iy = Math.round((w.positions[k + 1] - v.origin[1]) / v.spacing);
      const iz = Math.round((w.positions[k + 2] - v.origin[2]) / v.spacing);
      if (ix >= 0 && ix < v.nx && iy >= 0 && iy < v.ny && iz >= 0 && iz < v.nz) ++counts[(iz * v.ny + iy) * v.nx + ix];
    }
    summary.cells = 0;
    summary.cells_without = 0;
    v.cameras.forEach((n, i) => {
      if (n < 2 || v.rms_mm[i] === null) return;
      ++summary.cells;
      if (counts[i] === 0) ++summary.cells_without;
    });
  }
  return { object, summary };
}
