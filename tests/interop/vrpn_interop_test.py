#!/usr/bin/env python3
"""VRPN interoperability: `glint live --stream vrpn://` read by VRPN's own client library.

glint live replays a rendered recording of a car (one rigid body) in real time and streams it twice: over
Glint's own UDP stream (received by `glint listen --json`) and over VRPN. Clients built on the third-party
VRPN client library (../shared/peers/vrpn) connect: vrpn_print_devices and vrpn_test_client, one from the
start, one late, one that disconnects and connects again, several at once. Every pose they receive must
equal the UDP stream's pose of the same frame to float precision (UDP carries float32, VRPN float64), with
the frame's capture instant as its time, in order, one report per frame at the camera rate; a client that
connects by TCP itself ("tcp://" names, reports over TCP) too.
"""

import argparse
import os
import re
import signal
import statistics
import struct
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import glint_scene  # noqa: E402

RATE = 60.0
SECONDS = 3.0


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def parse_client(text):
    """Reports of vrpn_test_client: (time, position, quaternion xyzw) of tracker car, in arrival order."""
    reports = []
    for line in text.splitlines():
        parts = line.split()
        if parts and parts[0] == "report" and parts[1] == "car":
            assert parts[2] == "0", "the body is sensor 0: " + line
            t = int(parts[3]) + int(parts[4]) * 1e-6
            values = [float(v) for v in parts[5:12]]
            reports.append((t, values[:3], values[3:]))
    return reports


def parse_print_devices(text):
    """Positions and quaternions vrpn_print_devices printed for tracker car (to 2 decimals)."""
    pattern = re.compile(r"Tracker car(?:@\S+)?, sensor 0:\s+pos \(\s*([-\d.]+),\s*([-\d.]+),\s*([-\d.]+)\); "
                         r"quat \(\s*([-\d.]+),\s*([-\d.]+),\s*([-\d.]+),\s*([-\d.]+)\)")
    return [([float(g) for g in m.groups()[:3]], [float(g) for g in m.groups()[3:]]) for m in pattern.finditer(text)]


class Check:
    def __init__(self):
        self.failures = []

    def that(self, ok, what):
        print(("ok:   " if ok else "FAIL: ") + what)
        if not ok:
            self.failures.append(what)


