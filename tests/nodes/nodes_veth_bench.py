"""glint bench nodes over real network stacks (issue 18, item 5): 4 nodes x 2 cameras x 120 fps x 50
blobs, each node a `glint bench nodes --serve` process in a network namespace of its own (joined to
the host's by a veth pair made here) and a time namespace whose CLOCK_MONOTONIC is offset by a known
amount (the injected truth); the host (`glint bench nodes --remote`) reads them beside 2 local
cameras in the same run. Everything runs inside `unshare -rn` (a user and network namespace of the
bench's own): no address outside it is touched, and every process has a deadline.

Prints bytes per frame per camera, latency p50 / p99 against the local cameras, host CPU per set,
clock error against the truth after 5 s, frames lost, and whether each target is met (added p99 <=
1 ms, clock <= 100 us, 0 lost). Exit 1 (as a test) only when frames were lost (unless the host itself
was starved: its local cameras' p99 over 100 ms) or a clock error is beyond 1 ms (broken, not merely
slow); `--strict` also fails on a missed target.

    python3 tests/nodes/nodes_veth_bench.py --glint build/apps/glint [--nodes 4] [--duration 8] [--json] [--ptp]

With --ptp, linuxptp's ptp4l runs with software timestamps (-S) as the master on the host's ends of the
veth pairs and as a measuring slave (free_running: it may not set the clock) in each node's namespace;
the nodes read it (glint bench nodes --serve --ptp) and the host uses PTP's estimate, checked against
the round trips'. Time namespaces offset CLOCK_MONOTONIC only, so PTP (on CLOCK_REALTIME) measures
the real clocks' offset (0) and the node turns it into its monotonic clock's offset with the host's
realtime - monotonic difference: the error against the injected truth is PTP's own. Fails (as a test)
unless every node camera's clock came from PTP, agreeing with the round trips, within 100 us.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from veth import join_veth, sh  # noqa: E402

PTP_FAST = "logAnnounceInterval -2\nlogSyncInterval -3\nannounceReceiptTimeout 2\nlogMinDelayReqInterval -3\n"
OFFSET_STEP = 1000  # s: node k's CLOCK_MONOTONIC is ahead of the host's by (k + 1) * OFFSET_STEP + 37 k


def offset(k):
    return (k + 1) * OFFSET_STEP + 37 * k  # whole seconds: unshare --monotonic takes no fraction


def node_child(a):
    """Inside node k's namespaces: wait for the veth, address it, become the bench's node k."""
    k = int(a.node_child)
    if not join_veth(f"vbn{k}", f"10.19.{k}.2/24"):
        return 1
    ptp = []
    if a.ptp:
        cfg = os.path.join(a.folder, f"ptp-node{k}.cfg")
        sock = os.path.join(a.folder, f"ptp-node{k}")
        open(cfg, "w").write(f"[global]\nuds_address {sock}\nfree_running 1\nslaveOnly 1\n{PTP_FAST}")
        subprocess.Popen(["timeout", str(a.duration + 30), "ptp4l", "-f", cfg, "-S", "-i", f"vbn{k}"],
                         stdout=open(os.path.join(a.folder, f"ptp-node{k}.log"), "w"), stderr=subprocess.STDOUT)
        ptp = ["--ptp", sock]
    os.execv(a.glint, [a.glint, "bench", "nodes", "--serve", f"tcp://10.19.{k}.2:7300", "--node", str(k), "--cameras",
                       str(a.cameras), "--rate", str(a.rate), "--blobs", str(a.blobs), "--duration",
                       str(a.duration + 20)] + ptp)


def inject_loss(percent):
    """Packet loss on every node link, both ways, in the host's namespace: nftables' random number
    generator (`numgen random`, in this kernel, usable by an unprivileged user namespace, unlike tc
    netem, which this kernel lacks, and tc eBPF, which needs the real root) drops that share of the
    packets arriving from and leaving to the nodes' veth pairs, counted."""
    n = int(round(percent * 100))
    rules = (f"add table inet glint_loss\n"
             f"add chain inet glint_loss in {{ type filter hook input priority 0 ; }}\n"
             f"add chain inet glint_loss out {{ type filter hook output priority 0 ; }}\n"
             f"add rule inet glint_loss in iifname \"vbh*\" numgen random mod 10000 < {n} counter drop\n"
             f"add rule inet glint_loss out oifname \"vbh*\" numgen random mod 10000 < {n} counter drop\n")
    subprocess.run(["nft", "-f", "-"], input=rules, text=True, check=True)


