// Glint Studio in a real browser: Debian's chromium, headless, driven by Playwright, against
// `glint studio` replaying a rendered synthetic recording (a 4-camera ring at 640 x 512 watching the
// walker). Run by ctest (studio/CMakeLists.txt) with GLINT_BIN = the glint binary; the screenshot
// goes to GLINT_STUDIO_SCREENSHOT (default: the test's temporary folder).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdtempSync, readdirSync, readFileSync, writeFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { CHROMIUM, ARGS, glint, startStudio, stopStudio, smallRing } from './common.mjs';

const tmp = mkdtempSync(path.join(tmpdir(), 'glint-studio-test-'));
const rec = path.join(tmp, 'rec');
const rigPath = path.join(tmp, 'rig.json');
let studio = null, url = null, context = null, page = null;

const hook = (fn, arg) => page.evaluate(fn, arg);
async function waitFor(fn, arg, what, timeout = 20000) {
  try {
    await page.waitForFunction(fn, arg, { timeout, polling: 50 });
  } catch (e) {
    throw new Error(`timed out waiting for ${what}`);
  }
}

before(async () => {
  smallRing(tmp);
  glint(['synth', '--scene', 'walker', '--rig', path.join(tmp, 'small.json'), '--frames', '120', '--reflections', '1',
    '-q', '--out', rec]);
  writeFileSync(rigPath, readFileSync(path.join(rec, 'rig.json')));
  const s = await startStudio(['--rig', rigPath, '--recording', rec, '--port', '0', '--speed', '0.5',
    '--record-to', path.join(tmp, 'takes'), '--stream', 'udp://127.0.0.1:47917']);
  studio = s;
  url = s.url;
  context = await chromium.launchPersistentContext(path.join(tmp, 'profile'), {
    executablePath: CHROMIUM, headless: true, args: ARGS, viewport: { width: 1400, height: 900 },
  });
  page = context.pages()[0] ?? await context.newPage();
  await page.goto(url);
  await waitFor(() => window.__glintStudio?.state.hello && window.__glintStudio.state.status, null, 'hello and status');
});

after(async () => {
  await context?.close();
  await stopStudio(studio);
  rmSync(tmp, { recursive: true, force: true });
});

test('every tile shows as many blobs as glint detect finds in its frame', async () => {
  await waitFor(() => ['cam0', 'cam1', 'cam2', 'cam3'].every((c) => window.__glintStudio.state.pictures[c]), null,
    'a picture of every camera');
  const pictures = await hook(() => structuredClone(window.__glintStudio.state.pictures));
  let total = 0;
  for (const [name, pic] of Object.entries(pictures)) {
    const file = path.join(rec, name, `${String(pic.frame).padStart(6, '0')}.png`);
    const detected = JSON.parse(glint(['detect', file, '--json'])).blobs.length;
    assert.equal(pic.blobs, detected, `${name} frame ${pic.frame}: the tile shows ${pic.blobs} blobs, glint detect finds ${detected}`);
    total += detected;
  }
  assert.ok(total > 4, `only ${total} blobs in 4 cameras`);
  // The tile's own text says the same.
  const text = await page.locator('.tile[data-camera="cam0"] .blobs').textContent();
  assert.match(text, /^\d+ blobs$/);
});

test('the threshold set in the page changes the blobs the detector reports, and is saved in the rig file', async () => {
  await waitFor(() => window.__glintStudio.state.status.cameras[0].blobs_per_frame > 0, null,
    'cam0 reporting blobs before the change');
  const input = page.locator('.tile[data-camera="cam0"] input.threshold');
  await input.fill('256');
  await input.dispatchEvent('change');
  await input.blur();  // the tile's input then follows the threshold the status reports
  // A status of a whole interval after the change: the detector's own count.
  await waitFor(() => {
    const s = window.__glintStudio.state.status;
    return s.cameras[0].threshold === 256 && s.cameras[0].blobs_per_frame === 0;
  }, null, 'cam0 reporting no blobs at threshold 256 (above every 8-bit pixel)', 15000);
  await waitFor(() => {
    const c = window.__glintStudio.state.status.cameras;
    return c[0].threshold === 256 && c[1].threshold === 48 && c[1].blobs_per_frame > 0;
  }, null, 'cam1 keeping threshold 48 and its blobs');
  await waitFor(() => window.__glintStudio.state.pictures.cam0.blobs === 0, null, 'a cam0 picture without blobs');
  const saved = JSON.parse(readFileSync(rigPath, 'utf8'));
  assert.equal(saved.cameras[0].source.threshold, 256);
  assert.equal(saved.cameras[0].source.backend, 'playback');
  const r = await hook(() => window.__glintStudio.request({ type: 'set_threshold', camera: 'all', value: 48 }));
  assert.match(r.message, /threshold 48 for cam0, cam1, cam2, cam3/);
  await waitFor(() => window.__glintStudio.state.status.cameras[0].blobs_per_frame > 0.5, null, 'cam0 blobs again');
});

