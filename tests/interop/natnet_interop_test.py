#!/usr/bin/env python3
"""NatNet interoperability: `glint live --stream natnet://` read by python_natnet (../shared/peers/natnet).

glint live replays a rendered recording of a car (one rigid body, one marker hidden from every camera for
half a second, which the causal filler predicts) in real time and streams it over Glint's own UDP stream
(received by `glint listen --json`, the reference) and two NatNet servers:

  - multicast (239.255.42.99:1511, the default): python_natnet's Client discovers the server by broadcast,
    connects, synchronises its clock by echo, reads the model definitions, and its callback gets every frame;
  - unicast (multicast=0): a client made of python_natnet's protocol module on a plain socket connects,
    asks for Bitstream 3.0 (accepted) and 4.1 (refused), reads the model definitions, keeps itself alive,
    decodes every frame strictly, and sends garbage, malformed requests and a flood, which are counted.

Every rigid body and marker must equal the UDP stream's of the same frame to float precision (a predicted
marker flagged occluded), with the capture instant and the latency the UDP stream gives. Multicast and
broadcast on loopback need their own network namespace: the test runs itself in `unshare -rn` (lo up, a
route for multicast and broadcast); where that is not allowed it says so and checks unicast alone.
"""

import argparse
import bisect
import json
import os
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import glint_scene  # noqa: E402

RATE = 60
SECONDS = 3.0


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


class Check:
    def __init__(self):
        self.failures = []

    def that(self, ok, what):
        print(("ok:   " if ok else "FAIL: ") + what, flush=True)
        if not ok:
            self.failures.append(what)


def same_body(natnet_body, udp_body):
    return (natnet_body["position"] == [f32(v) for v in udp_body["position"]]
            and natnet_body["orientation"] == [f32(v) for v in udp_body["quaternion_xyzw"]]
            and natnet_body["mean_error"] == f32(udp_body["rms"])
            and natnet_body["tracking_valid"] == udp_body["tracked"])


def same_markers(natnet_markers, udp_markers):
    ours = sorted((m["marker_id"], m["model_id"], tuple(m["position"]), m["residual"], m["occluded"])
                  for m in natnet_markers)
    # NatNet's residual is the marker's RMS uncertainty where the UDP stream (version 2) has its covariance.
    theirs = sorted((m["id"], 0, tuple(f32(m[k]) for k in "xyz"),
                     f32(m["residual"] if m.get("uncertainty") is None else m["uncertainty"]), m["predicted"])
                    for m in udp_markers)
    return ours == theirs


def compare(check, name, frames_by_index, received, names):
    """received: list of (udp frame index or None, natnet body dicts, natnet marker dicts, timing dict); names:
    the model definitions the client got, id -> name."""
    matched = [r for r in received if r[0] is not None]
    check.that(len(received) > 0 and len(matched) == len(received),
               f"{name}: {len(received)} frames received, {len(matched)} matched to a UDP frame")
    if not matched:
        return
    indices = [r[0] for r in matched]
    # Every frame the UDP stream carried in that span (a frame the pipeline itself dropped under load is
    # in neither stream).
    expected = [i for i in sorted(frames_by_index) if indices[0] <= i <= indices[-1]]
    check.that(indices == expected, f"{name}: every frame of the UDP stream from {indices[0]} to {indices[-1]}, "
               f"in order ({len(indices)} of {len(expected)})")
    bodies_ok = 0
    for i, bodies, _, _ in matched:
        if len(bodies) == 1 and names.get(bodies[0]["id"]) == "car" and same_body(
                bodies[0], frames_by_index[i]["bodies"][0]):
            bodies_ok += 1
        elif bodies_ok + 5 > len(matched) // 2:
            print(f"  frame {i}: {bodies} against {frames_by_index[i]['bodies']}")
    check.that(bodies_ok == len(matched), f"{name}: rigid body 1 'car' equal to the UDP stream's (position, "
               f"quaternion, mean error, tracking valid) in {bodies_ok} of {len(matched)} frames")
    markers_ok = sum(1 for i, _, markers, _ in matched if same_markers(markers, frames_by_index[i]["markers"]))
    check.that(markers_ok == len(matched), f"{name}: labelled markers equal to the UDP stream's (id, position, "
               f"residual, occluded = predicted) in {markers_ok} of {len(matched)} frames")
    predicted = sum(1 for i, _, markers, _ in matched for m in markers if m["occluded"])
    check.that(predicted > 10, f"{name}: {predicted} predicted markers came flagged occluded")
    latency_ok = sum(1 for i, _, _, t in matched if abs(t["system_latency"] - (
        frames_by_index[i]["send_host_time"] - frames_by_index[i]["capture_host_time"])) < 2e-3)
    # The streams are sent one after the other: on a loaded machine a preemption between them shows.
    check.that(latency_ok >= 0.8 * len(matched), f"{name}: system latency within 2 ms of the UDP stream's "
               f"capture-to-send time in {latency_ok} of {len(matched)} frames")