def match_reports(check, name, reports, frames, offset):
    """Each report to the UDP frame of its capture instant; poses equal to float precision; in order."""
    by_time = sorted((f["capture_host_time"] + offset, f) for f in frames)
    times = [t for t, _ in by_time]
    matched = []
    exact = 0
    for t, pos, quat in reports:
        import bisect
        i = bisect.bisect_left(times, t)
        best = min((j for j in (i - 1, i) if 0 <= j < len(times)), key=lambda j: abs(times[j] - t))
        frame = by_time[best][1]
        body = frame["bodies"][0]
        ok = abs(times[best] - t) < 1e-3 and body["tracked"]
        ok = ok and [f32(v) for v in pos] == [f32(v) for v in body["position"]]
        ok = ok and [f32(v) for v in quat] == [f32(v) for v in body["quaternion_xyzw"]]
        exact += 1 if ok else 0
        matched.append(frame["frame"])
    check.that(len(reports) > 0, f"{name}: received {len(reports)} reports")
    check.that(exact == len(reports), f"{name}: {exact} of {len(reports)} poses equal the UDP stream's of that "
               "frame to float precision, with the frame's capture instant as time (within 1 ms)")
    check.that(all(b > a for a, b in zip(matched, matched[1:])), f"{name}: in frame order, no repeats")
    tracked = [f["frame"] for f in frames if f["bodies"][0]["tracked"]]
    if matched:
        expected = [i for i in tracked if matched[0] <= i <= matched[-1]]
        check.that(matched == expected, f"{name}: every tracked frame from its first ({matched[0]}) to its last "
                   f"({matched[-1]}): {len(matched)} of {len(expected)}")
    if len(reports) > 10:
        step = statistics.median(b[0] - a[0] for a, b in zip(reports, reports[1:]))
        check.that(abs(step - 1.0 / RATE) < 0.2 / RATE, f"{name}: at the camera rate (median step {step * 1e3:.2f} ms)")
    return matched


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--glint", required=True)
    parser.add_argument("--print-devices", required=True)
    parser.add_argument("--client", required=True)
    a = parser.parse_args()
    check = Check()
    with tempfile.TemporaryDirectory(prefix="glint_vrpn_") as folder:
        live_rig, body = glint_scene.render_car(a.glint, folder, SECONDS, int(RATE))
        udp_port = glint_scene.free_port()
        vrpn_port = glint_scene.free_port()
        device = f"car@127.0.0.1:{vrpn_port}"
        udp_json = os.path.join(folder, "udp.json")
        offset = time.clock_gettime(time.CLOCK_REALTIME) - time.clock_gettime(time.CLOCK_MONOTONIC)

        listen = subprocess.Popen([a.glint, "listen", f"udp://127.0.0.1:{udp_port}", "--json", "--duration",
                                   str(SECONDS + 20)], stdout=open(udp_json, "w"), stderr=subprocess.DEVNULL)
        time.sleep(0.2)
        live = subprocess.Popen([a.glint, "live", "--rig", live_rig, "--rigid-body", body, "--priority", "0", "-q",
                                 "--stream", f"udp://127.0.0.1:{udp_port}", "--stream", f"vrpn://127.0.0.1:{vrpn_port}"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(0.3)

        def client(seconds, out, name=device):
            return subprocess.Popen([a.client, str(seconds), name], stdout=open(out, "w"), stderr=subprocess.DEVNULL)

        long_run = SECONDS + 8
        first = client(long_run, os.path.join(folder, "first.txt"))
        # A client that connects by TCP itself (VRPN's "tcp://" names) and so gets its reports over TCP.
        tcp = client(long_run, os.path.join(folder, "tcp.txt"), f"car@tcp://127.0.0.1:{vrpn_port}")
        printer = subprocess.Popen([a.print_devices, device], stdout=open(os.path.join(folder, "print.txt"), "w"),
                                   stderr=subprocess.DEVNULL)
        # The replay starts once the cameras have preloaded their frames: the first UDP frame says when.
        deadline = time.monotonic() + 30
        while os.path.getsize(udp_json) == 0 and time.monotonic() < deadline and live.poll() is None:
            time.sleep(0.02)
        leaving = client(1.0, os.path.join(folder, "leaving.txt"))
        time.sleep(1.2)
        late = client(long_run, os.path.join(folder, "late.txt"))
        leaving.wait()
        back = client(long_run, os.path.join(folder, "back.txt"))
        live_out, live_err = live.communicate(timeout=60)
        time.sleep(0.5)
        printer.send_signal(signal.SIGINT)  # it stops cleanly (and flushes) on SIGINT
        for p in (first, tcp, late, back, printer):
            p.wait(timeout=20)
        listen.terminate()
        listen.wait(timeout=10)
        check.that(live.returncode == 0, f"glint live ran (exit {live.returncode}) {live_err.strip()[-300:]}")
        print(live_out)

        frames = glint_scene.read_udp_frames(udp_json)
        tracked = sum(1 for f in frames if f["bodies"] and f["bodies"][0]["tracked"])
        # A loaded machine may drop a few whole frames in the pipeline (counted by glint live): both streams
        # then lack them alike.
        check.that(len(frames) >= SECONDS * RATE * 0.8 and tracked >= 0.9 * len(frames),
                   f"the UDP stream carried {len(frames)} frames, the car tracked in {tracked}")
        results = {}
        for name in ("first", "tcp", "leaving", "late", "back"):
            reports = parse_client(open(os.path.join(folder, name + ".txt")).read())
            results[name] = match_reports(check, name, reports, frames, offset)
        if results["late"]:  # started 1.2 s after the first frame went out
            check.that(results["late"][0] >= 1.0 * RATE,
                       f"late: joined a second or more into the stream (its first frame {results['late'][0]})")
        if results["leaving"] and results["back"]:
            check.that(results["back"][0] > results["leaving"][-1],
                       f"back: reconnected after leaving (frames {results['leaving'][-1]} -> {results['back'][0]})")
        printed = parse_print_devices(open(os.path.join(folder, "print.txt")).read())
        by_pose = {}
        for f in frames:
            b = f["bodies"][0]
            if b["tracked"]:
                key = tuple(round(v, 2) for v in b["position"] + b["quaternion_xyzw"])
                by_pose[key] = f["frame"]
        found = sum(1 for p, q in printed if any(
            all(abs(x - y) <= 0.0051 for x, y in zip(p + q, k)) for k in by_pose))
        check.that(len(printed) >= 0.8 * len(results["first"]) and found == len(printed),
                   f"vrpn_print_devices: {len(printed)} reports, {found} equal to a UDP frame's pose to its 2 decimals")
    if check.failures:
        print(f"{len(check.failures)} checks failed")
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
