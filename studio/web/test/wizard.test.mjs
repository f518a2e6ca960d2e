// The calibration wizard in a real browser (Debian's chromium through Playwright): `glint studio`
// replays a rendered wand take of a 4-camera ring (640 x 512); the page records it while each
// camera's coverage fills in, calibrates, shows the result and saves the rig; a second studio
// replays a rendered L-frame on that rig and sets the floor. Both rigs are compared with the truth
// and with what `glint calibrate wand` finds on the same recordings. The screenshot goes to
// GLINT_STUDIO_WIZARD_SCREENSHOT (default: the test's temporary folder).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { glint, openPage, startStudio, stopStudio, smallRing, savedRig, centres, dist, pairError } from './common.mjs';

const tmp = mkdtempSync(path.join(tmpdir(), 'glint-wizard-test-'));
const wand = path.join(tmp, 'wand'), lframe = path.join(tmp, 'lframe');
const rigPath = path.join(tmp, 'rig.json'), wandPath = path.join(tmp, 'rig.wand.trc');
const FOCAL = 560;  // the nominal focal length given to both (the true one is 550)
let studio = null, context = null, page = null, truth = null, cli = null;

const hook = (fn, arg) => page.evaluate(fn, arg);
async function waitFor(fn, arg, what, timeout = 20000) {
  try {
    await page.waitForFunction(fn, arg, { timeout, polling: 50 });
  } catch (e) {
    const w = await hook(() => JSON.stringify(window.__glintStudio?.state.wizard ?? null)).catch(() => '');
    throw new Error(`timed out waiting for ${what}; wizard state: ${w.slice(0, 600)}`);
  }
}

// The valid samples of a TRC file Glint wrote (after its 5 header lines; a sample is 3 non-empty
// fields), metres.
function trcSamples(file) {
  const out = [];
  for (const line of readFileSync(file, 'utf8').split('\n').slice(5)) {
    const f = line.split('\t');
    for (let k = 2; k + 2 < f.length; k += 3) if (f[k] !== '') out.push([+f[k] / 1000, +f[k + 1] / 1000, +f[k + 2] / 1000]);
  }
  return out;
}

// The box of every marker of the wand take's truth (truth/truth.csv, metres): [min x, y, z, max x, y, z].
function truthBox() {
  const box = [Infinity, Infinity, Infinity, -Infinity, -Infinity, -Infinity];
  for (const line of readFileSync(path.join(wand, 'truth', 'truth.csv'), 'utf8').trim().split('\n').slice(1)) {
    const f = line.split(',').map(Number);
    for (let k = 2; k + 2 < f.length; k += 3)
      for (let a = 0; a < 3; ++a) { box[a] = Math.min(box[a], f[k + a]); box[a + 3] = Math.max(box[a + 3], f[k + a]); }
  }
  return box;
}

// RMS camera-centre error against the truth in the world frame (mm): the floor's frame.
function centreError(rig) {
  const c = centres(rig), t = centres(truth);
  const names = Object.keys(t);
  return 1000 * Math.sqrt(names.reduce((a, k) => a + dist(c[k], t[k]) ** 2, 0) / names.length);
}

before(async () => {
  truth = smallRing(tmp);
  glint(['synth', '--scene', 'wand', '--rig', path.join(tmp, 'small.json'), '--rate', '20', '--reflections', '1', '-q', '--out', wand]);
  glint(['synth', '--scene', 'lframe', '--rig', path.join(tmp, 'small.json'), '--rate', '30', '-q', '--out', lframe]);
  glint(['calibrate', 'wand', wand, '--focal', String(FOCAL), '--lframe', lframe, '-q', '--out', path.join(tmp, 'cli.json')]);
  cli = JSON.parse(readFileSync(path.join(tmp, 'cli.json'), 'utf8'));
  studio = await startStudio(['--recording', wand, '--rig', rigPath, '--port', '0', '--speed', '3']);
  ({ context, page } = await openPage(path.join(tmp, 'profile'), studio.url));
  await waitFor(() => window.__glintStudio?.state.hello && window.__glintStudio.state.wizard, null, 'hello and the wizard');
});

after(async () => {
  await context?.close();
  await stopStudio(studio);
  rmSync(tmp, { recursive: true, force: true });
});