def unicast_client(peer, port, seconds, received, log):
    """python_natnet's protocol module on a plain socket, against the unicast server."""
    sys.path.insert(0, peer)
    from natnet import protocol
    from natnet.protocol import common
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.5)
    server = ("127.0.0.1", port)

    def ask(message, expect):
        packet = protocol.serialize(message) if not isinstance(message, bytes) else message
        sock.sendto(packet, server)
        deadline = time.monotonic() + 10
        while True:
            try:
                data, _ = sock.recvfrom(65536)
            except socket.timeout:  # the server may not be up yet: ask again
                if time.monotonic() > deadline:
                    raise
                sock.sendto(packet, server)
                continue
            message_id, payload = protocol.deserialize_header(data)
            if message_id == expect:
                return message_id, payload

    def request(text):
        packet = struct.pack("<HH", common.MessageId.Request, len(text) + 1) + text.encode() + b"\0"
        _, payload = ask(packet, common.MessageId.Response)
        return payload.data[payload.offset:].tobytes()

    _, payload = ask(protocol.ConnectMessage(), common.MessageId.ServerInfo)
    info = protocol.deserialize_payload(common.MessageId.ServerInfo, payload, strict=True)
    log["server_info"] = (info.app_name, tuple(info.natnet_version), info.connection_info.multicast,
                          info.high_resolution_clock_frequency)
    log["bitstream_3"] = request("Bitstream,3.0")
    log["bitstream_4"] = request("Bitstream,4.1")
    _, payload = ask(protocol.RequestModelDefinitionsMessage(), common.MessageId.ModelDef)
    models = protocol.deserialize_payload(common.MessageId.ModelDef, payload, strict=True).models
    names = {m.id_: m.name for m in models}
    log["models"] = names
    # Bad input: garbage, a lying header, a malformed connect, and a flood of echo requests.
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for packet in (b"\x01\x02\x03", b"\x00\x00\xc8\x00hello", struct.pack("<HH", 0, 4) + b"abcd"):
        junk.sendto(packet, server)
    for i in range(3000):  # 5000 requests a second for 0.6 s, ten times what the server answers
        junk.sendto(protocol.serialize(protocol.EchoRequestMessage(i)), server)
        if i % 100 == 99:
            time.sleep(0.02)
    end = time.monotonic() + seconds
    last_keepalive = 0
    while time.monotonic() < end:
        if time.monotonic() - last_keepalive > 0.5:
            sock.sendto(struct.pack("<HH", common.MessageId.KeepAlive, 0), server)
            last_keepalive = time.monotonic()
        try:
            data, _ = sock.recvfrom(65536)
        except socket.timeout:
            continue
        message_id, payload = protocol.deserialize_header(data)
        if message_id == common.MessageId.ModelDef:  # asked for below, when the models change
            models = protocol.deserialize_payload(message_id, payload, strict=True).models
            names = {m.id_: m.name for m in models}
            log["models"] = names
        if message_id != common.MessageId.FrameOfData:
            continue
        frame = protocol.deserialize_payload(message_id, payload, strict=True)
        if frame.tracked_models_changed and not names:
            sock.sendto(protocol.serialize(protocol.RequestModelDefinitionsMessage()), server)
        t = frame.timing_info
        received.append((frame.frame_number,
                         [{"id": b.id_, "name": names.get(b.id_), "position": list(b.position),
                           "orientation": list(b.orientation), "mean_error": b.mean_error,
                           "tracking_valid": b.tracking_valid} for b in frame.rigid_bodies],
                         [{"model_id": m.model_id, "marker_id": m.marker_id, "position": list(m.position),
                           "residual": m.residual, "occluded": m.occluded} for m in frame.labelled_markers],
                         {"system_latency": (t.transmit_timestamp - t.camera_mid_exposure_timestamp) / 1e9,
                          "mid_exposure": t.camera_mid_exposure_timestamp / 1e9}))
    sock.sendto(struct.pack("<HH", common.MessageId.Disconnect, 0), server)


