#!/usr/bin/env python3
"""A NatNet client built on python_natnet (the third-party peer in ../shared/peers/natnet): discovers or
connects to a server, then writes one JSON object per frame its callback receives (rigid bodies, labelled
markers, the frame's timestamp on this host's clock and its latencies) for tests/interop/natnet_interop_test.py.

Usage: natnet_client.py --peer PEER_SRC --seconds S [--server ADDRESS] --out FILE
"""

import argparse
import json
import sys
import time


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--peer", required=True, help="python_natnet's src folder")
    parser.add_argument("--seconds", type=float, required=True)
    parser.add_argument("--server", default=None, help="address; discovery when left out")
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    sys.path.insert(0, a.peer)
    import natnet  # noqa: E402

    out = open(a.out, "w")
    models = {}

    def on_models(rigid_bodies, skeletons, markersets):
        for b in rigid_bodies:
            models[b.id_] = b.name
        out.write(json.dumps({"models": {str(k): v for k, v in models.items()}}) + "\n")

    def on_frame(rigid_bodies, markers, timing):
        out.write(json.dumps({
            "timestamp": timing.timestamp,
            "system_latency": timing.system_latency,
            "transit_latency": timing.transit_latency,
            "bodies": [{"id": b.id_, "name": models.get(b.id_), "position": list(b.position),
                        "orientation": list(b.orientation), "mean_error": b.mean_error,
                        "tracking_valid": b.tracking_valid} for b in rigid_bodies],
            "markers": [{"model_id": m.model_id, "marker_id": m.marker_id, "position": list(m.position),
                         "residual": m.residual, "occluded": m.occluded, "model_solved": m.model_solved,
                         "point_cloud_solved": m.point_cloud_solved} for m in markers],
        }) + "\n")

    deadline = time.monotonic() + 20
    while True:  # the server may not be up yet
        try:
            client = natnet.Client.connect(a.server, timeout=1)
            break
        except (natnet.DiscoveryError, OSError, TypeError, AttributeError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    client.set_model_callback(on_models)
    client.set_callback(on_frame)
    out.write(json.dumps({"connected": True}) + "\n")
    out.flush()
    end = time.monotonic() + a.seconds
    while time.monotonic() < end:
        client.run_once(timeout=0.5)
    out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