test('the wand take fills every camera\'s coverage live until each has enough', async () => {
  assert.ok(!existsSync(rigPath), 'no rig file before anything is saved');
  const error = (b) => hook((x) => window.__glintStudio.request(x).then(() => 'accepted', (e) => e.message), b);
  assert.match(await error({ type: 'wizard', action: 'calibrate' }), /no wand take to calibrate from/);
  assert.match(await error({ type: 'wizard', action: 'save' }), /nothing calibrated yet/);
  assert.match(await error({ type: 'wizard', action: 'fly' }), /action: expected "record_wand"/);
  assert.match(await error({ type: 'wizard', action: 'calibrate', focal: -3 }), /focal -3: out of range/);
  assert.match(await error({ type: 'wizard', action: 'record_wand', wand: '2:a' }), /wand "2:a": expected/);
  assert.match(await error({ type: 'wizard', action: 'lframe', frames: 0 }), /frames 0: out of range/);
  assert.match(await error({ type: 'wizard', action: 'stop_wand', path: '/etc/passwd' }), /field "path": not expected/);

  await page.click('#wizard-record');
  await waitFor(() => window.__glintStudio.state.wizard.phase === 'wand' && window.__glintStudio.state.wizard.frames > 20,
    null, 'the take recording');
  await waitFor(() => window.__glintStudio.state.wizard.cameras.some((c) => c.samples > 0), null, 'the first samples');
  const early = await hook(() => structuredClone(window.__glintStudio.state.wizard));
  // One whole replay of the take (200 frames), every camera enough.
  await waitFor(() => {
    const w = window.__glintStudio.state.wizard;
    return w.frames >= 210 && w.cameras.every((c) => c.enough);
  }, null, 'every camera enough after a whole replay', 30000);
  await page.click('#wizard-stop');
  await waitFor(() => window.__glintStudio.state.wizard.phase === 'idle', null, 'the take stopped');
  const w = await hook(() => structuredClone(window.__glintStudio.state.wizard));
  for (const [k, c] of w.cameras.entries()) {
    assert.ok(c.samples > early.cameras[k].samples, `${c.name}: ${c.samples} samples, ${early.cameras[k].samples} early on`);
    assert.ok(c.samples >= w.enough_samples && c.coverage >= w.enough_coverage, `${c.name} enough`);
    assert.equal(c.counts.length, w.grid.cols * w.grid.rows);
    assert.equal(c.counts.filter((n) => n > 0).length / c.counts.length, c.coverage);
    const label = await page.locator(`.wizard-cam[data-camera="${c.name}"] .wizard-label`).textContent();
    assert.match(label, new RegExp(`${c.name}: ${c.samples} samples, \\d+% \u2714 enough`));
  }
});

test('calibrating shows the progress and a rig as accurate as glint calibrate wand; saved to --rig only', async () => {
  await page.fill('#wizard-focal', String(FOCAL));
  await page.click('#wizard-calibrate');
  await waitFor(() => window.__glintStudio.state.wizard.result && window.__glintStudio.state.wizard.phase === 'idle',
    null, 'the calibration result', 30000);
  const w = await hook(() => structuredClone(window.__glintStudio.state.wizard));
  assert.equal(w.error, '');
  const progress = await hook(() => window.__glintStudio.state.wizardProgress);
  assert.ok(progress.includes('calibrate wand 5/5') && progress.length >= 3, `progress seen: ${progress.join(', ')}`);
  const r = w.result;
  console.log(`wizard calibration: ${r.frames} frames, ${r.seconds.toFixed(2)} s in the solver`);
  assert.equal(r.scale, 'three-marker wand');
  for (const c of r.cameras) assert.ok(c.rms_px > 0 && c.rms_px < 0.2, `${c.name}: RMS ${c.rms_px} px`);
  assert.ok(Math.abs(r.wand_check_mean_mm) < 1 && r.wand_check_std_mm < 1, `wand length error ${r.wand_check_mean_mm} +- ${r.wand_check_std_mm} mm`);
  // The calibrated frusta in the 3D view, and the result table in the page.
  const shown = await hook(() => window.__glintStudio.state.wizardRig);
  assert.equal(shown.length, 4);
  assert.match(await page.locator('#wizard-result').textContent(), /wand length error/);
  const shot = process.env.GLINT_STUDIO_WIZARD_SCREENSHOT ?? path.join(tmp, 'wizard.png');
  await page.locator('#wizard').screenshot({ path: shot });
  await page.screenshot({ path: shot.replace(/\.png$/, '-page.png') });  // with the calibrated frusta

  await page.click('#wizard-save');
  const saved = await savedRig(rigPath, null);
  assert.equal(saved.cameras.length, 4);
  for (const c of saved.cameras) {
    assert.equal(c.calibrated, true);
    assert.ok(c.wand_rms_px > 0 && c.wand_rms_px < 0.2);
    assert.equal(c.source.backend, 'playback');
  }
  // Where the wand was seen, beside the rig: as many complete wand frames as the calibration had.
  for (let k = 0; k < 100 && !existsSync(wandPath); ++k) await new Promise((res) => setTimeout(res, 50));
  const samples = trcSamples(wandPath);
  assert.ok(samples.length >= 3 * r.wand_samples && r.wand_samples > 150, `${samples.length} samples, ${r.wand_samples} wand frames`);
  assert.ok(existsSync(path.join(tmp, 'cli.wand.trc')), 'glint calibrate wand writes its wand samples too');
  const ours = pairError(saved, truth), theirs = pairError(cli, truth);
  console.log(`camera distances against the truth: wizard ${ours.toFixed(2)} mm, glint calibrate wand ${theirs.toFixed(2)} mm (RMS)`);
  assert.ok(ours <= 1.5 * theirs + 1.0, `wizard ${ours.toFixed(2)} mm, glint calibrate wand ${theirs.toFixed(2)} mm`);
  for (const c of saved.cameras) {
    const t = truth.cameras.find((x) => x.name === c.name);
    assert.ok(Math.abs(c.fx - t.fx) < 3, `${c.name}: fx ${c.fx}, true ${t.fx}`);
  }
});