def run(a, folder, check, multicast):
    live_rig = os.path.join(folder, "live_rig.json")
    body = os.path.join(folder, "car.json")
    udp_json = os.path.join(folder, "udp.json")
    udp_port = glint_scene.free_port()
    unicast_port = glint_scene.free_port()
    listen = subprocess.Popen([a.glint, "listen", f"udp://127.0.0.1:{udp_port}", "--json", "--duration",
                               str(SECONDS + 30)], stdout=open(udp_json, "w"), stderr=subprocess.DEVNULL)
    streams = ["--stream", f"udp://127.0.0.1:{udp_port}?version=2",
               "--stream", f"natnet://127.0.0.1:{unicast_port}?multicast=0&data={glint_scene.free_port()}"]
    if multicast:
        streams += ["--stream", "natnet://127.0.0.1"]
    time.sleep(0.2)
    live = subprocess.Popen([a.glint, "live", "--rig", live_rig, "--rigid-body", body, "--priority", "0", "-q"]
                            + streams, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    multicast_out = os.path.join(folder, "natnet_client.json")
    client = None
    if multicast:
        client = subprocess.Popen([sys.executable, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                                "natnet_client.py"),
                                   "--peer", a.peer, "--seconds", str(SECONDS + 10), "--out", multicast_out],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    received, log = [], {}
    unicast = threading.Thread(target=unicast_client, args=(a.peer, unicast_port, SECONDS + 6, received, log))
    unicast.start()
    live_out, live_err = live.communicate(timeout=90)
    unicast.join()
    if client:
        client.terminate()
        client.wait(timeout=10)
    listen.terminate()
    listen.wait(timeout=10)
    check.that(live.returncode == 0, f"glint live ran (exit {live.returncode}) {live_err.strip()[-300:]}")
    print(live_out[live_out.find("  stream"):], flush=True)

    frames = glint_scene.read_udp_frames(udp_json)
    by_index = {f["frame"]: f for f in frames}
    predicted = sum(1 for f in frames for m in f["markers"] if m["predicted"])
    check.that(len(frames) >= SECONDS * RATE * 0.8 and predicted > 10,
               f"the UDP stream carried {len(frames)} frames with {predicted} predicted markers")

    check.that(log.get("server_info", (None,))[:3] == ("Glint", (3, 0, 0, 0), False),
               f"unicast: server info {log.get('server_info')}")
    check.that(log.get("bitstream_3") == struct.pack("<i", 0), "unicast: Bitstream,3.0 accepted (response 0)")
    check.that(b"refused" in log.get("bitstream_4", b""), f"unicast: Bitstream,4.1 refused: {log.get('bitstream_4')}")
    check.that(log.get("models") == {1: "car"}, f"unicast: model definitions {log.get('models')}")
    compare(check, "unicast", by_index, [(r[0] if r[0] in by_index else None,) + r[1:] for r in received],
            log.get("models", {}))
    unicast_line = [line for line in live_out.splitlines() if f":{unicast_port}" in line]
    bad = int(unicast_line[0].split(" bad inputs")[0].split()[-1]) if unicast_line and "bad inputs" in unicast_line[0] else 0
    # Some of the flood may never reach the server: a loaded machine's receive buffer overflows first.
    check.that(bad >= 3 + 1000, f"unicast: garbage, malformed requests and the flood (3003 datagrams) counted "
               f"and dropped ({bad}), frames served meanwhile")

    if multicast:
        records = [json.loads(line) for line in open(multicast_out)]
        check.that(any(r.get("connected") for r in records), "multicast: python_natnet discovered the server "
                   "by broadcast and connected (clock sync by echo, model definitions)")
        check.that(any(r.get("models") == {"1": "car"} for r in records), "multicast: model callback: 1 'car'")
        times = sorted((f["capture_host_time"], f["frame"]) for f in frames)
        keys = [t for t, _ in times]
        received_mc = []
        for r in records:
            if "timestamp" not in r:
                continue
            i = bisect.bisect_left(keys, r["timestamp"])
            best = min((j for j in (i - 1, i) if 0 <= j < len(keys)), key=lambda j: abs(keys[j] - r["timestamp"]))
            index = times[best][1] if abs(keys[best] - r["timestamp"]) < 2e-3 else None
            received_mc.append((index, r["bodies"], r["markers"], r))
        names = {}
        for r in records:
            names.update({int(k): v for k, v in r.get("models", {}).items()})
        compare(check, "multicast (frames matched by python_natnet's clock-synchronised capture instant "
                "to within 2 ms)", by_index, received_mc, names)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--glint", required=True)
    parser.add_argument("--peer", required=True, help="python_natnet's src folder")
    parser.add_argument("--inside", help="(internal) the folder, when run inside the network namespace")
    a = parser.parse_args()
    check = Check()
    if a.inside:
        for command in (["ip", "link", "set", "lo", "up"], ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"],
                        ["ip", "route", "add", "broadcast", "255.255.255.255", "dev", "lo"]):
            subprocess.run(command, check=True)
        run(a, a.inside, check, multicast=True)
        return 1 if check.failures else 0
    with tempfile.TemporaryDirectory(prefix="glint_natnet_") as folder:
        glint_scene.render_car(a.glint, folder, SECONDS, RATE, hide="*:rear_left:60:90")
        me = [sys.executable, os.path.abspath(__file__), "--glint", a.glint, "--peer", a.peer]
        probe = subprocess.run(["unshare", "-rn", "true"], capture_output=True)
        if probe.returncode == 0:
            result = subprocess.run(["unshare", "-rn"] + me + ["--inside", folder])
            if result.returncode != 0:
                check.failures.append("inside the namespace")
        else:
            print("NOTE: unshare -rn is not allowed here (" + probe.stderr.decode().strip() +
                  "): multicast and discovery not checked, unicast only", flush=True)
            run(a, folder, check, multicast=False)
    if check.failures:
        print("checks failed")
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
