"""The host's control messages to its capture nodes (protocol version 4, docs/nodes.md) with real
processes over TCP, inside `unshare -rn` (a network namespace of the test's own: loopback only), every
process with a deadline:

  1. `glint live --record HOST/session1` on a rig with two node cameras and two local ones: each node
     camera records the take on its node (`glint node --record-to NODE`: NODE/session1), and the host
     says where and how many frames; that many frames are in the node's folder;
  2. `glint studio` on such a rig, driven through its WebSocket (RFC 6455, a small client here): the
     threshold set for a node camera reaches the node's detector (its pictures, which carry the node's
     blobs, have none above the markers' brightness); the other node camera's reflection mask (a file
     beside the rig: the columns from 440 on) reaches its node, whose blobs are the footage's off the
     mask (glint detect on the same frames); a device
     control on a node camera is answered by the node (its replay has none, and says so); the full-size
     view of a node camera gets its pictures at the view's width from the node; the record
     button starts and stops a take on the node and the studio says how many frames it recorded.
"""

import argparse
import base64
import json
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "interop"))
sys.path.insert(0, HERE)
import glint_scene  # noqa: E402
import nodes_pictures_record_test as pr  # noqa: E402

check = pr.check
FRAMES = int(pr.SECONDS * pr.RATE)


class Client(pr.WebSocket):
    """pr.WebSocket that also sends text (masked, as a client must) and keeps what it reads."""

    def send_text(self, obj):
        data = json.dumps(obj).encode()
        mask = os.urandom(4)
        n = len(data)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + n.to_bytes(2, "big"))
        self.sock.sendall(head + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(data)))

    def read_until(self, done, seconds, sink):
        """Reads messages into sink(opcode, payload) until done() or `seconds` passed."""
        end = time.time() + seconds
        while time.time() < end and not done():
            self.sock.settimeout(max(0.05, end - time.time()))
            try:
                opcode, payload = self.message()
            except TimeoutError:
                break
            sink(opcode, payload)


def pgm_count(folder):
    return len([f for f in os.listdir(folder) if f.endswith(".pgm")]) if os.path.isdir(folder) else -1


def live_record(a, folder, live_rig):
    """1. glint live --record: node cameras record the take on their node."""
    rig = pr.node_rig(live_rig, folder, {"cam0", "cam1"}, 7321)
    node_root = os.path.join(folder, "node_takes")
    node = pr.start_node(a.glint, rig, 7321, "--record-to", node_root)
    host = subprocess.run([a.glint, "live", "--rig", rig, "--duration", "6", "-q", "--priority", "0", "--record",
                           os.path.join(folder, "host", "session1")], capture_output=True, text=True, timeout=60)
    out, err = pr.stop(node)
    check(host.returncode == 0, "glint live --record ran" + ("" if host.returncode == 0 else ": " + host.stderr[-1500:]))
    for cam in ("cam0", "cam1"):
        m = re.search(rf"node camera {cam} @tcp://127.0.0.1:7321: recorded (\d+) frames into (\S+) on the node",
                      host.stdout)
        check(m is not None, f"the host says where the node recorded {cam} and how many frames" +
              ("" if m else ": " + host.stdout[-1200:] + host.stderr[-600:]))
        if not m:
            continue
        n, where = int(m.group(1)), m.group(2)
        check(where == os.path.join(node_root, "session1"), f"{cam}: into the node's --record-to/session1 ({where})")
        check(n == FRAMES, f"{cam}: every frame of the replay recorded on the node ({n} of {FRAMES})")
        check(pgm_count(os.path.join(where, cam)) == n, f"{cam}: {n} frames in the node's folder, as said "
              f"({pgm_count(os.path.join(where, cam))})")
    info = subprocess.run([a.glint, "info", os.path.join(node_root, "session1")], capture_output=True, text=True)
    check(info.returncode == 0, "glint info reads the node's take" + ("" if info.returncode == 0 else
                                                                       ": " + info.stderr[-600:]))
    check(pgm_count(os.path.join(folder, "host", "session1", "cam2")) == FRAMES,
          "the host recorded its local cameras into its own folder")


MASK_FROM = 440  # px: cam1's mask covers the columns from here on


