"""A capture node's pictures in glint studio and its recording on its own disk (docs/nodes.md), with
real processes: `glint node` replaying two cameras of rendered footage, and `glint studio` or
`glint live` as the host. Everything runs inside `unshare -rmn` (user, mount and network namespaces of
the test's own: loopback only, and a small tmpfs for the full disk), and every process has a deadline.

Checks:
  1. glint studio on a rig with two node cameras and two local ones: pictures of every camera reach
     the studio's WebSocket (RFC 6455, read by a small client here); a node camera's picture is a
     JPEG of the camera's full size downscaled, with the blobs of its frame;
  2. glint node --record DIR: the take is a recording folder (glint info reads it) with every frame
     of the node's cameras, raw (the PGM of a frame has the footage's pixels);
  3. --record on a tmpfs that fills: one message naming the file and the cause, and the blobs go on
     (the host receives every frame); --record where no folder can be made: exit 1 naming it.
"""

import argparse
import base64
import json
import os
import re
import socket
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "interop"))
import glint_scene  # noqa: E402

RATE = 60  # Hz, of the rendered footage
SECONDS = 1.5
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def node_rig(live_rig, folder, node_cameras, port, speed=1.0):
    """The host's rig with `node_cameras` on the node at 127.0.0.1:port (each with the playback source
    the node opens, "local"), the others local."""
    rig = json.load(open(live_rig))
    for cam in rig["cameras"]:
        cam["source"]["speed"] = speed
        if cam["name"] in node_cameras:
            local = dict(cam["source"], realtime=True, speed=speed, preload=False)
            cam["source"] = {"backend": "node", "address": f"tcp://127.0.0.1:{port}", "local": local,
                             "frame_rate": RATE * speed}
    path = os.path.join(folder, f"rig_{port}.json")
    json.dump(rig, open(path, "w"))
    return path


