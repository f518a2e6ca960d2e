"""Helpers of the tests that put capture nodes in network namespaces of their own (veth pairs)."""

import subprocess
import time


def sh(*command):
    subprocess.run(list(command), check=True)


def join_veth(interface, address, timeout=10):
    """Inside a node's network namespace: waits for `interface` (its end of the veth pair, moved in by
    the parent), brings up loopback and the interface with `address` (CIDR). False if it never came."""
    deadline = time.time() + timeout
    while subprocess.run(["ip", "link", "show", interface], capture_output=True).returncode != 0:
        if time.time() > deadline:
            print(f"{interface} never arrived", flush=True)
            return False
        time.sleep(0.02)
    sh("ip", "link", "set", "lo", "up")
    sh("ip", "addr", "add", address, "dev", interface)
    sh("ip", "link", "set", interface, "up")
    return True
