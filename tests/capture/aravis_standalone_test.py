"""Aravis's own standalone fake GigE Vision camera (`arv-fake-gv-camera-0.8`, a separate process, as a
real camera is) against `glint live`, beside Aravis's own `arv-camera-test-0.8` on the same camera
(issue 20 item 3). Everything runs inside `unshare -rn` (a user and network namespace of the test's
own), and every process has a deadline. Two set-ups:
  - loopback (default): two cameras on 127.0.0.1 and 127.0.0.2 of the namespace's loopback;
  - `--netns N`: N cameras, each in a network namespace of its own at 10.19.k.2, joined to the test's
    namespace (10.19.k.1) by a veth pair, as cameras on their own links are: found by Aravis's
    discovery, streaming over a real network device (MTU 1500).

Checks: both cameras deliver frames; the frames lost by glint's source are at most a few percent of
those the camera sent (the figure once was 40 %), and not many more than Aravis's own test program
loses on the same cameras just before; every damaged frame is reported with its reason; every frame
a camera sent is accounted for: glint's account of it (delivered + lost + before the first frame +
after the last) equals the fake's own count of frames sent to glint's stream (its log, `-d
stream-thread:3`: one "Send frame" line per frame between "Start stream" and "Stop stream"), and the
summary's frames grabbed + set aside before the run + lost + damaged equal it too; the first output
comes within two frame periods (it waits for the other cameras' first frames of the run; it once took
2.4 s, then 10-35 ms at 100 Hz), the first set grouped once the clock models have settled within a
period, and so does the p99 of the second after it (unless the fakes skipped frames: a set waits a
period for a frame that never comes); on a machine so loaded that the whole run's p99 exceeds a
period, that p99 stands for the period (the first frames no later than the rest).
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

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "nodes"))
from veth import join_veth, sh  # noqa: E402

FAKE = "arv-fake-gv-camera-0.8"
ARV_TEST = "arv-camera-test-0.8"
RATE = 100  # Hz asked of each camera
SECONDS = 3
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def rig_file(folder, addresses):
    """512x512 cameras (the fake's image) on the fakes at `addresses`, facing each other in pairs."""
    cameras = []
    for i, address in enumerate(addresses):
        cameras.append({"name": f"cam{i}", "width": 512, "height": 512, "fx": 500.0, "fy": 500.0, "cx": 255.5,
                        "cy": 255.5, "dist": [0.0] * 5,
                        "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] if i % 2 == 0 else
                             [-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0],
                        "t": [0.0, 0.0, 3.0],
                        "source": {"backend": "aravis", "camera": address, "pixel_format": "Mono8",
                                   "exposure_us": 800, "frame_rate": RATE}})
    path = os.path.join(folder, "rig.json")
    json.dump({"format": "glint-rig", "version": 1, "units": "m", "cameras": cameras}, open(path, "w"))
    return path


def fake_log(folder, serial):
    return os.path.join(folder, f"fake_{serial}.log")


def start_fake(address, serial, log):
    """The fake logs every frame it sends (its stream thread at debug level) to `log`."""
    return subprocess.Popen([FAKE, "-i", address, "-s", serial, "-d", "stream-thread:3"], stdout=subprocess.DEVNULL,
                            stderr=open(log, "w"))


def frames_sent(log):
    """The frames the fake sent in its last stream session (glint's), from its log; None if none."""
    text = open(log, errors="replace").read()
    start = text.rfind("Start stream")
    if start < 0:
        return None
    session = text[start:]
    stop = session.find("Stop stream")
    return (session if stop < 0 else session[:stop]).count("Send frame")


def start_fake_in_netns(k, serial, log):
    """Camera k's fake in a network namespace of its own on veth vc<k> (10.19.k.2), the test's end va<k>
    (10.19.k.1). --kill-child: the fake dies with the namespace's process."""
    subprocess.run(["ip", "link", "del", f"va{k}"], stderr=subprocess.DEVNULL)
    sh("ip", "link", "add", f"va{k}", "type", "veth", "peer", "name", f"vc{k}")
    sh("ip", "addr", "add", f"10.19.{k}.1/24", "dev", f"va{k}")
    sh("ip", "link", "set", f"va{k}", "up")
    child = [sys.executable, os.path.abspath(__file__), "--camera-child", str(k), "--serial", serial]
    proc = subprocess.Popen(["unshare", "-n", "--fork", "--kill-child"] + child, stdout=subprocess.DEVNULL,
                            stderr=open(log, "w"))
    time.sleep(0.1)
    sh("ip", "link", "set", f"vc{k}", "netns", str(proc.pid))
    return proc


def camera_child(k, serial):
    """Inside camera k's namespace: wait for the veth, give it its address, become the fake camera."""
    if not join_veth(f"vc{k}", f"10.19.{k}.2/24"):
        return 1
    os.execvp(FAKE, [FAKE, "-i", f"10.19.{k}.2", "-s", serial, "-d", "stream-thread:3"])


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


def run_inside(glint, netns):
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    folder = tempfile.mkdtemp(prefix="glint_arv_standalone_")
    if netns:
        serials = [f"GV{k:02d}" for k in range(1, netns + 1)]
        addresses = [f"10.19.{k}.2" for k in range(1, netns + 1)]
        fakes = [start_fake_in_netns(k, serials[k - 1], fake_log(folder, serials[k - 1])) for k in range(1, netns + 1)]
    else:
        subprocess.run(["ip", "addr", "add", "127.0.0.2/8", "dev", "lo"], stderr=subprocess.DEVNULL)
        serials, addresses = ["GV01", "GV02"], ["127.0.0.1", "127.0.0.2"]
        fakes = [start_fake(a, s, fake_log(folder, s)) for a, s in zip(addresses, serials)]
    try:
        time.sleep(1.0)
        own, done = aravis_own_test(serials)
        check(min(done) > 0, f"arv-camera-test on all {len(serials)} cameras at once: {done} frames completed, at most "
                             f"{100 * own:.1f} % failed, timed out or missing in {SECONDS} s")
        live = subprocess.run([glint, "live", "--rig", rig_file(folder, addresses), "--duration", str(SECONDS)],
                              capture_output=True, text=True, timeout=60)
        text = live.stdout + live.stderr
        print(text, flush=True)
        check(live.returncode == 0, f"glint live exits 0 (got {live.returncode})")
        rows = re.findall(r"^\s+(cam\d)\s+(\d+) frames\s+(\d+) lost by the source\s+(\d+) dropped \(queue full\)\s+"
                          r"(\d+) wrong size\s+(\d+) before the run", text, re.M)
        check(len(rows) == len(addresses), f"the summary lists all {len(addresses)} cameras")
        accounts = {m[0]: [int(v) for v in m[1:]] for m in re.findall(
            r"^\s+(cam\d) frames: delivered (\d+) \+ lost (\d+) \(.*\) \+ before the first frame (\d+) \+ after the last "
            r"(\d+)$", text, re.M)}
        time.sleep(0.2)  # the fakes' last log lines
        for name, frames, lost, dropped, rejected, before_run in rows:
            frames, lost, rejected, before_run = int(frames), int(lost), int(rejected), int(before_run)
            told = frames_sent(fake_log(folder, serials[int(name[3:])]))
            delivered, account_lost, before_first, after_last = accounts.get(name, [-1, -1, -1, -1])
            check(told is not None and delivered + account_lost + before_first + after_last == told,
                  f"{name}: the fake sent {told} frames to glint's stream; glint's account: delivered {delivered} + lost "
                  f"{account_lost} + before the first frame {before_first} + after the last {after_last}")
            check(frames + before_run == delivered and lost + rejected == account_lost,
                  f"{name}: the summary's {frames} grabbed ({dropped} of them dropped) + {before_run} before the run = "
                  f"{delivered} delivered, {lost} lost + {rejected} damaged = {account_lost} lost")
            sent = frames + lost + rejected
            check(frames > 0.25 * RATE * SECONDS, f"{name}: {frames} frames delivered in {SECONDS} s")
            share = (lost + rejected) / max(1, sent)
            # A starved machine (the fakes' senders, Aravis's stream threads and ours on 2 cores) loses a
            # few frames at load 20; the bound is against Aravis's own test in the same namespace.
            check(share <= 0.10 and share <= own + 0.03,
                  f"{name}: {lost} lost + {rejected} damaged of {sent} sent ({100 * share:.1f} %; "
                  f"arv-camera-test lost {100 * own:.1f} %; at most 10 % and 3 points above it)")
        settled = re.search(r"clock models settled \(\d+ frames per camera\) ([\d.]+) s after the start; end to end of the "
                            r"first set after it ([\d.]+) ms, of the second after it p99 ([\d.]+) ms, max ([\d.]+) ms "
                            r"\(frame period ([\d.]+) ms\)", text)
        check(settled is not None, "the summary says when the clock models settled and the latency of the sets then")
        first_output = re.search(r"first output [\d.]+ s after the start \(every camera sending\); its latency ([\d.]+) ms",
                                 text)
        skipped = re.search(r"camera slots empty: (\d+) missing", text)
        whole = re.search(r"^\s+end to end\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)$", text, re.M)
        if settled and first_output and skipped and whole:
            after, first, p99, worst, period = (float(v) for v in settled.groups())
            # A frame period, or on a machine so loaded that the whole run's p99 is over a period (the
            # fakes' senders, Aravis's stream threads and ours on 2 cores), that p99: the first frames
            # no later than the rest of the run.
            run_p99 = float(whole.group(2))
            bound = max(period, run_p99)
            why = f"the frame period {period:.3f} ms" if bound == period else f"the whole run's p99 {run_p99:.3f} ms"
            # The first set may wait for the other cameras' first frames of the run, up to a period later
            # (free-running cameras out of phase): under two, where it was 1-3.5 periods before.
            check(float(first_output.group(1)) < bound + period,
                  f"the first output's latency {first_output.group(1)} ms is under {why} + a period")
            check(first < bound, f"once the clocks settled ({after:.3f} s after the start): the first set's latency "
                                 f"{first:.3f} ms is under {why}")
            # A frame the camera never sent costs its set a period's wait (the grouper waits for newer
            # data): the fakes skip frames on a loaded machine (3 cameras in namespaces of their own often).
            missing = int(skipped.group(1))
            check(p99 < bound or missing > 0,
                  f"the second after that: p99 {p99:.3f} ms, max {worst:.3f} ms, "
                  + (f"under {why}" if p99 < bound else
                     f"over {why} with {missing} camera frames missing from sets (skipped by the fakes or lost; "
                     f"not a failure)"))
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
    ap.add_argument("--glint", default="", help="the glint binary (required but for --camera-child)")
    ap.add_argument("--inside", action="store_true")
    ap.add_argument("--netns", type=int, default=0, help="cameras, each in a network namespace of its own (0: loopback)")
    ap.add_argument("--camera-child", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--serial", default="", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.camera_child:
        return camera_child(a.camera_child, a.serial)
    if not a.glint:
        ap.error("--glint is required")
    if a.inside:
        return run_inside(a.glint, a.netns)
    if shutil.which(FAKE) is None or shutil.which(ARV_TEST) is None:
        print(f"SKIPPED: {FAKE} or {ARV_TEST} is not installed (Debian's aravis-tools)")
        return 0
    probe = subprocess.run(["unshare", "-rn", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        print("SKIPPED: user and network namespaces are not allowed here (" + probe.stderr.strip() + ")")
        return 0
    result = subprocess.run(["unshare", "-rn", sys.executable, os.path.abspath(__file__), "--glint", a.glint, "--inside",
                             "--netns", str(a.netns)], timeout=120)
    return result.returncode


if __name__ == "__main__":
    sys.exit(main())