def start_node(glint, rig, port, *extra):
    return subprocess.Popen([glint, "node", "--rig", rig, "--cameras", "cam0,cam1", "--listen",
                             f"tcp://127.0.0.1:{port}", "--duration", "30"] + list(extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc, timeout=15):
    if proc.poll() is None:
        proc.terminate()
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()


class WebSocket:
    """The client side of RFC 6455, enough to read a server's messages (text and binary, unmasked,
    possibly fragmented)."""

    def __init__(self, port, path="/ws", timeout=20):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")
                          .encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(1)
            if not chunk:
                raise ConnectionError("closed during the handshake")
            head += chunk
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise ConnectionError("no upgrade: " + head.decode(errors="replace"))

    def _exact(self, n):
        data = b""
        while len(data) < n:
            chunk = self.sock.recv(n - len(data))
            if not chunk:
                raise ConnectionError("closed")
            data += chunk
        return data

    def message(self):
        """(opcode, payload) of the next whole message."""
        opcode, payload = None, b""
        while True:
            b0, b1 = self._exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._exact(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._exact(8))[0]
            mask = self._exact(4) if b1 & 0x80 else None
            data = self._exact(n)
            if mask:
                data = bytes(c ^ mask[i % 4] for i, c in enumerate(data))
            if b0 & 0x0F == 8:
                raise ConnectionError("closed by the server")
            if b0 & 0x0F in (9, 10):  # ping, pong: not a message
                continue
            if opcode is None:
                opcode = b0 & 0x0F
            payload += data
            if b0 & 0x80:
                return opcode, payload


def studio_pictures(a, folder, live_rig):
    """1. Node cameras' pictures in glint studio."""
    rig = node_rig(live_rig, folder, {"cam0", "cam1"}, 7311, speed=0.25)
    node = start_node(a.glint, rig, 7311)
    studio = subprocess.Popen([a.glint, "studio", "--rig", rig, "--port", "8311"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    pictures = {}
    try:
        ws = None
        deadline = time.time() + 20
        while ws is None and time.time() < deadline:
            try:
                ws = WebSocket(8311)
            except OSError:
                time.sleep(0.2)
        check(ws is not None, "the studio's WebSocket answers")
        end = time.time() + 6
        while ws and time.time() < end and (len(pictures) < 4 or min(len(v) for v in pictures.values()) < 3):
            opcode, payload = ws.message()
            if opcode != 2:
                continue
            n = struct.unpack("<I", payload[:4])[0]
            header = json.loads(payload[4:4 + n])
            if header.get("type") == "picture":
                pictures.setdefault(header["name"], []).append((header, payload[4 + n:]))
    except (OSError, ValueError) as e:
        check(False, f"reading the studio's WebSocket: {e}")
    node_out = stop(node)
    studio_out = stop(studio)
    counts = {name: len(v) for name, v in sorted(pictures.items())}
    print("pictures per camera:", counts, flush=True)
    check(all(counts.get(c, 0) >= 3 for c in ("cam0", "cam1", "cam2", "cam3")),
          "pictures of both node cameras and both local ones reach the WebSocket" +
          ("" if counts else ": studio said " + studio_out[1][-1500:] + "; node said " + node_out[1][-800:]))
    for name in ("cam0", "cam1"):
        for header, jpeg in pictures.get(name, [])[:3]:
            check(jpeg[:2] == b"\xff\xd8" and len(jpeg) > 200 and header["width"] == 640 and
                  header["height"] == 512 and abs(header["scale"] - 0.5) < 1e-6,
                  f"{name}: a {len(jpeg)}-byte JPEG of the 640x512 camera at scale {header['scale']}")
        blobs = [len(h["blobs"]) for h, _ in pictures.get(name, [])]
        check(any(b >= 2 for b in blobs), f"{name}: its pictures carry their frames' blobs ({blobs})")


def recording(a, folder, live_rig):
    """2. A recording on the node's disk."""
    rig = node_rig(live_rig, folder, {"cam0", "cam1"}, 7312)
    take = os.path.join(folder, "take")
    node = start_node(a.glint, rig, 7312, "--record", take)
    host = subprocess.run([a.glint, "live", "--rig", rig, "--duration", "6", "-q", "--priority", "0"],
                          capture_output=True, text=True, timeout=60)
    out, err = stop(node)
    check(host.returncode == 0, "glint live on the node's cameras ran" + ("" if host.returncode == 0 else
                                                                           ": " + host.stderr[-1500:]))
    frames = int(SECONDS * RATE)
    recorded = [int(x) for x in re.findall(r"(\d+) recorded", out)]
    check(recorded == [frames, frames], f"the node recorded every frame of both cameras ({recorded}; {out.strip()})")
    info = subprocess.run([a.glint, "info", take, "--json"], capture_output=True, text=True)
    check(info.returncode == 0, "glint info reads the node's take" + ("" if info.returncode == 0 else
                                                                       ": " + info.stderr[-800:]))
    if info.returncode == 0:
        print(info.stdout[:600], flush=True)
    # Raw: frame 10 of cam0 has the footage's pixels (PGM on the node, PNG in the rendered footage).
    pgm = open(os.path.join(take, "cam0", "000010.pgm"), "rb").read() if os.path.exists(
        os.path.join(take, "cam0", "000010.pgm")) else b""
    check(pgm.startswith(b"P5\n640 512\n255\n") or pgm.startswith(b"P5 640 512 255\n"),
          "cam0's frame 10 is a 640x512 8-bit PGM" + ("" if pgm else " (missing)"))
    src = subprocess.run([a.glint, "detect", os.path.join(folder, "car", "cam0", "000010.png"), "--json"],
                         capture_output=True, text=True)
    rec = subprocess.run([a.glint, "detect", os.path.join(take, "cam0", "000010.pgm"), "--json"],
                         capture_output=True, text=True)
    same = src.returncode == 0 and rec.returncode == 0 and json.loads(src.stdout)["blobs"] == json.loads(
        rec.stdout)["blobs"] and len(json.loads(src.stdout)["blobs"]) > 0
    check(same, "the recorded frame gives exactly the blobs of the footage's frame" +
          ("" if same else ": " + src.stdout[:300] + " / " + rec.stdout[:300] + rec.stderr[-300:]))


def full_disk(a, folder, live_rig):
    """3. A disk that fills, and a folder that cannot be made."""
    small = os.path.join(folder, "small")
    os.makedirs(small)
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1500k", "glint-test", small], check=True)
    rig = node_rig(live_rig, folder, {"cam0", "cam1"}, 7313)
    node = start_node(a.glint, rig, 7313, "--record", os.path.join(small, "take"))
    host = subprocess.run([a.glint, "live", "--rig", rig, "--duration", "6", "--priority", "0"],
                          capture_output=True, text=True, timeout=60)
    out, err = stop(node)
    stopped = re.search(r"^glint node: recording stopped: (.*)", err, re.M)
    check(stopped is not None and "No space left on device" in stopped.group(1) and small in stopped.group(1),
          "a full disk stops the recording with one message naming the file and the cause: " +
          (stopped.group(1)[:300] if stopped else err[-800:]))
    check(len(re.findall("^glint node: recording stopped", err, re.M)) == 1, "said once")
    sent = [int(x) for x in re.findall(r"(\d+) sent", out)]
    frames = int(SECONDS * RATE)
    check(sent == [frames, frames], f"the node sent every frame of both cameras after its disk filled ({sent})")
    got = [int(x) for x in re.findall(r"^  cam[01] +(\d+) frames", host.stdout, re.M)]
    check(got == [frames, frames], f"the host received every frame of the node's cameras ({got})")
    check(host.returncode == 0, "the host ran to its end" + ("" if host.returncode == 0 else ": " + host.stderr[-800:]))
    subprocess.run(["umount", small])
    # A folder that cannot be made: below a regular file.
    plain = os.path.join(folder, "plain")
    open(plain, "w").write("a file")
    bad = subprocess.run([a.glint, "node", "--rig", rig, "--cameras", "cam0", "--listen", "tcp://127.0.0.1:7314",
                          "--record", os.path.join(plain, "take"), "--duration", "1"], capture_output=True, text=True,
                         timeout=30)
    check(bad.returncode == 1 and plain in bad.stderr, "--record below a file: exit 1 naming it: " + bad.stderr.strip())


def run_inside(a, folder):
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["mount", "--make-rprivate", "/"], check=True)
    live_rig = os.path.join(folder, "live_rig.json")
    studio_pictures(a, folder, live_rig)
    recording(a, folder, live_rig)
    full_disk(a, folder, live_rig)
    return 1 if failures else 0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--glint", required=True)
    parser.add_argument("--inside", help="(internal) the folder, when run inside the namespaces")
    a = parser.parse_args()
    if a.inside:
        code = run_inside(a, a.inside)
        print("all checks passed" if code == 0 else "checks failed: " + "; ".join(failures), flush=True)
        return code
    probe = subprocess.run(["unshare", "-rmn", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        print("SKIPPED: user, mount and network namespaces are not allowed here (" + probe.stderr.strip() + ")")
        return 0
    with tempfile.TemporaryDirectory(prefix="glint_node_pictures_") as folder:
        glint_scene.render_car(a.glint, folder, seconds=SECONDS, rate=RATE)
        result = subprocess.run(["unshare", "-rmn", sys.executable, os.path.abspath(__file__), "--glint", a.glint,
                                 "--inside", folder], timeout=240)
        return result.returncode


if __name__ == "__main__":
    sys.exit(main())
