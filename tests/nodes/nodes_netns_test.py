"""Capture nodes across real network stacks (docs/nodes.md): the host and two `glint node` processes,
each node in a network namespace of its own (and a time namespace whose CLOCK_MONOTONIC is offset by
a known amount), joined to the host's namespace by veth pairs that the test makes itself. Everything
runs inside `unshare -rn` (a user and network namespace of the test's own), so it touches no address
outside the namespaces it creates, and every process has a deadline (the test stops by itself).

Checks:
  1. rendered 4-camera footage split over the 2 nodes (cam0, cam1 | cam2, cam3) gives the same
     trajectories as the same footage replayed locally; the host's status line reports each node's
     clock offset, compared with the injected truth;
  2. a node killed with SIGKILL and restarted is rejoined by the running host;
  3. a slow link (tc tbf on one node's side) drops whole frames, counted, and the other node's
     cameras lose nothing; netem delay/jitter where the kernel has it (else a NOTE).
"""

import argparse
import csv
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "interop"))
sys.path.insert(0, HERE)
import glint_scene  # noqa: E402
from veth import join_veth, sh  # noqa: E402

OFFSETS = {1: 1000, 2: 2500}  # s added to each node's CLOCK_MONOTONIC (time namespaces)
TOKEN = "glint-test-token"
RATE = 60  # Hz, of the rendered footage
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


class Node:
    """One `glint node` in its own network and time namespace, on veth vh<k> (host 10.18.k.1) / vn<k>
    (node 10.18.k.2)."""

    def __init__(self, glint, k, rig, cameras, log):
        self.k = k
        subprocess.run(["ip", "link", "del", f"vh{k}"], stderr=subprocess.DEVNULL)
        sh("ip", "link", "add", f"vh{k}", "type", "veth", "peer", "name", f"vn{k}")
        sh("ip", "addr", "add", f"10.18.{k}.1/24", "dev", f"vh{k}")
        sh("ip", "link", "set", f"vh{k}", "up")
        child = [sys.executable, os.path.abspath(__file__), "--node-child", str(k), "--glint", glint, "--rig", rig,
                 "--cameras", cameras]
        self.log = open(log, "a")
        self.proc = subprocess.Popen(["unshare", "-n", "-T", "--monotonic", str(OFFSETS[k]), "--fork", "--kill-child"]
                                     + child, stdout=self.log, stderr=self.log)
        time.sleep(0.1)
        sh("ip", "link", "set", f"vn{k}", "netns", str(self.proc.pid))

    def nsenter(self, *command):
        return subprocess.run(["nsenter", "-t", str(self.proc.pid), "-n"] + list(command), capture_output=True, text=True)

    def kill(self, sig=signal.SIGTERM):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def node_child(a):
    """Inside the node's namespaces: wait for the veth, give it its address, run glint node."""
    k = int(a.node_child)
    if not join_veth(f"vn{k}", f"10.18.{k}.2/24"):
        return 1
    os.execv(a.glint, [a.glint, "node", "--rig", a.rig, "--cameras", a.cameras, "--listen", f"tcp://10.18.{k}.2:7300",
                       "--host", f"10.18.{k}.1", "--token", TOKEN, "--duration", "60"])


def node_rig(live_rig, folder, speed):
    """The host's rig: cam0, cam1 on node 1 and cam2, cam3 on node 2, each with the playback source the
    node itself opens ("local")."""
    rig = json.load(open(live_rig))
    for i, cam in enumerate(rig["cameras"]):
        k = 1 if i < 2 else 2
        # Each frame read when due: preloading would start the nodes' cameras seconds apart.
        local = dict(cam["source"], realtime=True, speed=speed, preload=False)
        # The rate the frames really come at: the grouper's waiting is counted in its periods.
        cam["source"] = {"backend": "node", "address": f"tcp://10.18.{k}.2:7300", "token": TOKEN, "local": local,
                         "frame_rate": RATE * speed}
    path = os.path.join(folder, f"nodes_rig_{speed}.json")
    json.dump(rig, open(path, "w"))
    return path


def read_csv(path):
    rows = list(csv.reader(open(path)))
    return rows[0], [[float(v) if v else None for v in r] for r in rows[1:]]


