"""The simulated robot's status stream: how steady its 200 Hz is, camera rendered in the
status diagram (the old way) or in its own thread (the new), on a quiet and a loaded machine.

    python benchmarks/robot_sim_rate.py [--duration 20] [--carrots 100] [--seed 0] [--load-nice 10] [--json F]

Runs what ``pile-drake robot-sim --realtime 1 --lcm-url memq:// --duration 20`` runs
(``run_robot_sim``), in this process, and subscribes to ``IIWA_STATUS`` and
``PILE_CAMERA`` on the same ``memq://`` DrakeLcm: each message is timed (wall clock) as
the status simulator hands it out. Prints, per machine load and way: the statuses, the
achieved rate, the longest gap between two statuses and the gaps' 99th percentile, the
camera frames published (and dropped), and a frame's latency: from when its robot time
came on the wall clock (paced in real time, the statuses are never early: the earliest of
them gives the clock) to its arrival. "loaded" runs one busy loop per core beside it (at ``nice
--load-nice``), as a controller and other work share a small machine.
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import time

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from pile_drake.hardware.config import RobotSimRates
from pile_drake.hardware.robot_sim import build_robot_sim, robot_sim_scenario, run_robot_sim


def utime_at(offset: int):
    """A message's ``utime`` (int64, big-endian) at ``offset`` bytes into its encoding:
    read without decoding the rest (8 bytes of fingerprint first)."""
    return lambda data: struct.unpack_from(">q", data, offset)[0]


STATUS_UTIME = utime_at(8)  # lcmt_iiwa_status: utime first
FRAME_UTIME = utime_at(12)  # lcmt_image_array: header (seq int32, utime int64, ...) first


def measure(scenario, duration: float, camera_in_diagram: bool, camera_period: float) -> dict:
    """One real-time run of ``duration`` s of robot time: its status gaps and frames."""
    lcm = DrakeLcm("memq://")
    robot = build_robot_sim(
        scenario, lcm, rates=RobotSimRates(camera_period=camera_period), camera_in_diagram=camera_in_diagram
    )
    statuses, frames = {}, {}  # utime -> wall time handed out
    lcm.Subscribe("IIWA_STATUS", lambda d: statuses.setdefault(STATUS_UTIME(d), time.perf_counter()))
    lcm.Subscribe("PILE_CAMERA", lambda d: frames.setdefault(FRAME_UTIME(d), time.perf_counter()))
    simulator = Simulator(robot.diagram)
    simulator.set_target_realtime_rate(1.0)
    run_robot_sim(robot, simulator, lcm, duration, lock_step=False)
    wall = np.array([statuses[u] for u in sorted(statuses)])
    gaps = np.diff(wall)
    start = min(statuses[u] - 1e-6 * u for u in statuses)  # the wall time of robot time 0
    latency = [frames[u] - (start + 1e-6 * u) for u in frames]
    return {
        "statuses": len(wall),
        "rate_hz": (len(wall) - 1) / (wall[-1] - wall[0]),
        "longest_gap_ms": 1000 * float(gaps.max()),
        "p99_gap_ms": 1000 * float(np.percentile(gaps, 99)),
        "frames": len(frames),
        "dropped": robot.camera.dropped if robot.camera is not None else 0,
        "frame_latency_median_ms": 1000 * float(np.median(latency)),
        "frame_latency_max_ms": 1000 * float(np.max(latency)),
    }


def busy_loops(count: int, nice: int) -> list[subprocess.Popen]:
    """``count`` busy-loop processes at ``nice``."""
    return [subprocess.Popen(["nice", "-n", str(nice), sys.executable, "-c", "while True: pass"]) for _ in range(count)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="robot seconds per run (default 20)")
    parser.add_argument("--carrots", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--camera-period", type=float, default=0.5)
    parser.add_argument("--load-nice", type=int, default=10, help="the busy loops' nice value (default 10)")
    parser.add_argument("--json", help="write the numbers to this file")
    args = parser.parse_args()
    scenario = robot_sim_scenario(args.seed, args.carrots)
    cores = os.cpu_count() or 1
    rows = {}
    print(
        f"{args.duration:g} s of robot time per run, {args.carrots} carrots, {cores} cores, "
        f"loaded: {cores} busy loops at nice {args.load_nice}",
        flush=True,
    )
    print(
        f"{'load':>6} {'camera':>12} {'statuses':>8} {'rate Hz':>7} {'longest gap ms':>14} {'p99 gap ms':>10} "
        f"{'frames':>6} {'dropped':>7} {'frame latency ms (median/max)':>29}",
        flush=True,
    )
    for load in ("quiet", "loaded"):
        loops = busy_loops(cores, args.load_nice) if load == "loaded" else []
        try:
            for way, in_diagram in (("in diagram", True), ("own thread", False)):
                row = measure(scenario, args.duration, in_diagram, args.camera_period)
                rows[f"{load} {way}"] = row
                latency = f"{row['frame_latency_median_ms']:.0f} / {row['frame_latency_max_ms']:.0f}"
                print(
                    f"{load:>6} {way:>12} {row['statuses']:>8} {row['rate_hz']:>7.1f} {row['longest_gap_ms']:>14.1f} "
                    f"{row['p99_gap_ms']:>10.1f} {row['frames']:>6} {row['dropped']:>7} {latency:>29}",
                    flush=True,
                )
        finally:
            for proc in loops:
                proc.kill()
                proc.wait()
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {"duration": args.duration, "carrots": args.carrots, "cores": cores, "load_nice": args.load_nice}
                | {"runs": rows},
                f,
                indent=2,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