test('the floor from an L-frame take puts the rig where glint calibrate wand --lframe does', async () => {
  await context.pages()[0].close().catch(() => {});
  await stopStudio(studio);
  const before = readFileSync(rigPath, 'utf8');
  studio = await startStudio(['--recording', lframe, '--rig', rigPath, '--port', '0', '--speed', '4']);
  page = await context.newPage();
  await page.goto(studio.url);
  await waitFor(() => window.__glintStudio?.state.hello && window.__glintStudio.state.wizard, null, 'hello and the wizard');
  // The wand samples of the rig's calibration in the volume layer, their count and file in the legend.
  const inFile = trcSamples(wandPath).length;
  await waitFor(() => window.__glintStudio.state.wandSamples && window.__glintStudio.state.volume, null, 'the wand samples');
  const ws = await hook(() => window.__glintStudio.state.wandSamples);
  assert.equal(ws.count, inFile);
  assert.equal(ws.file, wandPath);
  assert.ok(ws.cells > 0 && ws.cells_without >= 0 && ws.cells_without < ws.cells, `${ws.cells_without} of ${ws.cells} cells without`);
  const legend = await page.locator('#wand-label').textContent();
  assert.ok(legend.startsWith(`${inFile} wand samples from ${wandPath}`), legend);
  await hook(() => { window.__glintStudio.showWand(true); window.__glintStudio.showVolume(true); });
  assert.equal(await hook(() => window.__glintStudio.state.wandShown), true);
  console.log(`wand samples in the studio: ${legend}`);
  await page.click('#wizard-lframe');
  await waitFor(() => window.__glintStudio.state.wizard.floor || window.__glintStudio.state.wizard.error, null, 'the floor', 30000);
  const w = await hook(() => structuredClone(window.__glintStudio.state.wizard));
  assert.equal(w.error, '');
  assert.equal(w.floor.markers_found, 4);
  assert.ok(w.floor.rms_mm < 2, `floor fit ${w.floor.rms_mm} mm`);
  const wandBefore = readFileSync(wandPath, 'utf8');
  await page.click('#wizard-save');
  const saved = await savedRig(rigPath, before);
  // The wand samples moved onto the floor with the rig, and the restarted studio draws them: inside
  // the box of the wand's true markers (the floor frame is the truth's world frame).
  const box = truthBox();
  const inside = (b, t) => [0, 1, 2].every((a) => b[a] > t[a] - 0.03 && b[a + 3] < t[a + 3] + 0.03);
  assert.ok(!inside(ws.box, box), `before the floor (the root camera's frame) ${ws.box}`);
  await waitFor((old) => {
    const b = window.__glintStudio.state.wandSamples?.box;
    return b && b.some((x, k) => x !== old[k]);
  }, ws.box, 'the restarted studio drawing the samples on the floor', 30000);
  const after = await hook(() => window.__glintStudio.state.wandSamples);
  assert.ok(inside(after.box, box), `the page's samples on the floor ${after.box}, the truth's box ${box}`);
  assert.equal(after.count, inFile);
  const shot = process.env.GLINT_STUDIO_WIZARD_SCREENSHOT ?? path.join(tmp, 'wizard.png');
  await new Promise((res) => setTimeout(res, 300));
  await page.screenshot({ path: shot.replace(/\.png$/, '-wand.png') });  // the samples on the floor, with the map
  assert.notEqual(readFileSync(wandPath, 'utf8'), wandBefore);
  const moved = trcSamples(wandPath);
  for (const p of moved) assert.ok(inside([...p, ...p], box), `sample ${p} outside the true box ${box}`);
  assert.equal(moved.length, inFile);
  console.log(`wand samples on the floor: box ${(await hook(() => window.__glintStudio.state.wandSamples.box)).map((x) => x.toFixed(3))}, the truth's ${box.map((x) => x.toFixed(3))}`);
  const ours = centreError(saved), theirs = centreError(cli);
  console.log(`camera centres against the truth after the floor: wizard ${ours.toFixed(2)} mm, glint calibrate wand --lframe ${theirs.toFixed(2)} mm (RMS)`);
  assert.ok(ours <= 1.5 * theirs + 2.0, `wizard ${ours.toFixed(2)} mm, glint calibrate wand --lframe ${theirs.toFixed(2)} mm`);
});
