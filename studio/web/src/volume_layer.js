// The map of the volume in the 3D view (the server's "volume" message, studio/volume_layer.h): a dot
// at every grid point that two or more cameras see, coloured by the 3D precision the rig reaches
// there, from green (the best of this volume) through yellow to red (its worst; log scale): what
// `glint rig-map` draws as slices. The legend gives the range in mm.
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
