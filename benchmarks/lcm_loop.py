"""The closed loop over LCM, two processes, beside the in-process arm loop on the same seeds.

    sudo python benchmarks/lcm_loop.py [--seeds 0-4] [--pushes 30] [--carrots 100] [--realtime-pushes 5]
                                       [--status-timeout 0.1]

Per seed, inside a private network namespace (``pile_drake.hardware.netns``: nothing
leaves this machine): ``pile-drake robot-sim --realtime 0 --seed S`` in its own process,
``pile-drake calibrate --from-lcm`` from its camera, then ``pile-drake run --hardware lcm``
with the shipped switched-linear model; and the in-process arm loop
(``run_closed_loop`` on the same arm scenario, rendered camera from the same pose) on the
same seed. Prints per seed final/initial ``V_true`` of both, the LCM loop's contact
tracking error, achieved status and image rates, and the latency from an image's arrival
to the first command of the push decided on it (median, max). Then one more LCM run at
``--realtime 1`` for ``--realtime-pushes`` pushes: the wall time per push against the
robot's time per push (does the loop keep up with real time?). Last, three times: the
real-time robot is SIGKILLed mid-push and the time until the controller (default 0.1 s
watchdog) has exited is measured. Writes everything to
``benchmarks/results/lcm_loop.json``. Run it on a quiet machine: on 2 cores, anything
else running can starve the simulated robot past the 100 ms status watchdog (the run then
stops, as it should); ``--status-timeout 0.5`` keeps it going there, and the table's
"gap ms" column says how long the longest gap between two statuses was.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from pile_drake.hardware.netns import TEST_URL, namespace_command, namespace_unavailable

PY = sys.executable


def lcm_run(seed: int, pushes: int, carrots: int, realtime: float, folder: Path, status_timeout: float = 0.1) -> dict:
    cli = f"{PY} -m pile_drake.cli"
    script = (
        f"cd {folder}; "
        f"{cli} robot-sim --lcm-url '{TEST_URL}' --seed {seed} --carrots {carrots} --realtime {realtime} "
        f"> robot.log 2>&1 & ROBOT=$!; "
        f"{cli} calibrate --from-lcm --lcm-url '{TEST_URL}' --out cal.json > calibrate.log 2>&1 && "
        f"{cli} run --hardware lcm --lcm-url '{TEST_URL}' --calibration cal.json --seed {seed} --carrots {carrots} "
        f"--pushes {pushes} --status-timeout {status_timeout} --json run.json --no-progress > run.log 2>&1; RC=$?; "
        f"kill $ROBOT; wait $ROBOT; exit $RC"
    )
    proc = subprocess.run(namespace_command(script), capture_output=True, text=True)
    if proc.returncode != 0:
        logs = "\n".join(
            (folder / n).read_text() for n in ("calibrate.log", "run.log", "robot.log") if (folder / n).exists()
        )
        raise RuntimeError(f"seed {seed}: the LCM run failed (exit {proc.returncode}):\n{logs}\n{proc.stderr}")
    result = json.loads((folder / "run.json").read_text())
    result["calibration_rms_px"] = json.loads((folder / "cal.json").read_text())["rms_px"]
    return result


def kill_latency(seed: int, carrots: int, folder: Path) -> dict:
    """SIGKILL the real-time robot 1 s into the controller's second push: seconds until the
    controller (default 0.1 s status watchdog) has exited, and its message."""
    cli = f"{PY} -m pile_drake.cli"
    script = (
        f"cd {folder}; {cli} robot-sim --lcm-url '{TEST_URL}' --seed {seed} --carrots {carrots} > robot.log 2>&1 & R=$!; "
        f"{cli} calibrate --from-lcm --lcm-url '{TEST_URL}' --out cal.json > calibrate.log 2>&1 || exit 9; "
        f"{cli} run --hardware lcm --lcm-url '{TEST_URL}' --calibration cal.json --seed {seed} --carrots {carrots} "
        f"--pushes 5 --no-progress > run.log 2>&1 & C=$!; "
        "for i in $(seq 900); do grep -q 'push 2 started' run.log && break; sleep 0.05; done; "
        'sleep 1; kill -9 $R; T0=$(date +%s.%N); wait $C; RC=$?; T1=$(date +%s.%N); echo "$RC $T0 $T1" > exit.txt'
    )
    subprocess.run(namespace_command(script), capture_output=True, text=True)
    rc, t0, t1 = (folder / "exit.txt").read_text().split()
    message = [line for line in (folder / "run.log").read_text().splitlines() if "stopped" in line]
    return {"exit_code": int(rc), "seconds": float(t1) - float(t0), "message": message[-1] if message else ""}


def in_process_run(seed: int, pushes: int, carrots: int) -> dict:
    from pile_drake.hardware.robot_sim import robot_sim_scenario
    from pile_drake.loops.diagram_loop import run_closed_loop

    scenario = robot_sim_scenario(seed, carrots).replace(pushes=pushes)
    return run_closed_loop(scenario, progress=False).result


def ratio(result: dict) -> float:
    return result["final"]["V_true"] / result["initial"]["V_true"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-4")
    parser.add_argument("--pushes", type=int, default=30)
    parser.add_argument("--carrots", type=int, default=100)
    parser.add_argument("--realtime-pushes", type=int, default=5)
    parser.add_argument(
        "--status-timeout",
        type=float,
        default=0.1,
        help="the controller's status watchdog (s; default 0.1, the real robot's)",
    )
    args = parser.parse_args()
    why = namespace_unavailable()
    if why:
        print(f"cannot run: {why}")
        return 2
    from pile_drake.cli import parse_seeds

    seeds = parse_seeds(args.seeds)
    rows, out = [], {"seeds": {}, "pushes": args.pushes, "carrots": args.carrots}
    print(
        f"{'seed':>4} {'LCM Vt/Vt0':>10} {'in-proc':>8} {'track mm':>8} {'status Hz':>9} {'image Hz':>8} "
        f"{'lat med ms':>10} {'lat max ms':>10} {'cal px':>6} {'gap ms':>6}",
        flush=True,
    )
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            lcm = lcm_run(seed, args.pushes, args.carrots, 0, Path(tmp), args.status_timeout)
        local = in_process_run(seed, args.pushes, args.carrots)
        lat = lcm["latency_image_to_push_s"]
        row = {
            "lcm_ratio": ratio(lcm),
            "in_process_ratio": ratio(local),
            "tracking_mm": 1000 * lcm["arm_tracking"]["max_contact_tracking_error_m"],
            "in_process_tracking_mm": 1000 * local["arm_tracking"]["max_contact_tracking_error_m"],
            "status_hz": lcm["rates_hz"]["status"],
            "image_hz": lcm["rates_hz"]["images"],
            "latency_median_ms": 1000 * lat["median"],
            "latency_max_ms": 1000 * lat["max"],
            "calibration_rms_px": lcm["calibration_rms_px"],
            "pushes": len(lcm["steps"]),
            "unreachable": lcm["arm_tracking"]["unreachable_pushes"],
            "max_status_gap_ms": 1000 * lcm["max_status_gap_s"],
        }
        rows.append(row)
        out["seeds"][seed] = row
        print(
            f"{seed:>4} {row['lcm_ratio']:>10.3f} {row['in_process_ratio']:>8.3f} {row['tracking_mm']:>8.1f} "
            f"{row['status_hz']:>9.0f} {row['image_hz']:>8.2f} {row['latency_median_ms']:>10.0f} "
            f"{row['latency_max_ms']:>10.0f} {row['calibration_rms_px']:>6.2f} {row['max_status_gap_ms']:>6.0f}",
            flush=True,
        )
    if args.realtime_pushes:
        with tempfile.TemporaryDirectory() as tmp:
            rt = lcm_run(seeds[0], args.realtime_pushes, args.carrots, 1, Path(tmp), args.status_timeout)
        out["realtime_1"] = {
            "pushes": len(rt["steps"]),
            "wall_seconds_per_push": rt["wall_seconds_per_push"],
            "robot_seconds_per_push": rt["robot_seconds_per_push"],
            "status_hz": rt["rates_hz"]["status"],
            "image_hz": rt["rates_hz"]["images"],
            "tracking_mm": 1000 * rt["arm_tracking"]["max_contact_tracking_error_m"],
            "latency_median_ms": 1000 * rt["latency_image_to_push_s"]["median"],
            "latency_max_ms": 1000 * rt["latency_image_to_push_s"]["max"],
            "max_status_gap_ms": 1000 * rt["max_status_gap_s"],
        }
        r = out["realtime_1"]
        print(
            f"--realtime 1, seed {seeds[0]}, {r['pushes']} pushes: {r['wall_seconds_per_push']:.2f} s wall per push "
            f"for {r['robot_seconds_per_push']:.2f} s of robot time (x{r['robot_seconds_per_push'] / r['wall_seconds_per_push']:.3f}); "
            f"status {r['status_hz']:.0f} Hz, images {r['image_hz']:.2f} Hz, tracking {r['tracking_mm']:.1f} mm, "
            f"latency {r['latency_median_ms']:.0f} ms median, {r['latency_max_ms']:.0f} ms max, "
            f"longest status gap {r['max_status_gap_ms']:.0f} ms"
        )
    kills = []
    for seed in seeds[:3]:
        with tempfile.TemporaryDirectory() as tmp:
            kills.append(kill_latency(seed, args.carrots, Path(tmp)))
        k = kills[-1]
        print(
            f"robot killed mid-push (seed {seed}): controller exit {k['exit_code']} after {k['seconds']:.3f} s: "
            f"{k['message']}",
            flush=True,
        )
    out["kills"] = kills
    import numpy as np

    for key in ("lcm_ratio", "in_process_ratio"):
        vals = [r[key] for r in rows]
        out[f"mean_{key}"] = float(np.mean(vals))
    print(f"mean final/initial V_true: LCM {out['mean_lcm_ratio']:.3f}, in-process {out['mean_in_process_ratio']:.3f}")
    path = Path(__file__).parent / "results" / "lcm_loop.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
