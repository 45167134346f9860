"""The closed loop over LCM in separate processes, its command stream recorded by a third.

    sudo python benchmarks/lcm_loop.py [--seeds 0] [--pushes 30] [--carrots 100]
                                       [--modes lockstep,realtime] [--loads quiet,loaded]
                                       [--kills 3] [--in-process]

Per seed, mode and load, inside a private network namespace (``pile_drake.hardware.netns``:
nothing leaves this machine): ``pile-drake robot-sim`` (``--realtime 0``, lock-step, or
``--realtime 1``) in its own process, ``pile-drake calibrate --from-lcm`` from its camera,
``python -m pile_drake.hardware.stream_recorder`` listening to the status and command
channels, then ``pile-drake run --hardware lcm`` with the shipped switched-linear model
and the default watchdogs. "loaded" runs a busy process at nice 10 on every core
throughout. Prints per run: pushes done and the exit code, final/initial ``V_true``, the
largest step between consecutive commands (rad, and as a fraction of the per-cycle
bound), the longest gap between commands and the fraction of statuses answered (as the
recorder saw them on the wire), the longest gap between statuses (the simulated robot's
own steadiness), the contact tracking error, and the latency from an image's arrival to
the push decided on it. With ``--in-process``, the in-process arm loop on the same seed
beside it. Last, ``--kills`` times: the real-time robot is SIGKILLed mid-push and the time
until the controller has exited is measured. Writes ``benchmarks/results/lcm_loop.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from pile_drake.hardware.netns import TEST_URL, namespace_command, namespace_unavailable

PY = sys.executable
CLI = f"{PY} -m pile_drake.cli"
LOAD_ON = (
    f"for i in $(seq {os.cpu_count() or 2}); do nice -n 10 {PY} -c 'while True: pass' & done; "
    "LOAD=$(jobs -p | tr '\\n' ' '); "
)


def lcm_run(seed: int, pushes: int, carrots: int, realtime: float, loaded: bool, folder: Path) -> dict:
    """One run; its result (partial if it stopped), the recorder's figures, the exit code."""
    script = (
        f"cd {folder}; "
        + (LOAD_ON if loaded else "LOAD=; ")
        + f"{CLI} robot-sim --lcm-url '{TEST_URL}' --seed {seed} --carrots {carrots} --realtime {realtime} "
        f"> robot.log 2>&1 & ROBOT=$!; "
        f"{CLI} calibrate --from-lcm --lcm-url '{TEST_URL}' --out cal.json > calibrate.log 2>&1 || exit 9; "
        f"{PY} -m pile_drake.hardware.stream_recorder --lcm-url '{TEST_URL}' --out stream.json > recorder.log 2>&1 & "
        "REC=$!; sleep 2; "
        f"{CLI} run --hardware lcm --lcm-url '{TEST_URL}' --calibration cal.json --seed {seed} --carrots {carrots} "
        f"--pushes {pushes} --json run.json --no-progress > run.log 2>&1; RC=$?; "
        'kill -TERM $REC; wait $REC; kill $ROBOT; wait $ROBOT; [ -n "$LOAD" ] && kill $LOAD; echo $RC > rc.txt'
    )
    proc = subprocess.run(namespace_command(script), capture_output=True, text=True)
    logs = "\n".join(
        f"--- {n}\n" + (folder / n).read_text()[-3000:]
        for n in ("calibrate.log", "run.log", "robot.log", "recorder.log")
        if (folder / n).exists()
    )
    if not (folder / "run.json").exists() or not (folder / "stream.json").exists():
        raise RuntimeError(f"seed {seed}: the LCM run wrote no result (exit {proc.returncode}):\n{logs}\n{proc.stderr}")
    result = json.loads((folder / "run.json").read_text())
    result["wire"] = json.loads((folder / "stream.json").read_text())
    result["exit_code"] = int((folder / "rc.txt").read_text())
    result["calibration_rms_px"] = json.loads((folder / "cal.json").read_text())["rms_px"]
    if result["exit_code"] != 0:
        result["log_tail"] = logs[-2000:]
    return result


