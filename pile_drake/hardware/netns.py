"""Run LCM processes where their multicast cannot leave: a private network namespace.

LCM's ``udpm://`` URLs send UDP multicast; on a shared network that reaches every host
that listens. For tests, benchmarks and trying ``pile-drake robot-sim`` on one machine,
:func:`namespace_command` wraps a shell script so that it runs in a network namespace of
its own (``unshare -n``, root only) with just the loopback device, multicast on, and a
route for 239.0.0.0/8 over it; processes started inside reach each other over
``udpm://239.x.y.z:PORT?ttl=0`` and nothing leaves the namespace.
"""

from __future__ import annotations

import os
import shutil
import subprocess

SETUP = "ip link set lo up && ip link set lo multicast on && ip route add 239.0.0.0/8 dev lo"
TEST_URL = "udpm://239.255.76.67:7667?ttl=0"


def namespace_unavailable() -> str | None:
    """None if :func:`namespace_command` can work here, else why not."""
    if os.geteuid() != 0:
        return "a private network namespace needs root (unshare -n)"
    if not shutil.which("unshare") or not shutil.which("ip"):
        return "unshare or ip (iproute2) is not installed"
    probe = subprocess.run(["unshare", "-n", "sh", "-c", SETUP], capture_output=True, text=True)
    if probe.returncode != 0:
        return f"cannot make a network namespace: {probe.stderr.strip()}"
    return None


def namespace_command(script: str) -> list[str]:
    """argv that runs the shell ``script`` in a fresh network namespace set up for LCM."""
    return ["unshare", "-n", "bash", "-c", f"set -e; {SETUP}; set +e; {script}"]
