// A camera bumped mid-take, in a real browser (Debian's chromium through Playwright): `glint studio`
// replays a rendered take of the 4-camera ring (640 x 512, 30 Hz, 30 markers moving through the
// volume, as the monitor's own tests move them: tests/live/bumped_take.h) in which cam1 is turned by 0.2 degrees about its centre at 6.3 s (`glint synth --bump`). The page must
// mark cam1 as moved and left out within 5 s of the bump (take time), then back in use with its
// re-estimated pose, and its "save refined rig" button must write a rig whose cam1 is the bumped
// truth, without touching the rig file. Screenshots of cam1's tile (moved, back in use) go to the
// folder GLINT_STUDIO_DRIFT_SCREENSHOTS when set (docs/figures/studio_drift_*.png).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdtempSync, readFileSync, writeFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { glint, openPage, startStudio, stopStudio, smallRing, centres, dist } from './common.mjs';

const BUMP_S = 6.3;
const tmp = mkdtempSync(path.join(tmpdir(), 'glint-drift-test-'));
const rec = path.join(tmp, 'rec');
const rigPath = path.join(tmp, 'rig.json');
let studio = null, context = null, page = null, rigText = null, bumpedTruth = null;

// 30 markers on slow loops through the volume for 24 s (a motion file in Glint's CSV, metres).
function cloudMotion(file) {
  const names = Array.from({ length: 30 }, (_, k) => ['x', 'y', 'z'].map((a) => `m${k}_${a}`).join(','));
  const lines = [`frame,time,${names.join(',')}`];
  for (let f = 0; f <= 24 * 60; f++) {
    const t = f / 60, row = [f, t.toFixed(6)];
    for (let k = 0; k < 30; k++)
      row.push((1.1 * Math.sin(0.5 * t + 0.4 * k)).toFixed(5), (1.1 * Math.cos(0.37 * t + 0.9 * k)).toFixed(5),
        (1.0 + 0.6 * Math.sin(0.3 * t + 1.3 * k)).toFixed(5));
    lines.push(row.join(','));
  }
  writeFileSync(file, `${lines.join('\n')}\n`);
}

const hook = (fn, arg) => page.evaluate(fn, arg);
async function waitFor(fn, arg, what, timeout = 30000) {
  try {
    await page.waitForFunction(fn, arg, { timeout, polling: 50 });
  } catch (e) {
    const w = await hook(() => {
      const s = window.__glintStudio?.state;
      return JSON.stringify({ watch: s?.watch, log: window.__driftLog, drops: s?.status?.cameras.map((c) => c.drops),
        sets_dropped: s?.status?.sets_dropped, output: s?.status?.frames_output, runs: s?.status?.runs });
    }).catch(() => '');
    throw new Error(`timed out waiting for ${what}: ${w.slice(0, 3000)}`);
  }
}

// Rotation angle between two row-major 3 x 3 rotation matrices, degrees.
function angleDeg(a, b) {
  let trace = 0;
  for (let i = 0; i < 3; i++) for (let k = 0; k < 3; k++) trace += a[3 * i + k] * b[3 * i + k];
  return Math.acos(Math.min(1, Math.max(-1, (trace - 1) / 2))) * 180 / Math.PI;
}

before(async () => {
  smallRing(tmp);
  cloudMotion(path.join(tmp, 'cloud.csv'));
  const rendered = path.join(tmp, 'rendered');
  glint(['synth', '--motion', path.join(tmp, 'cloud.csv'), '--rig', path.join(tmp, 'small.json'), '--rate', '30',
    '--duration', '22', '--bump', `cam1:${BUMP_S}:0.2`, '-q', '--out', rendered]);
  rigText = readFileSync(path.join(rendered, 'rig.json'), 'utf8');
  bumpedTruth = JSON.parse(readFileSync(path.join(rendered, 'truth', 'rig_bumped.json'), 'utf8'));
  // The take as glint live records it (PGM frames and their detected blobs): PNG decoding of four
  // cameras in real time beside the browser is more than this machine keeps up with.
  const replay = JSON.parse(rigText);
  for (const c of replay.cameras) c.source = { backend: 'playback', folder: rendered, realtime: false };
  writeFileSync(path.join(tmp, 'replay.json'), JSON.stringify(replay));
  glint(['live', '--rig', path.join(tmp, 'replay.json'), '--record', rec, '--no-fill']);
  writeFileSync(rigPath, rigText);
  // At half speed: the 5 s are take time, and the replay keeps up on a loaded machine.
  studio = await startStudio(['--rig', rigPath, '--recording', rec, '--port', '0', '--speed', '0.5']);
  ({ context, page } = await openPage(path.join(tmp, 'profile'), studio.url));
  await waitFor(() => window.__glintStudio?.state.hello && document.querySelector('.tile[data-camera="cam1"] .watch'),
    null, 'hello and the tiles');
  // Every change of a tile's monitor line, with the take time of the markers the page shows then.
  await hook(() => {
    window.__driftLog = [];
    for (const el of document.querySelectorAll('.tile')) {
      const line = el.querySelector('.watch');
      new MutationObserver(() => window.__driftLog.push({
        camera: el.dataset.camera, text: line.textContent, t: window.__glintStudio.state.markers?.t ?? null,
        frame: window.__glintStudio.state.markers?.frame ?? null,
        pairs: window.__glintStudio.state.watch.find((w) => w.name === el.dataset.camera)?.window_pairs,
        drops: window.__glintStudio.state.status?.sets_dropped,
      })).observe(line, { childList: true, characterData: true, subtree: true });
    }
  });
});

