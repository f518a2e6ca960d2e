// Board calibration through the page in a real browser (Debian's chromium through Playwright):
// `glint studio` replays a rendered board take (`glint synth --scene board`: a ChArUco board carried
// through the volume of a 4-camera ring, 640 x 512); the Calibration panel's board mode detects the
// board in every camera's images (frames found and coverage filling in), calibrates, shows the result
// and saves the rig, which is compared with `glint calibrate board` on the same take and with the
// renderer's truth. Then a board take recorded from the page, and a board the take does not show
// (every camera failed, with why). The screenshot goes to GLINT_STUDIO_BOARD_SCREENSHOT.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync, existsSync, readdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { glint, openPage, startStudio, stopStudio, smallRing, savedRig, centres, pairError } from './common.mjs';

const tmp = mkdtempSync(path.join(tmpdir(), 'glint-board-test-'));
const take = path.join(tmp, 'board'), takes = path.join(tmp, 'takes');
const rigPath = path.join(tmp, 'rig.json');
const BOARD = 'charuco:4x5:0.2:0.75:DICT_4X4_50';
const FRAMES = 24;
let studio = null, context = null, page = null, truth = null, cli = null;

const hook = (fn, arg) => page.evaluate(fn, arg);
const wizard = () => hook(() => structuredClone(window.__glintStudio.state.wizard));
async function waitFor(fn, arg, what, timeout = 30000) {
  try {
    await page.waitForFunction(fn, arg, { timeout, polling: 50 });
  } catch (e) {
    const w = await hook(() => {
      const s = window.__glintStudio?.state.wizard;
      return JSON.stringify(s ? { phase: s.phase, progress: s.progress, error: s.error, board_take: s.board_take,
        cameras: s.board.cameras.map((c) => `${c.name} ${c.state} ${c.found}/${c.frames_done}`) } : null);
    }).catch(() => '');
    throw new Error(`timed out waiting for ${what}; wizard state: ${w.slice(0, 800)}`);
  }
}
// Runs a board calibration from the page and waits for its end.
async function calibrateBoard(board, intrinsics = false) {
  await hook(() => { window.__glintStudio.state.wizardProgress = []; });
  await page.fill('#wizard-board', board);
  await page.setChecked('#wizard-board-intrinsics', intrinsics);
  await page.click('#wizard-board-calibrate');
  // Started: a board-phase message seen, or already over for this board (a short take can start and
  // end between two polls). No call here repeats the board of the one before on the same wizard.
  const over = (b) => {
    const w = window.__glintStudio.state.wizard;
    return w.phase === 'idle' && w.board.spec === b && (w.error !== '' ||
      (w.board.cameras.length > 0 && w.board.cameras.every((c) => c.state === 'done' || c.state === 'failed')));
  };
  await waitFor(`(${over})(${JSON.stringify(board)}) || window.__glintStudio.state.wizardProgress.length > 0`, null,
    'the board calibration to start');
  await waitFor(`(${over})(${JSON.stringify(board)})`, null, 'the board calibration to end', 90000);
  return wizard();
}

before(async () => {
  const t0 = Date.now();
  truth = smallRing(tmp);
  glint(['synth', '--scene', 'board', '--board', BOARD, '--rig', path.join(tmp, 'small.json'), '--frames', String(FRAMES),
    '--rate', '30', '-q', '--out', take]);
  console.log(`rendering: ${((Date.now() - t0) / 1000).toFixed(1)} s`);
  const start = Date.now();
  glint(['calibrate', 'board', ...truth.cameras.map((c) => path.join(take, c.name)), '--board', BOARD,
    '--names', truth.cameras.map((c) => c.name).join(','), '-q', '--out', path.join(tmp, 'cli.json')]);
  console.log(`glint calibrate board: ${((Date.now() - start) / 1000).toFixed(1)} s`);
  cli = JSON.parse(readFileSync(path.join(tmp, 'cli.json'), 'utf8'));
  studio = await startStudio(['--recording', take, '--rig', rigPath, '--record-to', takes, '--port', '0', '--speed', '0.2']);
  ({ context, page } = await openPage(path.join(tmp, 'profile'), studio.url, { width: 1400, height: 1100 }));
  await waitFor(() => window.__glintStudio?.state.hello && window.__glintStudio.state.wizard, null, 'hello and the wizard');
});