test('bad control messages are answered with an error naming the field', async () => {
  const error = (body) => hook((b) => window.__glintStudio.request(b).then(() => 'accepted', (e) => e.message), body);
  assert.match(await error({ type: 'set_threshold', camera: 'cam0', value: 0 }), /value 0: out of range; expected 1\.\.65535/);
  assert.match(await error({ type: 'set_threshold', camera: 'cam0', value: 'x' }), /value: expected an integer/);
  assert.match(await error({ type: 'set_threshold', camera: 'nope', value: 9 }), /camera "nope": no such camera/);
  assert.match(await error({ type: 'set_threshold', camera: 'cam0', value: 9, path: '/etc' }), /field "path": not expected/);
  assert.match(await error({ type: 'rm', camera: 'cam0' }), /type "rm": unknown/);
  assert.match(await error({ type: 'review_frame', frame: 100000 }), /frame 100000: out of range/);
  const errors = await hook(() => window.__glintStudio.state.errors.length);
  await hook(() => window.__glintStudio.sendRaw('{not json'));
  await waitFor((n) => window.__glintStudio.state.errors.length > n, errors, 'the error for a message that is not JSON');
  assert.ok(await hook(() => window.__glintStudio.state.connected), 'the connection survives');
});

test('a reflection mask learnt from the page drops the static reflection, and clearing it brings it back', async () => {
  const r = await hook(() => window.__glintStudio.request({ type: 'mask', camera: 'cam3', action: 'learn', frames: 12 }));
  assert.match(r.message, /learning the reflection mask of cam3 from 12 frames/);
  // The learner sees the frames the picture encoder (nice 10) takes: slow on a loaded machine.
  await waitFor(() => window.__glintStudio.state.masks.cam3 > 0, null, 'the cam3 mask learnt', 60000);
  const masked = await hook(() => window.__glintStudio.state.masks.cam3);
  assert.ok(masked < 0.01 * 640 * 512, `${masked} pixels masked: more than the reflection`);
  const maskFile = path.join(tmp, 'rig.mask.cam3.pgm');
  assert.ok(existsSync(maskFile), 'the mask saved beside the rig');
  assert.match(await page.locator('.tile[data-camera="cam3"] .mask-state').textContent(), /mask: \d+ px/);
  // Every later picture of cam3 lacks the reflection: fewer blobs than glint detect finds.
  const after = async () => {
    const f = await hook(() => window.__glintStudio.state.pictures.cam3.frame);
    await waitFor((k) => window.__glintStudio.state.pictures.cam3.frame !== k, f, 'a new cam3 picture');
    const pic = await hook(() => structuredClone(window.__glintStudio.state.pictures.cam3));
    const file = path.join(rec, 'cam3', `${String(pic.frame).padStart(6, '0')}.png`);
    return { pic, detected: JSON.parse(glint(['detect', file, '--json'])).blobs.length };
  };
  const masked1 = await after();
  assert.ok(masked1.pic.blobs < masked1.detected, `frame ${masked1.pic.frame}: ${masked1.pic.blobs} blobs with the mask, glint detect ${masked1.detected}`);
  await hook(() => window.__glintStudio.request({ type: 'mask', camera: 'cam3', action: 'clear' }));
  await waitFor(() => window.__glintStudio.state.masks.cam3 === 0, null, 'the cam3 mask cleared');
  assert.ok(!existsSync(maskFile), 'the mask file removed');
  const cleared = await after();
  assert.equal(cleared.pic.blobs, cleared.detected, `frame ${cleared.pic.frame} after clearing`);
  const error = await hook(() => window.__glintStudio.request({ type: 'mask', camera: 'cam3', action: 'burn' }).then(() => 'accepted', (e) => e.message));
  assert.match(error, /action: expected "learn" or "clear"/);
});

test('the streams being sent are listed in the page', async () => {
  await waitFor(() => window.__glintStudio.state.streams.length === 1 && window.__glintStudio.state.streams[0].frames_sent > 0,
    null, 'the udp stream listed with frames sent');
  const first = await hook(() => window.__glintStudio.state.streams[0]);
  assert.equal(first.url, 'udp://127.0.0.1:47917');
  await waitFor((n) => window.__glintStudio.state.streams[0].frames_sent > n, first.frames_sent, 'more frames sent');
  assert.match(await page.locator('#streams').textContent(), /udp:\/\/127\.0\.0\.1:47917 \d+ frames sent/);
});