after(async () => {
  await context?.close();
  await stopStudio(studio);
  rmSync(tmp, { recursive: true, force: true });
});

test('a camera bumped mid-take is shown moved within 5 s, then back in use, and its refined rig is saved on request', async () => {
  const error = await hook(() => window.__glintStudio.request({ type: 'save_refined_rig' }).then(() => 'accepted', (e) => e.message));
  assert.match(error, /no camera has been re-estimated yet/);
  await waitFor(() => /^in use/.test(document.querySelector('.tile[data-camera="cam1"] .watch').textContent), null,
    'cam1 in use (its normal residuals learnt)', 40000);
  await waitFor(() => /^MOVED/.test(document.querySelector('.tile[data-camera="cam1"] .watch').textContent), null,
    'cam1 shown moved', 80000);
  const log = await hook(() => window.__driftLog);
  const shown = log.find((e) => e.camera === 'cam1' && /^MOVED/.test(e.text));
  assert.ok(shown && shown.t !== null, JSON.stringify(log));
  // The first pass of the replay (the studio loops it): the take time the page was at when it said so.
  assert.ok(shown.t >= BUMP_S && shown.t - BUMP_S <= 5.0,
    `cam1 shown moved at take time ${shown.t} s, the bump at ${BUMP_S} s: ${JSON.stringify(log)}`);
  assert.ok(await hook(() => document.querySelector('.tile[data-camera="cam1"]').classList.contains('moved')));
  const moved = await hook(() => window.__glintStudio.state.watch.find((w) => w.name === 'cam1'));
  assert.equal(moved.left_out, true);
  assert.ok(moved.excess_px >= 0.5, JSON.stringify(moved));
  assert.match(shown.text, /left out, re-estimating its pose \(residuals \d+\.\d\d px above normal\)/);
  const shots = process.env.GLINT_STUDIO_DRIFT_SCREENSHOTS;
  const tile = page.locator('.tile[data-camera="cam1"]');
  if (shots) await tile.screenshot({ path: path.join(shots, 'studio_drift_moved.png') });

  await waitFor(() => /^back in use/.test(document.querySelector('.tile[data-camera="cam1"] .watch').textContent), null,
    'cam1 back in use with its re-estimated pose', 80000);
  if (shots) await tile.screenshot({ path: path.join(shots, 'studio_drift_back.png') });
  // No other camera was ever said to have moved.
  const others = (await hook(() => window.__driftLog)).filter((e) => e.camera !== 'cam1' && /MOVED/.test(e.text));
  assert.deepEqual(others, []);

  const button = page.locator('.tile[data-camera="cam1"] .save-refined');
  assert.ok(await button.isVisible());
  await button.click();
  await waitFor(() => window.__glintStudio.state.refinedRig !== null, null, 'the refined rig written');
  const answer = await hook(() => window.__glintStudio.state.refinedRig);
  assert.equal(answer.file, path.join(tmp, 'rig.refined.json'));
  assert.deepEqual(answer.cameras, ['cam1']);
  assert.equal(readFileSync(rigPath, 'utf8'), rigText, 'the rig file is left as it was');
  const refined = JSON.parse(readFileSync(answer.file, 'utf8'));
  const calibrated = JSON.parse(rigText);
  const truth = bumpedTruth;
  const cam = (rig, name) => rig.cameras.find((c) => c.name === name);
  for (const name of ['cam0', 'cam2', 'cam3']) {
    assert.deepEqual(cam(refined, name).R, cam(calibrated, name).R, name);
    assert.deepEqual(cam(refined, name).t, cam(calibrated, name).t, name);
  }
  const centreMm = 1000 * dist(centres(refined).cam1, centres(truth).cam1);
  const turnDeg = angleDeg(cam(refined, 'cam1').R, cam(truth, 'cam1').R);
  const before = angleDeg(cam(calibrated, 'cam1').R, cam(truth, 'cam1').R);
  console.log(`cam1 refined: centre ${centreMm.toFixed(3)} mm, rotation ${turnDeg.toFixed(4)} deg from the bumped truth ` +
    `(the calibrated pose: ${before.toFixed(3)} deg); shown moved at ${shown.t.toFixed(2)} s (bump ${BUMP_S} s)`);
  assert.ok(centreMm < 0.2, `cam1 centre ${centreMm} mm from the bumped truth`);
  assert.ok(turnDeg < 0.01, `cam1 rotation ${turnDeg} deg from the bumped truth`);
  assert.ok(existsSync(answer.file));
});
