"""Shared by the interop tests: a rendered recording with a rigid body that `glint live` replays."""

import json
import os
import subprocess


def render_car(glint, folder, seconds=3.0, rate=60, hide=None):
    """Renders the built-in car scene (3 markers, one rigid body) with a ring of four 640x512 cameras into
    folder/car, defines the body "car" from its true markers and writes folder/live_rig.json whose cameras
    replay the recording in real time; `hide` (CAMERA:MARKER:FIRST:LAST, glint synth --hide) makes a gap
    that the causal filler fills. Returns (live_rig_path, body_path)."""
    ring = os.path.join(folder, "ring")
    subprocess.run([glint, "synth", "--scene", "lframe", "--frames", "1", "--out", ring, "-q"], check=True)
    rig = json.load(open(os.path.join(ring, "rig.json")))
    for cam in rig["cameras"]:  # the ring at half resolution: four times faster to render and replay
        cam["width"] //= 2
        cam["height"] //= 2
        cam["fx"] /= 2
        cam["fy"] /= 2
        cam["cx"] = (cam["width"] - 1) / 2
        cam["cy"] = (cam["height"] - 1) / 2
    small = os.path.join(folder, "small_rig.json")
    json.dump(rig, open(small, "w"))
    car = os.path.join(folder, "car")
    subprocess.run([glint, "synth", "--scene", "car", "--rig", small, "--duration", str(seconds), "--rate", str(rate),
                    "--threads", "2", "--out", car, "-q"] + (["--hide", hide] if hide else []), check=True)
    body = os.path.join(folder, "car.json")
    subprocess.run([glint, "reconstruct", "--define-rigid-body", "car", "--markers", "front,rear_left,rear_right",
                    os.path.join(car, "truth", "truth.c3d"), "--out", body], check=True, stdout=subprocess.DEVNULL)
    rig = json.load(open(os.path.join(car, "rig.json")))
    for cam in rig["cameras"]:
        cam["source"] = {"backend": "playback", "folder": car, "realtime": True, "preload": True}
    live_rig = os.path.join(folder, "live_rig.json")
    json.dump(rig, open(live_rig, "w"))
    return live_rig, body


def read_udp_frames(path):
    """The frames `glint listen --json` wrote (its summary line left out)."""
    frames = []
    for line in open(path):
        record = json.loads(line)
        if "frame" in record and "bodies" in record:
            frames.append(record)
    return frames


def free_port():
    """A port free for TCP and UDP alike on 127.0.0.1 (as far as one can tell)."""
    import socket
    for _ in range(50):
        t = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        t.bind(("127.0.0.1", 0))
        port = t.getsockname()[1]
        u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            u.bind(("127.0.0.1", port))
            return port
        except OSError:
            continue
        finally:
            t.close()
            u.close()
    raise RuntimeError("no free port")
