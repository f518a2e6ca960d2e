#!/usr/bin/env python3
"""OSC interoperability: `glint live --stream osc://` read by liblo's own `oscdump` (liblo-tools).

glint live replays the rendered car in real time and streams it over Glint's UDP stream (the reference,
received by `glint listen --json`) and over OSC in both dialects, each read by an `oscdump` of its own.
Every frame must arrive in both dumps, and its markers and rigid body must equal the UDP stream's to the
6 decimals oscdump prints.
"""

import argparse
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import glint_scene  # noqa: E402

SECONDS = 2.0
RATE = 60


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def close(printed, values):
    return len(printed) == len(values) and all(abs(p - f32(v)) <= 5.1e-7 + 1e-7 * abs(v) for p, v in zip(printed, values))


def parse(path, start, end_address=None):
    """oscdump lines grouped by frame: {index: [(address, args)]}."""
    frames, current = {}, None
    for line in open(path):
        parts = line.split()
        if len(parts) < 3:
            continue
        address, args = parts[1], parts[3:]
        if address == start:
            current = int(args[0])
            frames[current] = []
        elif address == end_address:
            current = None
        elif current is not None:
            frames[current].append((address, args))
    return frames


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--glint", required=True)
    parser.add_argument("--oscdump", default=shutil.which("oscdump"))
    a = parser.parse_args()
    if not a.oscdump:
        print("SKIPPED: no oscdump (Debian package liblo-tools)")
        return 0
    failures = []

    def check(ok, what):
        print(("ok:   " if ok else "FAIL: ") + what, flush=True)
        if not ok:
            failures.append(what)

    with tempfile.TemporaryDirectory(prefix="glint_osc_") as folder:
        live_rig, body = glint_scene.render_car(a.glint, folder, SECONDS, RATE)
        udp_port, glint_port, natnet_port = (glint_scene.free_port() for _ in range(3))
        udp_json, glint_dump, natnet_dump = (os.path.join(folder, n) for n in ("udp.json", "glint.txt", "natnet.txt"))
        receivers = [
            subprocess.Popen([a.glint, "listen", f"udp://127.0.0.1:{udp_port}", "--json", "--duration",
                              str(SECONDS + 30)], stdout=open(udp_json, "w"), stderr=subprocess.DEVNULL),
            subprocess.Popen([a.oscdump, "-L", str(glint_port)], stdout=open(glint_dump, "w"), stderr=subprocess.DEVNULL),
            subprocess.Popen([a.oscdump, "-L", str(natnet_port)], stdout=open(natnet_dump, "w"),
                             stderr=subprocess.DEVNULL),
        ]
        time.sleep(0.3)
        live = subprocess.run([a.glint, "live", "--rig", live_rig, "--rigid-body", body, "--priority", "0", "-q",
                               "--stream", f"udp://127.0.0.1:{udp_port}",
                               "--stream", f"osc://127.0.0.1:{glint_port}",
                               "--stream", f"osc://127.0.0.1:{natnet_port}?dialect=natnet"],
                              capture_output=True, text=True, timeout=90)
        time.sleep(0.5)
        for r in receivers:
            r.terminate()
            r.wait(timeout=10)
        check(live.returncode == 0, f"glint live ran (exit {live.returncode}) {live.stderr.strip()[-300:]}")
        frames = {f["frame"]: f for f in glint_scene.read_udp_frames(udp_json)}
        check(len(frames) >= SECONDS * RATE * 0.8, f"the UDP stream carried {len(frames)} frames")

        dumped = parse(glint_dump, "/glint/frame")
        good = 0
        for index, f in frames.items():
            items = dumped.get(index, [])
            markers = {int(args[0]): [float(v) for v in args[1:4]] for address, args in items if address == "/glint/marker"}
            rigid = [args for address, args in items if address == "/glint/rigid"]
            ok = sorted(markers) == sorted(m["id"] for m in f["markers"])
            ok = ok and all(close(markers[m["id"]], [m["x"], m["y"], m["z"]]) for m in f["markers"])
            b = f["bodies"][0]
            ok = ok and len(rigid) == 1 and rigid[0][1] == '"car"' and close(
                [float(v) for v in rigid[0][2:9]], b["position"] + b["quaternion_xyzw"])
            good += ok
        check(good == len(frames), f"osc (glint dialect), read by oscdump: {good} of {len(frames)} frames with the UDP "
              "stream's markers and rigid body to oscdump's 6 decimals")

        dumped = parse(natnet_dump, "/frame/start", "/frame/end")
        good = 0
        for index, f in frames.items():
            items = dumped.get(index, [])
            markers = {int(args[0]): [float(v) for v in args[2:5]] for address, args in items if address == "/marker"}
            body = {args[1]: args[2:] for address, args in items if address == "/rigidbody"}
            b = f["bodies"][0]
            ok = sorted(markers) == sorted(m["id"] for m in f["markers"])
            ok = ok and all(close(markers[m["id"]], [m["x"], m["y"], m["z"]]) for m in f["markers"])
            ok = ok and close([float(v) for v in body.get('"position"', [])], b["position"])
            ok = ok and close([float(v) for v in body.get('"quat"', [])], b["quaternion_xyzw"])
            ok = ok and body.get('"tracked"') == ["1" if b["tracked"] else "0"]
            good += ok
        check(good == len(frames), f"osc (natnet dialect), read by oscdump: {good} of {len(frames)} frames with the UDP "
              "stream's markers and rigid body to 6 decimals")
    print("checks failed" if failures else "all checks passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