after(async () => {
  await context?.close();
  await stopStudio(studio);
  rmSync(tmp, { recursive: true, force: true });
});

test('the replayed board take calibrates through the page as glint calibrate board does; saved to --rig', async () => {
  const error = (b) => hook((x) => window.__glintStudio.request(x).then(() => 'accepted', (e) => e.message), b);
  assert.match(await error({ type: 'wizard', action: 'calibrate_board' }), /board: expected the board/);
  assert.match(await error({ type: 'wizard', action: 'calibrate_board', board: 'charuco:4x5' }), /charuco/);
  assert.match(await error({ type: 'wizard', action: 'calibrate_board', board: BOARD, folder: '/etc' }), /field "folder": not expected/);
  assert.match(await error({ type: 'wizard', action: 'save' }), /nothing calibrated yet/);
  assert.equal((await wizard()).board_take, take);

  const t0 = Date.now();
  const w = await calibrateBoard(BOARD);
  console.log(`page: board calibration ${((Date.now() - t0) / 1000).toFixed(1)} s`);
  assert.equal(w.error, '');
  // Detection progress: every camera's frames counted up to the whole take, then the calibration.
  const progress = await hook(() => window.__glintStudio.state.wizardProgress);
  for (const c of truth.cameras)
    assert.ok(progress.includes(`detect ${c.name} ${FRAMES}/${FRAMES}`), `${c.name}: progress seen: ${progress.join(', ')}`);
  assert.ok(progress.includes('calibrate board 0/1'), progress.join(', '));
  assert.ok(progress.length >= 6, progress.join(', '));
  const b = w.board_result;
  console.log(`page: global RMS ${b.rms_px.toFixed(3)} px, ${b.board_poses} board poses, ${b.seconds.toFixed(2)} s; ` +
    b.cameras.map((c) => `${c.name} ${c.found}/${c.frames} ${Math.round(100 * c.coverage)}% ${c.rms_px.toFixed(3)} px`).join(', '));
  assert.deepEqual(b.failed, []);
  assert.equal(b.cameras.length, 4);
  for (const [k, c] of w.board.cameras.entries()) {
    assert.equal(c.state, 'done');
    assert.equal(c.frames_done, FRAMES);
    assert.ok(c.found >= FRAMES / 3 && c.found === b.cameras[k].found, `${c.name}: board in ${c.found} frames`);
    assert.equal(c.counts.length, w.board.grid.cols * w.board.grid.rows);
    assert.equal(c.counts.filter((n) => n > 0).length / c.counts.length, c.coverage);
    assert.ok(b.cameras[k].rms_px > 0 && b.cameras[k].rms_px < 0.5, `${c.name}: RMS ${b.cameras[k].rms_px} px`);
    const label = await page.locator(`#wizard-board-cameras .wizard-cam[data-camera="${c.name}"] .wizard-label`).textContent();
    assert.match(label, new RegExp(`${c.name}: board in ${c.found} of ${FRAMES}/${FRAMES} frames, \\d+% \u2714`));
  }
  assert.equal((await hook(() => window.__glintStudio.state.wizardRig)).length, 4);  // the calibrated frusta
  assert.match(await page.locator('#wizard-result').textContent(), /global RMS/);
  const shot = process.env.GLINT_STUDIO_BOARD_SCREENSHOT ?? path.join(tmp, 'board.png');
  await page.locator('#wizard').screenshot({ path: shot });

  await page.click('#wizard-save');
  const saved = await savedRig(rigPath, null);
  for (const c of saved.cameras) {
    assert.equal(c.calibrated, true);
    assert.ok(c.board_rms_px > 0 && c.board_rms_px < 0.5);
    assert.equal(c.wand_rms_px, undefined);
    assert.equal(c.source.backend, 'playback');
  }
  // The same code on the same images: the page's rig is the CLI's; both near the truth.
  const ours = pairError(saved, truth), theirs = pairError(cli, truth);
  const mine = centres(saved), cli_c = centres(cli);
  const apart = Math.max(...Object.keys(mine).map((k) => Math.hypot(...mine[k].map((v, i) => v - cli_c[k][i]))));
  console.log(`camera distances against the truth (RMS): page ${ours.toFixed(2)} mm, glint calibrate board ${theirs.toFixed(2)} mm; ` +
    `centres page vs CLI at most ${(1000 * apart).toFixed(3)} mm apart`);
  assert.ok(apart < 1e-4, `page and CLI rigs differ by ${1000 * apart} mm`);
  // The truth: a board carried through a 4 m ring covers each image sparsely, so the intrinsics the
  // board views give (principal point, distortion) are off, and the centres by ~30 mm.
  assert.ok(ours < 50, `page: ${ours.toFixed(2)} mm from the truth`);
  for (const c of saved.cameras) {
    const t = truth.cameras.find((x) => x.name === c.name);
    assert.ok(Math.abs(c.fx / t.fx - 1) < 0.02, `${c.name}: fx ${c.fx}, true ${t.fx}`);
  }
});