def write_mask(path, width, height):
    """A reflection mask (glint studio's file, studio/reflection_mask.h): columns MASK_FROM.. masked."""
    row = bytes([0] * MASK_FROM + [255] * (width - MASK_FROM))
    with open(path, "wb") as f:
        f.write(f"P5\n{width} {height}\n255\n".encode() + row * height)


def studio_controls(a, folder, live_rig):
    """2. The studio's threshold, mask, device control and record button reach the node."""
    rig = pr.node_rig(live_rig, folder, {"cam0", "cam1"}, 7322, speed=0.25)  # 6 s of footage
    write_mask(re.sub(r"\.json$", "", rig) + ".mask.cam1.pgm", 640, 512)
    node_root = os.path.join(folder, "node_studio_takes")
    node = pr.start_node(a.glint, rig, 7322, "--record-to", node_root)
    studio = subprocess.Popen([a.glint, "studio", "--rig", rig, "--port", "8322", "--record-to",
                               os.path.join(folder, "studio_takes")], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    replies, texts, pictures, scales = {}, [], {}, {}

    def sink(opcode, payload):
        if opcode == 1:
            j = json.loads(payload)
            if j.get("type") in ("ok", "error") and "id" in j:
                replies[j["id"]] = j
            if j.get("type") == "message":
                texts.append(j["text"])
        elif opcode == 2:
            n = int.from_bytes(payload[:4], "little")
            h = json.loads(payload[4:4 + n])
            if h.get("type") == "picture":
                pictures.setdefault(h["name"], []).append((time.time(), h["blobs"], h["frame"]))
                scales.setdefault(h["name"], []).append(h["scale"])

    try:
        ws = None
        deadline = time.time() + 20
        while ws is None and time.time() < deadline:
            try:
                ws = Client(8322)
            except OSError:
                time.sleep(0.2)
        check(ws is not None, "the studio's WebSocket answers")
        if ws is None:
            return
        ws.read_until(lambda: len(pictures.get("cam0", [])) >= 2, 10, sink)  # the node streams
        ws.send_text({"type": "set_threshold", "id": 1, "camera": "cam0", "value": 1000})
        ws.read_until(lambda: 1 in replies, 5, sink)
        check(replies.get(1, {}).get("type") == "ok", f"threshold set: {replies.get(1)}")
        t_threshold = time.time()
        ws.send_text({"type": "set_control", "id": 2, "camera": "cam0", "control": "exposure", "value": 100})
        ws.read_until(lambda: 2 in replies, 5, sink)
        r = replies.get(2, {})
        check(r.get("type") == "error" and "node cam0 @tcp://127.0.0.1:7322" in r.get("message", "") and
              "this source has no device controls" in r.get("message", ""),
              f"a device control on a node camera is answered by the node: {r}")
        # The full-size view of a node camera: its node sends pictures at the view's width (the
        # camera's own 640 px, scale 1), and back to the tile's 320 px (scale 0.5) after.
        ws.send_text({"type": "view", "id": 5, "camera": "cam1"})
        ws.read_until(lambda: 1.0 in scales.get("cam1", [])[-3:], 5, sink)
        check(1.0 in scales.get("cam1", []), f"the full-size view gets the node camera's full width "
              f"(scales {sorted(set(scales.get('cam1', [])))})")
        ws.send_text({"type": "view", "id": 6, "camera": None})
        n = len(scales.get("cam1", []))
        ws.read_until(lambda: 0.5 in scales.get("cam1", [])[n:], 5, sink)
        check(0.5 in scales.get("cam1", [])[n:], "and the tile's width again after")
        ws.send_text({"type": "record", "id": 3, "on": True})
        ws.read_until(lambda: 3 in replies, 5, sink)
        check(replies.get(3, {}).get("type") == "ok", f"record on: {replies.get(3)}")
        ws.read_until(lambda: False, 2.5, sink)
        ws.send_text({"type": "record", "id": 4, "on": False})
        said = lambda: sum(1 for t in texts if re.search(r"node camera cam[01] @\S+: recorded \d+ frames", t)) >= 2
        ws.read_until(lambda: 4 in replies and said(), 12, sink)
        check(replies.get(4, {}).get("type") == "ok", f"record off: {replies.get(4)}")
    except (OSError, ValueError, ConnectionError) as e:
        check(False, f"talking to the studio's WebSocket: {e}")
    node_out = pr.stop(node)
    studio_out = pr.stop(studio)
    cam0 = [b for t, b, _ in pictures.get("cam0", []) if t > t_threshold + 1.0]
    check(len(cam0) >= 3 and all(len(b) == 0 for b in cam0),
          f"cam0's node detects nothing above the markers' brightness (blobs per picture {[len(b) for b in cam0]})" +
          ("" if cam0 else ": studio said " + studio_out[1][-1200:] + "; node said " + node_out[1][-600:]))
    # cam1's node detector has the studio's mask: a picture's blobs (the node's) are the footage's
    # frame's blobs off the mask; those on it are dropped.
    # (From a second after the threshold's answer on, as for cam0: a node's first frames, before its
    # host's detector reached it, are detected with the node's own.)
    cam1 = [p for p in pictures.get("cam1", []) if p[0] > t_threshold + 1.0]
    sample = cam1[:: max(1, len(cam1) // 8)]
    masked_seen, agree, differ = 0, [], []
    for _, blobs, frame in sample:
        png = os.path.join(folder, "car", "cam1", f"{frame:06d}.png")
        d = subprocess.run([a.glint, "detect", png, "--json"], capture_output=True, text=True)
        truth = [b["x"] for b in json.loads(d.stdout)["blobs"]] if d.returncode == 0 else []
        got = [x for x, *_ in blobs]
        masked_seen += sum(1 for x in truth if x > MASK_FROM + 6)
        agree.append(all(any(abs(x - g) < 0.5 for g in got) for x in truth if x < MASK_FROM - 6) and
                     not any(g > MASK_FROM + 6 for g in got))
        if not agree[-1]:
            differ.append(f"frame {frame}: footage {[round(x, 1) for x in truth]}, node {[round(g, 1) for g in got]}")
    check(len(sample) >= 3 and all(agree) and masked_seen > 0,
          f"cam1's node drops the blobs on its mask and keeps the others ({sum(agree)} of {len(sample)} pictures "
          f"agree with the footage; {masked_seen} blobs of it on the mask{'; ' + '; '.join(differ) if differ else ''})")
    for cam in ("cam0", "cam1"):
        m = next((re.search(r"recorded (\d+) frames into (\S+) on the node", t) for t in texts
                  if t.startswith(f"node camera {cam} ")), None)
        check(m is not None, f"the studio says how many frames the node recorded of {cam}: {texts[-6:]}")
        if m:
            n, where = int(m.group(1)), m.group(2)
            check(where == os.path.join(node_root, "take001"), f"{cam}: the studio's take name on the node ({where})")
            check(n > 0 and pgm_count(os.path.join(where, cam)) == n,
                  f"{cam}: {n} frames recorded, {pgm_count(os.path.join(where, cam))} in the node's folder")


def run_inside(a, folder):
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    live_rig = os.path.join(folder, "live_rig.json")
    live_record(a, folder, live_rig)
    studio_controls(a, folder, live_rig)
    return 1 if pr.failures else 0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--glint", required=True)
    parser.add_argument("--inside", help="(internal) the folder, when run inside the namespace")
    a = parser.parse_args()
    if a.inside:
        code = run_inside(a, a.inside)
        print("all checks passed" if code == 0 else "checks failed: " + "; ".join(pr.failures), flush=True)
        return code
    probe = subprocess.run(["unshare", "-rn", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        print("SKIPPED: user and network namespaces are not allowed here (" + probe.stderr.strip() + ")")
        return 0
    with tempfile.TemporaryDirectory(prefix="glint_node_control_") as folder:
        glint_scene.render_car(a.glint, folder, seconds=pr.SECONDS, rate=pr.RATE)
        result = subprocess.run(["unshare", "-rn", sys.executable, os.path.abspath(__file__), "--glint", a.glint,
                                 "--inside", folder], timeout=240)
        return result.returncode


if __name__ == "__main__":
    sys.exit(main())