test('the 3D view holds the reconstructed markers', async () => {
  await waitFor(() => window.__glintStudio.scene.markers().length >= 5, null, 'at least 5 markers in the 3D view');
  const { markers, live } = await hook(() => ({
    markers: window.__glintStudio.scene.markers(), live: window.__glintStudio.state.markers.markers.length }));
  assert.equal(await hook(() => window.__glintStudio.scene.error()), null);
  assert.ok(Math.abs(markers.length - live) <= 2, `${markers.length} markers in the scene, ${live} in the last message`);
  for (const m of markers) {
    assert.ok(['measured', 'predicted', 'filled'].includes(m.prov));
    // The walker stays inside the volume: |x|, |y| < 3 m, 0 <= z < 2 m (a predicted marker may
    // overshoot a little while the machine is loaded).
    const slack = m.prov === 'predicted' ? 0.3 : 0.05;
    assert.ok(Math.abs(m.p[0]) < 3 && Math.abs(m.p[1]) < 3 && m.p[2] > -slack && m.p[2] < 2.2, JSON.stringify(m));
    // The 95 % ellipsoid's largest semi-axis, m: a measured marker's is well under the 3 cm sphere (a
    // fraction of a millimetre where three or four cameras see it; several millimetres along the
    // line of two facing cameras of this 4-camera ring).
    assert.ok(m.ellipsoid >= 0 && (m.prov !== 'measured' || m.ellipsoid < 0.03), JSON.stringify(m));
  }
  // Each measured marker of the stream carries its ellipsoid: 9 finite numbers (semi-axes as columns).
  const sent = await hook(() => window.__glintStudio.state.markers.markers);
  for (const m of sent.filter((x) => x.prov === 'measured'))
    assert.ok(Array.isArray(m.ell) && m.ell.length === 9 && m.ell.every(Number.isFinite), JSON.stringify(m));
  // The default framing holds the whole rig and the markers (it once showed only cam1's frustum).
  const framing = await hook(() => window.__glintStudio.scene.framing());
  assert.equal(framing.cameras.length, 4);
  for (const c of framing.cameras) assert.ok(c.inside, `${c.name} is outside the default 3D view`);
  assert.ok(framing.markers.filter((x) => x).length >= framing.markers.length - 1,
    `${framing.markers.filter((x) => !x).length} of ${framing.markers.length} markers outside the view`);
  const shot = process.env.GLINT_STUDIO_SCREENSHOT ?? path.join(tmp, 'studio.png');
  await page.screenshot({ path: shot });
  const png = readFileSync(shot);
  assert.ok(png.length > 20000, `screenshot of ${png.length} bytes`);
});

test('the map of the volume in the 3D view agrees with glint rig-map on the same rig', async () => {
  await waitFor(() => window.__glintStudio.state.volume !== null, null, 'the volume message');
  const v = await hook(() => window.__glintStudio.state.volume);
  assert.ok(v.points > 1000 && v.triangulable > 0, JSON.stringify(v));
  // The same grid through the command line: the share seen by 2+ cameras and the worst precision.
  const out = glint(['rig-map', rigPath, '--spacing', String(v.spacing), '--out', path.join(tmp, 'map.png')]);
  const grid = out.match(/grid: (\d+) x (\d+) x (\d+) points/);
  assert.ok(grid, out);
  assert.equal(Number(grid[1]) * Number(grid[2]) * Number(grid[3]), v.points);
  const seen = Number(out.match(/seen by >= 2 cameras: ([\d.]+) %/)[1]);
  assert.ok(Math.abs(100 * v.triangulable / v.points - seen) < 0.1, `page ${100 * v.triangulable / v.points} %, rig-map ${seen} %`);
  const worst = Number(out.match(/worst ([\d.]+) mm/)[1]);
  assert.ok(Math.abs(v.worst_mm - worst) <= 0.01 + 0.001 * worst, `page worst ${v.worst_mm} mm, rig-map ${worst} mm`);
  // Shown on request, hidden by default.
  assert.equal(await hook(() => window.__glintStudio.state.volumeShown), false);
  await hook(() => window.__glintStudio.showVolume(true));
  assert.equal(await hook(() => window.__glintStudio.state.volumeShown), true);
  if (process.env.GLINT_STUDIO_VOLUME_SCREENSHOT) {  // the README's picture of the layer
    await page.waitForTimeout(500);
    await page.screenshot({ path: process.env.GLINT_STUDIO_VOLUME_SCREENSHOT });
  }
  await hook(() => window.__glintStudio.showVolume(false));
});

