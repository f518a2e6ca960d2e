"""Aravis's own standalone fake GigE Vision camera (`arv-fake-gv-camera-0.8`, a separate process, as a
real camera is) against `glint live`, beside Aravis's own `arv-camera-test-0.8` on the same camera
(issue 20 item 3). Everything runs inside `unshare -rn` (a user and network namespace of the test's
own: the cameras listen on 127.0.0.1 and 127.0.0.2 of its loopback only), and every process has a
deadline.

Checks: both cameras deliver frames; the frames lost by glint's source are at most a few percent of
those the camera sent (the figure once was 40 %), and not many more than Aravis's own test program
loses on the same cameras just before; every damaged frame is reported with its reason.
"""

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

FAKE = "arv-fake-gv-camera-0.8"
ARV_TEST = "arv-camera-test-0.8"
RATE = 100  # Hz asked of each camera
SECONDS = 3
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def rig_file(folder):
    """Two 512x512 cameras (the fake's image) on the fakes at 127.0.0.1 and 127.0.0.2."""
    cameras = []
    for i in range(2):
        cameras.append({"name": f"cam{i}", "width": 512, "height": 512, "fx": 500.0, "fy": 500.0, "cx": 255.5,
                        "cy": 255.5, "dist": [0.0] * 5,
                        "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] if i == 0 else
                             [-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0],
                        "t": [0.0, 0.0, 3.0],
                        "source": {"backend": "aravis", "camera": f"127.0.0.{i + 1}", "pixel_format": "Mono8",
                                   "exposure_us": 800, "frame_rate": RATE}})
    path = os.path.join(folder, "rig.json")
    json.dump({"format": "glint-rig", "version": 1, "units": "m", "cameras": cameras}, open(path, "w"))
    return path


def start_fake(address, serial):
    return subprocess.Popen([FAKE, "-i", address, "-s", serial], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def aravis_own_test(serials):
    """arv-camera-test on every camera at once for SECONDS (the load glint live then puts on them):
    the largest share of frames it lost (failed or timed out), and the frames it completed per camera."""
    runs = [subprocess.Popen(["stdbuf", "-oL", ARV_TEST, "-n", f"Aravis-Fake-{s}", "-f", str(RATE)],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for s in serials]
    time.sleep(SECONDS + 1)
    shares, done = [], []
    for p in runs:
        p.send_signal(signal.SIGINT)
        try:
            out, _ = p.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            out, _ = p.communicate()
        counts = {k: int(v) for k, v in re.findall(r"(n_\w+)\s*=\s*(\d+)", out)}
        ok = counts.get("n_completed_buffers", 0)
        # (n_underruns counts packets, not frames: frames with no free buffer show as missing frames.)
        bad = counts.get("n_failures", 0) + counts.get("n_timeouts", 0) + counts.get("n_missing_frames", 0)
        shares.append(bad / max(1, ok + bad))
        done.append(ok)
    return max(shares), done


def run_inside(glint):
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["ip", "addr", "add", "127.0.0.2/8", "dev", "lo"], stderr=subprocess.DEVNULL)
    folder = tempfile.mkdtemp(prefix="glint_arv_standalone_")
    fakes = [start_fake("127.0.0.1", "GV01"), start_fake("127.0.0.2", "GV02")]
    try:
        time.sleep(1.0)
        own, done = aravis_own_test(["GV01", "GV02"])
        check(min(done) > 0, f"arv-camera-test on both cameras at once: {done} frames completed, at most "
                             f"{100 * own:.1f} % failed, timed out or missing in {SECONDS} s")
        live = subprocess.run([glint, "live", "--rig", rig_file(folder), "--duration", str(SECONDS)],
                              capture_output=True, text=True, timeout=60)
        text = live.stdout + live.stderr
        print(text, flush=True)
        check(live.returncode == 0, f"glint live exits 0 (got {live.returncode})")
        rows = re.findall(r"^\s+(cam\d)\s+(\d+) frames\s+(\d+) lost by the source\s+(\d+) dropped \(queue full\)\s+"
                          r"(\d+) wrong size", text, re.M)
        check(len(rows) == 2, "the summary lists both cameras")
        for name, frames, lost, dropped, rejected in rows:
            frames, lost, rejected = int(frames), int(lost), int(rejected)
            sent = frames + lost + rejected
            check(frames > 0.25 * RATE * SECONDS, f"{name}: {frames} frames delivered in {SECONDS} s")
            share = (lost + rejected) / max(1, sent)
            # A starved machine (the fakes' senders, Aravis's stream threads and ours on 2 cores) loses a
            # few frames at load 20; the bound is against Aravis's own test in the same namespace.
            check(share <= 0.10 and share <= own + 0.03,
                  f"{name}: {lost} lost + {rejected} damaged of {sent} sent ({100 * share:.1f} %; "
                  f"arv-camera-test lost {100 * own:.1f} %; at most 10 % and 3 points above it)")
        for m in re.finditer(r"frame rejected by the source: (.*)", text):
            check(m.group(1).split(" (counted")[0].strip().endswith(")"), f"a rejected frame says why: {m.group(1)}")
    finally:
        for p in fakes:
            p.terminate()
        for p in fakes:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
        shutil.rmtree(folder, ignore_errors=True)
    return 1 if failures else 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--glint", required=True)
    ap.add_argument("--inside", action="store_true")
    a = ap.parse_args()
    if a.inside:
        return run_inside(a.glint)
    if shutil.which(FAKE) is None or shutil.which(ARV_TEST) is None:
        print(f"SKIPPED: {FAKE} or {ARV_TEST} is not installed (Debian's aravis-tools)")
        return 0
    probe = subprocess.run(["unshare", "-rn", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        print("SKIPPED: user and network namespaces are not allowed here (" + probe.stderr.strip() + ")")
        return 0
    result = subprocess.run(["unshare", "-rn", sys.executable, os.path.abspath(__file__), "--glint", a.glint, "--inside"],
                            timeout=120)
    return result.returncode


if __name__ == "__main__":
    sys.exit(main())
