"""The robot side and the controller in two processes, over UDP multicast inside a
private network namespace this test makes (nothing leaves it): a closed loop of a few
pushes through messages alone, and the watchdog when the robot is killed mid-push.
Skipped where a namespace cannot be made (not root, no unshare)."""

import json
import subprocess
import sys

import pytest

from pile_drake.hardware.netns import TEST_URL, namespace_command, namespace_unavailable

WHY = namespace_unavailable()
pytestmark = pytest.mark.skipif(WHY is not None, reason=WHY or "")
CLI = f"{sys.executable} -m pile_drake.cli"
# On a loaded 2-core machine (the suite under xdist) the processes can starve each other past
# the real robot's 100 ms; the watchdog itself is tested at its own limit below.
TIMEOUT = "--status-timeout 0.5 --command-timeout 0.5"


def in_namespace(tmp_path, script: str, timeout: float = 240):
    proc = subprocess.run(
        namespace_command(f"cd {tmp_path}; {script}"), capture_output=True, text=True, timeout=timeout
    )
    logs = {p.name: p.read_text() for p in tmp_path.glob("*.log")}
    return proc, logs


def test_two_processes_close_the_loop_over_lcm(tmp_path):
    proc, logs = in_namespace(
        tmp_path,
        (
            f"{CLI} robot-sim --lcm-url '{TEST_URL}' --seed 2 --carrots 50 --realtime 0 > robot.log 2>&1 & R=$!; "
            f"{CLI} calibrate --from-lcm --lcm-url '{TEST_URL}' --out cal.json > cal.log 2>&1 && "
            f"{CLI} run --hardware lcm --lcm-url '{TEST_URL}' --calibration cal.json --seed 2 --carrots 50 --pushes 2 "
            f"{TIMEOUT} --json run.json --no-progress > run.log 2>&1; RC=$?; kill $R; wait $R; exit $RC"
        ),
    )
    assert proc.returncode == 0, logs
    result = json.loads((tmp_path / "run.json").read_text())
    assert result["hardware"] == "lcm" and len(result["steps"]) == 2
    assert result["rates_hz"]["status"] > 50 and result["rates_hz"]["images"] > 0.5
    assert result["final"]["V_true"] != result["initial"]["V_true"]  # the pushes moved the pile
    assert result["latency_image_to_push_s"]["count"] == 2
    assert "pushes in" in logs["run.log"]


def test_killing_the_robot_mid_push_stops_the_controller_with_a_message(tmp_path):
    # the robot in real time; killed (SIGKILL) once the controller reports its first push
    proc, logs = in_namespace(
        tmp_path,
        (
            f"{CLI} robot-sim --lcm-url '{TEST_URL}' --seed 2 --carrots 50 > robot.log 2>&1 & R=$!; "
            f"{CLI} calibrate --from-lcm --lcm-url '{TEST_URL}' --out cal.json > cal.log 2>&1 || exit 9; "
            f"{CLI} run --hardware lcm --lcm-url '{TEST_URL}' --calibration cal.json --seed 2 --carrots 50 --pushes 3 "
            f"--status-timeout 0.25 --command-timeout 0.5 --no-progress > run.log 2>&1 & C=$!; "
            "for i in $(seq 600); do grep -q 'push 1 started' run.log && break; sleep 0.05; done; "
            "sleep 1; kill -9 $R; T0=$(date +%s.%N); wait $C; RC=$?; T1=$(date +%s.%N); "
            'echo "$RC $T0 $T1" > exit.txt; exit 0'
        ),
    )
    assert proc.returncode == 0, logs
    rc, t0, t1 = (tmp_path / "exit.txt").read_text().split()
    assert "push 1 started" in logs["run.log"], logs
    assert rc == "3", logs
    assert "stopped: no iiwa status on IIWA_STATUS" in logs["run.log"] and "told to hold" in logs["run.log"]
    print(f"controller exit {float(t1) - float(t0):.3f} s after the kill")  # measured in benchmarks, not asserted


@pytest.mark.slow  # Ctrl-C itself is tested in process (test_hardware_loop.py); this is its CLI path
def test_ctrl_c_on_the_controller_holds_and_keeps_the_finished_pushes(tmp_path):
    proc, logs = in_namespace(
        tmp_path,
        (
            f"{CLI} robot-sim --lcm-url '{TEST_URL}' --seed 2 --carrots 50 --realtime 0 > robot.log 2>&1 & R=$!; "
            f"{CLI} calibrate --from-lcm --lcm-url '{TEST_URL}' --out cal.json > cal.log 2>&1 || exit 9; "
            f"{CLI} run --hardware lcm --lcm-url '{TEST_URL}' --calibration cal.json --seed 2 --carrots 50 --pushes 5 "
            f"{TIMEOUT} --json run.json --no-progress > run.log 2>&1 & C=$!; "
            "for i in $(seq 900); do grep -q 'push 2 started' run.log && break; sleep 0.05; done; "
            "kill -INT $C; wait $C; echo $? > exit.txt; kill $R; wait $R; exit 0"
        ),
    )
    assert proc.returncode == 0, logs
    assert (tmp_path / "exit.txt").read_text().strip() == "130", logs
    assert "interrupted: after 1 of 5 pushes; the arm was told to hold" in logs["run.log"], logs
    result = json.loads((tmp_path / "run.json").read_text())
    assert result["partial"] is True and len(result["steps"]) == 1