def lost_packets():
    """Packets the loss rules dropped, and the packets that went through the node links (the rules' counters)."""
    out = subprocess.run(["nft", "list", "table", "inet", "glint_loss"], capture_output=True, text=True).stdout
    return sum(int(x) for x in re.findall(r"counter packets (\d+)", out))


def run_inside(a):
    sh("ip", "link", "set", "lo", "up")
    nodes = []
    for k in range(a.nodes):
        sh("ip", "link", "add", f"vbh{k}", "type", "veth", "peer", "name", f"vbn{k}")
        sh("ip", "addr", "add", f"10.19.{k}.1/24", "dev", f"vbh{k}")
        sh("ip", "link", "set", f"vbh{k}", "up")
        child = [sys.executable, os.path.abspath(__file__), "--node-child", str(k)] + sys.argv[1:]
        proc = subprocess.Popen(["unshare", "-n", "-T", "--monotonic", str(offset(k)), "--fork", "--kill-child=SIGTERM"]
                                + child, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        time.sleep(0.1)
        sh("ip", "link", "set", f"vbn{k}", "netns", str(proc.pid))
        nodes.append(proc)
    if a.loss > 0:
        inject_loss(a.loss)
    if a.ptp:
        cfg = os.path.join(a.folder, "ptp-master.cfg")
        open(cfg, "w").write(f"[global]\nuds_address {os.path.join(a.folder, 'ptp-master')}\npriority1 10\n{PTP_FAST}")
        interfaces = sum((["-i", f"vbh{k}"] for k in range(a.nodes)), [])
        subprocess.Popen(["timeout", str(a.duration + 30), "ptp4l", "-f", cfg, "-S"] + interfaces,
                         stdout=open(os.path.join(a.folder, "ptp-master.log"), "w"), stderr=subprocess.STDOUT)
        time.sleep(3)  # the master's announce timeout, then the slaves' first syncs
    remote = ",".join(f"tcp://10.19.{k}.2:7300@{offset(k)}" for k in range(a.nodes))
    host = subprocess.run([a.glint, "bench", "nodes", "--remote", remote, "--cameras", str(a.cameras), "--rate",
                           str(a.rate), "--blobs", str(a.blobs), "--duration", str(a.duration), "--json"],
                          capture_output=True, text=True, timeout=a.duration + 60)
    for proc in nodes:
        proc.terminate()
    node_lines = []
    for proc in nodes:
        try:
            node_lines.append(proc.communicate(timeout=10)[0].strip())
        except subprocess.TimeoutExpired:
            proc.kill()
            node_lines.append(proc.communicate()[0].strip())
    if host.returncode != 0:
        print("the host failed: " + host.stderr[-2000:], flush=True)
        print("\n".join(node_lines), flush=True)
        return 1
    run = json.loads(host.stdout)["run"]
    run["transport"] = "ZeroMQ over TCP over veth pairs, each node a process in its own network and time namespace"
    run["node_processes"] = node_lines
    if a.json:
        print(json.dumps(run, indent=2), flush=True)
    lat_l, lat_n, clock = run["latency_local"], run["latency_node"], run["clock_error_after_settle"]
    print(f"glint bench nodes over veth: {run['nodes']} nodes x {run['cameras_per_node']} cameras + "
          f"{run['local_cameras']} local, {run['rate_hz']:.0f} Hz, {run['blobs']} blobs, {run['seconds']:.1f} s")
    print(f"  bytes per frame per camera: {run['bytes_per_frame_per_camera']}")
    print(f"  latency p50 / p99 / max ms: local {lat_l['p50_ms']:.3f} / {lat_l['p99_ms']:.3f} / {lat_l['max_ms']:.3f}, "
          f"nodes {lat_n['p50_ms']:.3f} / {lat_n['p99_ms']:.3f} / {lat_n['max_ms']:.3f}; added p50 "
          f"{run['added_p50_ms']:.3f} ms, p99 {run['added_p99_ms']:.3f} ms")
    print(f"  clock error against the time namespaces' offsets after 5 s: p50 {1e3 * clock['p50_ms']:.1f} us, p99 "
          f"{1e3 * clock['p99_ms']:.1f} us, max {1e3 * clock['max_ms']:.1f} us ({clock['count']} frames)")
    print(f"  frames: {run['frames_received']} received of {run['frames_produced']} ids from the first received to the last, "
          f"{run['frames_lost']} lost; host CPU {run['host_cpu_us_per_frame']:.1f} us per frame, "
          f"{run['host_cpu_us_per_set']:.1f} us per set")
    for line in node_lines:
        print("  " + line)
    print(f"  clock from {run['clock_source']} (agrees with the round trips: {run['clock_agrees']}); at the end the "
          f"reported offset is {run['reported_offset_error_us']:.1f} us from the truth, the round trips' "
          f"{run['round_trip_offset_error_us']:.1f} us")
    targets = [("added p99 <= 1 ms", run["added_p99_ms"] <= 1.0), ("clock error p99 <= 100 us", clock["p99_ms"] <= 0.1),
               ("0 frames lost", run["frames_lost"] == 0)]
    for name, met in targets:
        print(f"  target {name}: {'met' if met else 'NOT met'}")
    if a.loss > 0:
        dropped = lost_packets()
        print(f"  injected loss: {a.loss}% of the packets on the node links both ways, {dropped} packets dropped; "
              f"frames lost (stale behind TCP's retransmissions, counted): {run['frames_lost']}; "
              f"node cameras' latency p99 {lat_n['p99_ms']:.1f} ms; clock error p99 {1e3 * clock['p99_ms']:.1f} us",
              flush=True)
        # Lost packets cost time (TCP retransmits), not frames silently: every frame not delivered is
        # counted, and the clock filter's shortest round trips keep the estimate within 100 us.
        ok = dropped > 0 and clock["count"] > 0 and clock["p99_ms"] <= 0.1 and run["frames_received"] > 0
        print(f"  under loss: {'clock within 100 us, frames counted' if ok else 'NOT within 100 us or no loss'}")
        return 0 if ok else 1
    # Frames lost while the host's own local cameras waited over 100 ms (p99) to be read say that the
    # machine starved the host (the nodes then drop whole frames, as designed), not that the link lost them.
    starved = lat_l["p99_ms"] > 100.0
    if run["frames_lost"] > 0 and starved:
        print(f"  NOTE: the host was starved (local cameras' p99 {lat_l['p99_ms']:.0f} ms): lost frames not held "
              "against the nodes", flush=True)
    broken = (run["frames_lost"] > 0 and not starved) or clock["max_ms"] > 1.0 or clock["count"] == 0
    if a.ptp:
        ptp_ok = run["clock_source"] != "round trips" and run["clock_agrees"] and run["reported_offset_error_us"] <= 100
        print(f"  PTP: {'used, within 100 us of the truth' if ptp_ok else 'NOT used or not within 100 us'}")
        broken = broken or not ptp_ok
    if broken or (a.strict and not all(m for _, m in targets)):
        return 1
    return 0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--glint", required=True)
    parser.add_argument("--nodes", type=int, default=4)
    parser.add_argument("--cameras", type=int, default=2)
    parser.add_argument("--rate", type=float, default=120)
    parser.add_argument("--blobs", type=int, default=50)
    parser.add_argument("--duration", type=float, default=8)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--strict", action="store_true", help="fail on a missed target too")
    parser.add_argument("--ptp", action="store_true", help="run linuxptp's ptp4l (-S) on the veth pairs")
    parser.add_argument("--loss", type=float, default=0.0,
                        help="percent of the packets dropped on the node links both ways (nftables numgen)")
    parser.add_argument("--folder", help="(internal) the bench's temporary folder")
    parser.add_argument("--inside", action="store_true", help="(internal) inside the bench's namespace")
    parser.add_argument("--node-child", help="(internal) run one node inside its namespaces")
    a = parser.parse_args()
    if a.node_child is not None:
        return node_child(a)
    if a.inside:
        return run_inside(a)
    probe = subprocess.run(["unshare", "-rn", "-T", "--monotonic", "1", "--fork", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        print("SKIPPED: user, network and time namespaces are not allowed here (" + probe.stderr.strip() + ")")
        return 0
    if a.ptp and not shutil.which("ptp4l"):
        print("SKIPPED: linuxptp's ptp4l is not installed (scripts/install-deps installs it)")
        return 0
    if a.loss > 0 and not shutil.which("nft"):
        print("SKIPPED: nftables' nft is not installed (scripts/install-deps installs it)")
        return 0
    with tempfile.TemporaryDirectory(prefix="glint_veth_bench_") as folder:
        return subprocess.run(["unshare", "-rn", sys.executable, os.path.abspath(__file__), "--inside", "--folder",
                               folder] + sys.argv[1:], timeout=a.duration + 120).returncode


if __name__ == "__main__":
    sys.exit(main())
