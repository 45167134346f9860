"""The command stream against a steady 200 Hz driver, while the controller plans for seconds.

    sudo python benchmarks/command_stream.py [--seconds 30] [--planning 2.0] [--loads quiet,loaded]

What the arm would see from ``pile-drake run --hardware lcm`` on a real network, without
the simulated robot's own jitter: inside a private network namespace (nothing leaves this
machine), a fake iiwa driver (``pile_drake.hardware.fake_driver``) in a process of its own
publishes statuses at a steady 200 Hz of wall time and records every command it gets. The
controller's process runs the command stream (``StreamProcess``, as ``run --hardware lcm``
does) and, in its main thread, plans real pushes with the IK planner and the safety layer's
trajectory check, each after ``--planning`` s of busy Python (a slow planner), and hands
them over, for ``--seconds`` s. "loaded" adds a busy process at nice 10 on every core.
Prints, from the driver's record: the fraction of statuses answered, the largest step
between consecutive commands (rad and as a fraction of the per-cycle bound), the largest
acceleration, the longest gap between commands, and the driver's own longest gap between
statuses (its steadiness). Writes ``benchmarks/results/command_stream.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

PY = sys.executable
HERE = Path(__file__).resolve()


def setup():
    from pile_drake.arm.scene import board_pose
    from pile_drake.arm.station import make_push_planner
    from pile_drake.hardware.config import HardwareSafety
    from pile_drake.hardware.controller import safety_layer
    from pile_drake.hardware.robot_sim import robot_sim_scenario

    scenario = robot_sim_scenario(seed=0, carrots=10)
    planner, _ = make_push_planner(board_pose(None), scenario.push_cycle, scenario.pusher.arm, scenario.pile)
    safety = HardwareSafety()
    return scenario, planner, safety, safety_layer(planner, safety, scenario.pile.bar_width)


def driver(url: str, seconds: float, out: str) -> None:
    from pydrake.lcm import DrakeLcm

    from pile_drake.hardware.command_stream import raise_thread_priority
    from pile_drake.hardware.fake_driver import FakeIiwaDriver

    _, planner, _, layer = setup()
    lcm = DrakeLcm(url)
    fake = FakeIiwaDriver(lcm, planner.q_home, step_bound=layer.limits.step_bound)
    quit_ = threading.Event()

    def pump():
        raise_thread_priority()
        while not quit_.is_set():  # a zero wait: HandleSubscriptions keeps the lock while it waits
            lcm.HandleSubscriptions(0)
            time.sleep(0.0005)

    threading.Thread(target=pump, daemon=True).start()
    sys.setswitchinterval(0.0005)
    raise_thread_priority()  # the publishing thread inherits it
    fake.start()
    time.sleep(seconds + 15.0)  # the controller needs a few seconds to start
    fake.stop()
    quit_.set()
    summary = fake.log.summary()
    # statuses answered while a controller ran: from its first command to its last
    window = fake.published_at_last_command - fake.published_at_first_command + 1
    summary["fraction_answered"] = fake.log.answered / max(window, 1)
    Path(out).write_text(json.dumps({**summary, "published": fake.published, "window": window}))


def controller(url: str, seconds: float, planning: float, out: str) -> None:
    import numpy as np

    from pile_drake.hardware.command_stream import SampledTrajectory
    from pile_drake.hardware.stream_process import StreamProcess

    scenario, planner, safety, layer = setup()
    stream = StreamProcess(url, layer, safety)
    stream.start()
    assert stream.wait_started(10.0), stream.fault
    actions = np.array([[0.0, -0.1, np.pi / 2, 0.15], [0.05, 0.05, 0.0, 0.1], [-0.05, 0.0, np.pi, 0.12]])
    end, pushes, heading = time.monotonic() + seconds, 0, 0.0
    while time.monotonic() < end and stream.fault is None:
        busy = time.monotonic() + planning
        while time.monotonic() < busy:  # the slow planner holds the interpreter
            pass
        q = stream.hold_position()
        action = actions[pushes % len(actions)]

        def passes(trajectory, q=q):
            return layer.check_trajectory(lambda t: trajectory.value(t).ravel(), trajectory.end_time(), q)

        plan = planner.plan(action, q, heading, accept=passes)
        if not plan.reachable:
            raise RuntimeError(plan.reason)
        finished = stream.finished
        stream.play(SampledTrajectory.of(plan.q, plan.trajectory.end_time(), layer.period))
        while stream.finished == finished and stream.fault is None:
            time.sleep(0.002)
        heading, pushes = plan.heading, pushes + 1
    stream.stop()
    stream.join(10.0)
    Path(out).write_text(json.dumps({"pushes": pushes, "fault": stream.fault, "stream": stream.summary()}))


def run(seconds: float, planning: float, loaded: bool) -> dict:
    from pile_drake.hardware.netns import TEST_URL, namespace_command

    with tempfile.TemporaryDirectory() as tmp:
        load = (
            f"for i in $(seq {os.cpu_count() or 2}); do nice -n 10 {PY} -c 'while True: pass' & done; "
            "LOAD=$(jobs -p | tr '\\n' ' '); "
            if loaded
            else "LOAD=; "
        )
        script = (
            f"cd {tmp}; {load}"
            f"{PY} {HERE} --role driver --url '{TEST_URL}' --seconds {seconds} --out driver.json > driver.log 2>&1 & D=$!; "
            f"{PY} {HERE} --role controller --url '{TEST_URL}' --seconds {seconds} --planning {planning} "
            f"--out controller.json > controller.log 2>&1; "
            'wait $D; [ -n "$LOAD" ] && kill $LOAD; true'
        )
        subprocess.run(namespace_command(script), capture_output=True, text=True)
        folder = Path(tmp)
        try:
            return {
                "driver": json.loads((folder / "driver.json").read_text()),
                **json.loads((folder / "controller.json").read_text()),
            }
        except FileNotFoundError:
            logs = "\n".join(
                (folder / n).read_text() for n in ("driver.log", "controller.log") if (folder / n).exists()
            )
            raise RuntimeError(f"the run wrote no result:\n{logs}") from None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--role", choices=["driver", "controller"])
    parser.add_argument("--url")
    parser.add_argument("--out")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--planning", type=float, default=2.0)
    parser.add_argument("--loads", default="quiet,loaded")
    args = parser.parse_args()
    if args.role == "driver":
        driver(args.url, args.seconds, args.out)
        return 0
    if args.role == "controller":
        controller(args.url, args.seconds, args.planning, args.out)
        return 0
    from pile_drake.hardware.netns import namespace_unavailable

    why = namespace_unavailable()
    if why:
        print(f"cannot run: {why}")
        return 2
    results = {"seconds": args.seconds, "planning_s": args.planning, "cores": os.cpu_count(), "runs": {}}
    print(
        f"{'load':>6} {'pushes':>6} {'answered':>8} {'step rad':>8} {'/bound':>6} {'acc':>5} {'cmd gap ms':>10} "
        f"{'driver gap ms':>13} {'fault'}",
        flush=True,
    )
    for load in args.loads.split(","):
        r = run(args.seconds, args.planning, load == "loaded")
        results["runs"][load] = r
        d = r["driver"]
        print(
            f"{load:>6} {r['pushes']:>6} {100 * d['fraction_answered']:>7.2f}% {d['largest_step_rad']:>8.4f} "
            f"{d['largest_step_fraction_of_bound']:>6.2f} {d['largest_acceleration_rad_s2']:>5.0f} "
            f"{1000 * d['longest_command_gap_s']:>10.1f} {1000 * d['longest_status_gap_s']:>13.1f} {r['fault']}",
            flush=True,
        )
    path = HERE.parent / "results" / "command_stream.json"
    path.write_text(json.dumps(results, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