def same_trajectories(local_csv, nodes_csv):
    h1, r1 = read_csv(local_csv)
    h2, r2 = read_csv(nodes_csv)
    check(h1 == h2, f"the same markers locally and over the nodes ({len(h1) // 3} columns)")
    check(len(r1) == len(r2), f"the same frames: {len(r1)} locally, {len(r2)} over the nodes")
    worst, holes = 0.0, 0
    for a, b in zip(r1, r2):
        for x, y in zip(a[2:], b[2:]):
            if (x is None) != (y is None):
                holes += 1
            elif x is not None:
                worst = max(worst, abs(x - y))
    check(holes == 0, f"the same samples present ({holes} differ)")
    # Blobs travel in 1/256 px: a few micrometres at most.
    check(worst < 5e-5, f"largest coordinate difference {worst * 1e3:.4f} mm (< 0.05 mm)")


def clock_offsets(stderr_text):
    """The last clock offset (ms) and uncertainty the host's status line showed per camera."""
    found = {}
    for m in re.finditer(r"\| (cam\d) [^|]*?clock ([+-][\d.]+) ms ±([\d.]+)", stderr_text):
        found[m.group(1)] = (float(m.group(2)), float(m.group(3)))
    return found


def run_inside(a, folder):
    sh("ip", "link", "set", "lo", "up")
    live_rig = os.path.join(folder, "live_rig.json")
    log = os.path.join(folder, "nodes.log")
    # 1. The same trajectories, and the clocks.
    local_csv = os.path.join(folder, "local.csv")
    subprocess.run([a.glint, "live", "--rig", live_rig, "--out", local_csv, "-q", "--priority", "0"], check=True,
                   stdout=subprocess.DEVNULL, timeout=60)
    # At a quarter of the speed (15 frames/s): a node's first frame may be up to a period (67 ms) late
    # on a loaded machine and still be grouped (the grouper waits that long for a camera's first frame).
    rig = node_rig(live_rig, folder, 0.25)
    nodes_csv = os.path.join(folder, "nodes.csv")
    for attempt in range(2):
        nodes = [Node(a.glint, 1, rig, "cam0,cam1", log), Node(a.glint, 2, rig, "cam2,cam3", log)]
        host = subprocess.run([a.glint, "live", "--rig", rig, "--sync", "frame-id", "--out", nodes_csv, "--priority",
                               "0", "--duration", "30"], capture_output=True, text=True, timeout=60)
        for n in nodes:
            n.kill()
        # A host that could not keep up itself (its reconstruction dropped sets: the machine starved it)
        # says nothing about the nodes: one more try. Frames late with no set dropped (how unsynchronised
        # nodes fail) are not retried.
        behind = re.search(r"sets: +\d+ output, (\d+) dropped \(reconstruction behind\), (\d+) instants skipped",
                           host.stdout)
        if attempt == 0 and host.returncode == 0 and behind and (int(behind.group(1)) or int(behind.group(2))):
            print("NOTE: the host fell behind (" + behind.group(0) + "): once more", flush=True)
            continue
        break
    check(host.returncode == 0, "glint live over the nodes ran" + ("" if host.returncode == 0 else ": " + host.stderr[-2000:]))
    print(host.stdout, flush=True)
    if host.returncode == 0:
        same_trajectories(local_csv, nodes_csv)
    offsets = clock_offsets(host.stderr)
    for i in range(4):
        truth = OFFSETS[1 if i < 2 else 2] * 1e3
        got = offsets.get(f"cam{i}")
        check(got is not None and abs(got[0] - truth) < 0.1,
              f"cam{i}: clock offset {got[0] if got else None} ms ±{got[1] if got else None}, truth {truth:.0f} ms "
              f"(error {abs(got[0] - truth) * 1e3 if got else float('nan'):.1f} µs, < 100 µs)")

    # 2. A node SIGKILLed and restarted while the host runs.
    slow_rig = node_rig(live_rig, folder, 0.2)
    nodes = [Node(a.glint, 1, slow_rig, "cam0,cam1", log), Node(a.glint, 2, slow_rig, "cam2,cam3", log)]
    host = subprocess.Popen([a.glint, "live", "--rig", slow_rig, "--sync", "timestamp", "--priority", "0",
                             "--duration", "9", "--no-fill"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.5)
    nodes[1].kill(signal.SIGKILL)
    time.sleep(1.5)
    nodes[1] = Node(a.glint, 2, slow_rig, "cam2,cam3", log)
    out, err = host.communicate(timeout=60)
    for n in nodes:
        n.kill()
    check(host.returncode == 0, "the host ran on through the node's death")
    check("cam2 (node cam2" in err and "disconnected" in err, "the host reported the killed node's camera disconnected")
    check("cam2 (node cam2 @tcp://10.18.2.2:7300): streaming again" in err, "and streaming again after the restart")
    summary = {m.group(1): int(m.group(2)) for m in re.finditer(r"^\s+(cam\d)\s+(\d+) frames", out, re.M)}
    check(summary.get("cam2", 0) > summary.get("cam0", 0) * 0.5,
          f"the restarted node's frames reached the host ({summary})")

    # 3. A slow link: node 2's side limited to 20 kbit/s (its frames need about 60); netem delay and jitter where the kernel has it.
    rig = node_rig(live_rig, folder, 0.5)
    nodes = [Node(a.glint, 1, rig, "cam0,cam1", log), Node(a.glint, 2, rig, "cam2,cam3", log)]
    time.sleep(0.3)
    tbf = nodes[1].nsenter("tc", "qdisc", "add", "dev", "vn2", "root", "tbf", "rate", "20kbit", "burst", "2kb",
                           "latency", "20ms")
    check(tbf.returncode == 0, "tc tbf on node 2's link" + ("" if tbf.returncode == 0 else ": " + tbf.stderr))
    netem = nodes[0].nsenter("tc", "qdisc", "add", "dev", "vn1", "root", "netem", "delay", "2ms", "1ms")
    if netem.returncode != 0:
        print("NOTE: tc netem is not available in this kernel (" + netem.stderr.strip() + "): delay and jitter not "
              "injected", flush=True)
    host = subprocess.run([a.glint, "live", "--rig", rig, "--sync", "frame-id", "--priority", "0", "--duration", "30"],
                          capture_output=True, text=True, timeout=60)
    for n in nodes:
        n.kill()
    lost = {m.group(1): int(m.group(3)) for m in re.finditer(r"^\s+(cam\d)\s+(\d+) frames\s+(\d+) lost", host.stdout, re.M)}
    print(host.stdout, flush=True)
    # (The two cameras share the link: which of them loses frames, and whether the node's count of the
    # other's drops reaches the host before the take ends, is up to the link.)
    check(host.returncode == 0 and lost.get("cam2", 0) + lost.get("cam3", 0) > 0,
          f"the slow link's cameras lost whole frames, counted ({lost})")
    check(lost.get("cam0", 1) == 0 and lost.get("cam1", 1) == 0,
          f"the other node's cameras lost none ({lost})")
    return 0 if not failures else 1


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--glint", required=True)
    parser.add_argument("--inside", help="(internal) the folder, when run inside the namespace")
    parser.add_argument("--node-child", help="(internal) run one node inside its namespaces")
    parser.add_argument("--rig")
    parser.add_argument("--cameras")
    a = parser.parse_args()
    if a.node_child:
        return node_child(a)
    if a.inside:
        code = run_inside(a, a.inside)
        print("all checks passed" if code == 0 else "checks failed: " + "; ".join(failures), flush=True)
        return code
    probe = subprocess.run(["unshare", "-rn", "-T", "--monotonic", "1", "--fork", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        print("SKIPPED: user, network and time namespaces are not allowed here (" + probe.stderr.strip() + ")")
        return 0
    with tempfile.TemporaryDirectory(prefix="glint_nodes_") as folder:
        glint_scene.render_car(a.glint, folder, seconds=1.5, rate=RATE)
        result = subprocess.run(["unshare", "-rn", sys.executable, os.path.abspath(__file__), "--glint", a.glint,
                                 "--inside", folder], timeout=260)
        return result.returncode


if __name__ == "__main__":
    sys.exit(main())
