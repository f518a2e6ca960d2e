// What the browser tests share: the glint binary and Debian's chromium, glint studio started and
// stopped, and the small 4-camera ring they render their recordings with.
import { spawn, execFileSync } from 'node:child_process';
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';

export const GLINT = process.env.GLINT_BIN ?? path.resolve('../../../build/apps/glint');
export const CHROMIUM = process.env.GLINT_CHROMIUM ?? '/usr/bin/chromium';
export const ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
  '--enable-unsafe-swiftshader'];

export function glint(args) {
  return execFileSync(GLINT, args, { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
}

// Starts `glint studio ARGS` and resolves with its process and the URL it prints.
export function startStudio(args) {
  return new Promise((resolve, reject) => {
    const p = spawn(GLINT, ['studio', ...args], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '', err = '';
    const timer = setTimeout(() => reject(new Error(`glint studio printed no URL: ${out} ${err}`)), 20000);
    p.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/open (http:\/\/\S+)/);
      if (m) { clearTimeout(timer); resolve({ p, url: m[1] }); }
    });
    p.stderr.on('data', (d) => { err += d; });
    p.on('exit', (code) => { clearTimeout(timer); reject(new Error(`glint studio exited (${code}): ${err}`)); });
  });
}

export function stopStudio(s) {
  return new Promise((resolve) => {
    if (!s || s.p.exitCode !== null) { resolve(); return; }
    s.p.removeAllListeners('exit');
    s.p.on('exit', () => resolve());
    s.p.kill('SIGTERM');
    setTimeout(() => { s.p.kill('SIGKILL'); resolve(); }, 5000);
  });
}

// A 640 x 512 version of the 4-camera ring (focal length and principal point halved), written to
// DIR/small.json; returns the rig.
export function smallRing(dir) {
  glint(['synth', '--scene', 'walker', '--frames', '1', '-q', '--out', path.join(dir, 'ring')]);
  const ring = JSON.parse(readFileSync(path.join(dir, 'ring', 'rig.json'), 'utf8'));
  for (const c of ring.cameras) {
    c.width /= 2; c.height /= 2; c.fx /= 2; c.fy /= 2;
    c.cx = (c.cx + 0.5) / 2 - 0.5; c.cy = (c.cy + 0.5) / 2 - 0.5;
  }
  writeFileSync(path.join(dir, 'small.json'), JSON.stringify(ring));
  return ring;
}

// The rig file at `file` once it exists and differs from `before` (the studio writes it atomically).
export async function savedRig(file, before, timeout = 10000) {
  for (const start = Date.now(); Date.now() - start < timeout; await new Promise((r) => setTimeout(r, 50))) {
    if (!existsSync(file)) continue;
    const text = readFileSync(file, 'utf8');
    if (text !== before) return JSON.parse(text);
  }
  throw new Error(`${file}: not written within ${timeout} ms`);
}

// Camera centres of a rig (name -> [x, y, z]): a rig file's cameras hold cam_from_world as "R"
// (row-major) and "t", the centre is -R^T t; the page's cameras (protocol.h) hold "centre".
export const centres = (rig) => Object.fromEntries(rig.cameras.map((c) => {
  if (c.centre) return [c.name, c.centre];
  const { R, t } = c;
  return [c.name, [0, 1, 2].map((k) => -(R[k] * t[0] + R[3 + k] * t[1] + R[6 + k] * t[2]))];
}));
export const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
// RMS error of every camera-to-camera distance against the truth's (mm): independent of the world frame.
export function pairError(rig, truth) {
  const c = centres(rig), t = centres(truth), names = Object.keys(t);
  let sum = 0, n = 0;
  for (let i = 0; i < names.length; i++)
    for (let j = i + 1; j < names.length; j++) {
      const e = dist(c[names[i]], c[names[j]]) - dist(t[names[i]], t[names[j]]);
      sum += e * e; n++;
    }
  return 1000 * Math.sqrt(sum / n);
}

// Debian's chromium, headless with a fresh profile in `profileDir`, on the page at `url`: {context, page}.
export async function openPage(profileDir, url, viewport = { width: 1400, height: 1000 }) {
  const context = await chromium.launchPersistentContext(profileDir, {
    executablePath: CHROMIUM, headless: true, args: ARGS, viewport,
  });
  const page = context.pages()[0] ?? await context.newPage();
  await page.goto(url);
  return { context, page };
}