def kill_latency(seed: int, carrots: int, folder: Path) -> dict:
    """SIGKILL the real-time robot 1 s into the controller's second push: seconds until the
    controller (default watchdogs) has exited, and its message."""
    script = (
        f"cd {folder}; {CLI} robot-sim --lcm-url '{TEST_URL}' --seed {seed} --carrots {carrots} > robot.log 2>&1 & R=$!; "
        f"{CLI} calibrate --from-lcm --lcm-url '{TEST_URL}' --out cal.json > calibrate.log 2>&1 || exit 9; "
        f"{CLI} run --hardware lcm --lcm-url '{TEST_URL}' --calibration cal.json --seed {seed} --carrots {carrots} "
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


def ratio(result: dict):
    try:
        return result["final"]["V_true"] / result["initial"]["V_true"]
    except (TypeError, ZeroDivisionError, KeyError):
        return None


def row_of(result: dict) -> dict:
    wire, own = result["wire"], result["command_stream"]
    lat = result["latency_image_to_push_s"]
    return {
        "exit_code": result["exit_code"],
        "pushes": len(result["steps"]),
        "stopped": result.get("stopped"),
        "v_ratio": ratio(result),
        "largest_step_rad": wire["largest_step_rad"],
        "largest_step_fraction_of_bound": wire["largest_step_fraction_of_bound"],
        "largest_acceleration_rad_s2": wire["largest_acceleration_rad_s2"],
        "longest_command_gap_ms": 1000 * wire["longest_command_gap_s"],
        "fraction_answered": wire["fraction_answered"],
        "longest_status_gap_ms": 1000 * wire["longest_status_gap_s"],
        "controller_longest_command_gap_ms": 1000 * own["longest_command_gap_s"],
        "controller_largest_step_fraction_of_bound": own["largest_step_fraction_of_bound"],
        "controller_largest_acceleration_rad_s2": own["largest_acceleration_rad_s2"],
        "controller_commands": own["commands"],
        "wire_commands": wire["commands"],
        "stream_priority": own.get("priority"),
        "controller_fraction_answered": own["fraction_answered"],
        "tracking_mm": 1000 * result["arm_tracking"]["max_contact_tracking_error_m"],
        "status_hz": result["rates_hz"]["status"],
        "latency_median_ms": None if lat["median"] is None else 1000 * lat["median"],
        "latency_max_ms": None if lat["max"] is None else 1000 * lat["max"],
        "wall_seconds_per_push": result["wall_seconds_per_push"],
        "robot_seconds_per_push": result["robot_seconds_per_push"],
        "rejected_messages": result["rejected_messages"],
    }


def fmt(v, spec):
    return "-" if v is None else format(v, spec)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--pushes", type=int, default=30)
    parser.add_argument("--carrots", type=int, default=100)
    parser.add_argument("--modes", default="lockstep,realtime")
    parser.add_argument("--loads", default="quiet,loaded")
    parser.add_argument("--kills", type=int, default=3)
    parser.add_argument("--in-process", action="store_true", help="also the in-process arm loop per seed")
    args = parser.parse_args()
    why = namespace_unavailable()
    if why:
        print(f"cannot run: {why}")
        return 2
    from pile_drake.cli import parse_seeds

    seeds = parse_seeds(args.seeds)
    modes = {"lockstep": 0, "realtime": 1}
    out = {"pushes": args.pushes, "carrots": args.carrots, "cores": os.cpu_count(), "runs": []}
    print(
        f"{'seed':>4} {'mode':>8} {'load':>6} {'exit':>4} {'pushes':>6} {'Vt/Vt0':>7} {'step rad':>8} {'/bound':>6} "
        f"{'acc':>5} {'cmd gap ms':>10} {'answered':>8} {'status gap ms':>13} {'track mm':>8} {'status Hz':>9} "
        f"{'lat ms':>11}",
        flush=True,
    )
    for seed in seeds:
        for mode in args.modes.split(","):
            for load in args.loads.split(","):
                with tempfile.TemporaryDirectory() as tmp:
                    result = lcm_run(seed, args.pushes, args.carrots, modes[mode], load == "loaded", Path(tmp))
                row = {"seed": seed, "mode": mode, "load": load, **row_of(result)}
                out["runs"].append(row)
                print(
                    f"{seed:>4} {mode:>8} {load:>6} {row['exit_code']:>4} {row['pushes']:>6} "
                    f"{fmt(row['v_ratio'], '.3f'):>7} {row['largest_step_rad']:>8.4f} "
                    f"{fmt(row['largest_step_fraction_of_bound'], '.2f'):>6} {row['largest_acceleration_rad_s2']:>5.0f} "
                    f"{row['longest_command_gap_ms']:>10.1f} {100 * row['fraction_answered']:>7.2f}% "
                    f"{row['longest_status_gap_ms']:>13.1f} {row['tracking_mm']:>8.1f} {fmt(row['status_hz'], '.0f'):>9} "
                    f"{fmt(row['latency_median_ms'], '.0f'):>5}/{fmt(row['latency_max_ms'], '.0f'):<5}",
                    flush=True,
                )
                print(
                    f"     the controller's own count: {row['controller_commands']} commands (the recorder "
                    f"missed {row['controller_commands'] - row['wire_commands']}), largest step {fmt(row['controller_largest_step_fraction_of_bound'], '.2f')} "
                    f"of the bound, {row['controller_largest_acceleration_rad_s2']:.0f} rad/s², longest gap "
                    f"{row['controller_longest_command_gap_ms']:.1f} ms; stream: {row['stream_priority']}",
                    flush=True,
                )
                if row["exit_code"]:
                    print(f"     stopped: {row['stopped']}", flush=True)
        if args.in_process:
            local = in_process_run(seed, args.pushes, args.carrots)
            out.setdefault("in_process", {})[seed] = {
                "v_ratio": ratio(local),
                "tracking_mm": 1000 * local["arm_tracking"]["max_contact_tracking_error_m"],
            }
            print(f"{seed:>4} in-process Vt/Vt0 {ratio(local):.3f}", flush=True)
    kills = []
    for k in range(args.kills):
        with tempfile.TemporaryDirectory() as tmp:
            kills.append(kill_latency(seeds[k % len(seeds)], args.carrots, Path(tmp)))
        print(
            f"robot killed mid-push: controller exit {kills[-1]['exit_code']} after {kills[-1]['seconds']:.3f} s: "
            f"{kills[-1]['message']}",
            flush=True,
        )
    out["kills"] = kills
    path = Path(__file__).parent / "results" / "lcm_loop.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