test('review: a scrubbed frame shows every camera with its blobs and the reconstructed markers', async () => {
  await waitFor(() => /^reconstruction ready/.test(document.getElementById('review-state').textContent), null,
    'the offline reconstruction', 30000);
  await hook(() => window.__glintStudio.setReviewing(true));
  await hook(() => window.__glintStudio.setReviewFrame(60));
  await waitFor(() => {
    const s = window.__glintStudio.state;
    return s.review?.frame === 60 && ['cam0', 'cam1', 'cam2', 'cam3'].every((c) => s.pictures[c]?.review && s.pictures[c].frame === 60);
  }, null, 'frame 60 of every camera');
  const { pictures, review, scene } = await hook(() => ({
    pictures: structuredClone(window.__glintStudio.state.pictures), review: window.__glintStudio.state.review,
    scene: window.__glintStudio.scene.markers() }));
  for (const [name, pic] of Object.entries(pictures)) {
    const detected = JSON.parse(glint(['detect', path.join(rec, name, '000060.png'), '--json'])).blobs.length;
    assert.equal(pic.blobs, detected, `${name}: review shows ${pic.blobs} blobs, glint detect finds ${detected}`);
  }
  assert.ok(review.markers.length >= 6, `${review.markers.length} markers in review frame 60`);
  assert.ok(review.markers.every((m) => ['measured', 'predicted', 'filled'].includes(m.prov)));
  assert.equal(scene.length, review.markers.length);
  // A threshold changed while reviewing redraws the reviewed frame with the new blobs.
  const input = page.locator('.tile[data-camera="cam2"] input.threshold');
  await input.fill('256');
  await input.dispatchEvent('change');
  await waitFor(() => window.__glintStudio.state.pictures.cam2.review && window.__glintStudio.state.pictures.cam2.blobs === 0,
    null, 'the reviewed cam2 frame redrawn without blobs');
  await hook(() => window.__glintStudio.request({ type: 'set_threshold', camera: 'cam2', value: 48 }));
  await hook(() => window.__glintStudio.setReviewing(false));
});

test('the record button records a take into the folder named on the command line', async () => {
  await page.locator('#record').click();
  await waitFor(() => window.__glintStudio.state.status.recording === true, null, 'recording');
  await page.waitForTimeout(1500);
  await page.locator('#record').click();
  await waitFor(() => window.__glintStudio.state.status.recording === false, null, 'recording stopped');
  const take = path.join(tmp, 'takes', 'take001');
  const info = glint(['info', take]);
  assert.match(info, /cam0/, info);
  const frames = readdirSync(path.join(take, 'cam0')).filter((f) => f.endsWith('.pgm')).length;
  assert.ok(frames >= 20, `take001/cam0 holds ${frames} frames`);
  assert.ok(existsSync(path.join(take, 'blobs.csv')));
  const error = await hook(() => window.__glintStudio.request({ type: 'record', on: 'yes' }).then(() => 'accepted', (e) => e.message));
  assert.match(error, /on: expected true/);
});

test('another address than 127.0.0.1 requires the token printed at start-up', async () => {
  const s = await startStudio(['--rig', rigPath, '--recording', rec, '--port', '0', '--bind', '127.0.0.2', '--speed', '0.2']);
  try {
    const token = new URL(s.url).searchParams.get('token');
    assert.match(token ?? '', /^[0-9a-f]{32}$/);
    const base = s.url.split('?')[0];
    assert.equal((await fetch(base)).status, 403);
    assert.equal((await fetch(`${base}?token=${'0'.repeat(32)}`)).status, 403);
    assert.equal((await fetch(s.url)).status, 200);
    assert.equal((await fetch(`${base}../../etc/passwd`)).status, 404);
    const p2 = await context.newPage();
    const opened = await p2.evaluate((u) => new Promise((resolve) => {
      const ws = new WebSocket(u);
      ws.onopen = () => resolve('open');
      ws.onerror = () => resolve('refused');
    }), base.replace('http', 'ws') + 'ws');
    assert.equal(opened, 'refused');
    await p2.goto(s.url);
    await p2.waitForFunction(() => window.__glintStudio?.state.hello, null, { timeout: 15000 });
    await p2.close();
  } finally {
    await stopStudio(s);
  }
});