test('a board take recorded from the page calibrates too; a board it does not show fails per camera, saying why', async () => {
  // The studio restarted on the saved rig: a new wizard, no result yet.
  await waitFor(() => window.__glintStudio.state.wizard?.board_result === null && window.__glintStudio.state.wizard.board_take,
    null, 'the studio again');
  await page.waitForSelector('#wizard-board-record:not([hidden])');
  const folder = path.join(takes, 'take001');
  const recorded = () => (existsSync(path.join(folder, 'cam3')) ? readdirSync(path.join(folder, 'cam3')).length : 0);
  // A whole loop of the replayed take (FRAMES frames at 6 fps): every board pose once, wherever the
  // replay was when the recording began: measured 18.71 mm from the truth, as the whole take. With 10
  // frames (a third of the poses, which third by chance) one run was 66 mm off.
  await page.click('#wizard-board-record');
  for (const start = Date.now(); recorded() < FRAMES; await new Promise((r) => setTimeout(r, 50)))
    assert.ok(Date.now() - start < 30000, `${folder}: ${recorded()} frames of cam3 after 30 s`);
  await waitFor(() => window.__glintStudio.state.status?.recording, null, 'the status saying so');
  await page.click('#wizard-board-record');
  await waitFor((f) => window.__glintStudio.state.wizard.board_take === f, folder, 'the recorded take as the board take');
  const frames = readdirSync(path.join(folder, 'cam0')).length;
  let t0 = Date.now();
  let w = await calibrateBoard(BOARD, true);  // the saved rig's intrinsics as known: a short take
  console.log(`page: board calibration of the recorded take ${((Date.now() - t0) / 1000).toFixed(1)} s`);
  assert.equal(w.error, '');
  const b = w.board_result;
  const off = pairError({ cameras: b.rig }, truth);
  console.log(`recorded take: ${frames} frames of cam0; global RMS ${b.rms_px.toFixed(3)} px; distances against the truth ` +
    `${off.toFixed(2)} mm`);
  assert.ok(frames >= FRAMES && off < 30, `${frames} frames, ${off.toFixed(2)} mm from the truth`);
  assert.equal(b.cameras.length, 4);
  assert.deepEqual(b.failed, []);

  // A board with other markers: found by no camera; each camera's cell says why, nothing to save.
  t0 = Date.now();
  w = await calibrateBoard('charuco:4x5:0.2:0.75:DICT_5X5_50');
  console.log(`page: a board not in the take ${((Date.now() - t0) / 1000).toFixed(1)} s`);
  assert.match(w.error, /board calibration failed: calibrate board: 0 of 4 cameras found the board/);
  for (const c of w.board.cameras) {
    assert.equal(c.state, 'failed');
    assert.match(c.error, new RegExp(`camera "${c.name}": .*found in none of the \\d+ images`));
    assert.match(await page.locator(`#wizard-board-cameras .wizard-cam[data-camera="${c.name}"]`).getAttribute('class'), /failed/);
  }
  assert.equal(w.board_result, null);
  const error = await hook(() => window.__glintStudio.request({ type: 'wizard', action: 'save' }).then(() => 'accepted', (e) => e.message));
  assert.match(error, /nothing calibrated yet/);
});
