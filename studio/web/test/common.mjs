// What the browser tests share: the glint binary and Debian's chromium, glint studio started and
// stopped, and the small 4-camera ring they render their recordings with.
import { spawn, execFileSync } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';
import path from 'node:path';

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
