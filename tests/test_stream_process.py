"""StreamProcess: the command stream in a child process. The recipe rebuilds the same
safety layer there; over UDP multicast inside a private network namespace this test makes
(nothing leaves it), the child answers a steady 200 Hz fake driver while the parent
computes in Python for 2 s, then plays a trajectory. The namespace part is skipped where
one cannot be made (not root, no unshare)."""

import json
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from pile_drake.arm.scene import board_pose
from pile_drake.arm.station import make_push_planner
from pile_drake.hardware.config import HardwareSafety
from pile_drake.hardware.controller import safety_layer
from pile_drake.hardware.netns import TEST_URL, namespace_command, namespace_unavailable
from pile_drake.hardware.robot_sim import robot_sim_scenario
from pile_drake.hardware.stream_process import LayerRecipe


@pytest.fixture(scope="module")
def layer():
    scenario = robot_sim_scenario(seed=0, carrots=10)
    planner, _ = make_push_planner(board_pose(None), scenario.push_cycle, scenario.pusher.arm, scenario.pile)
    return planner, safety_layer(planner, HardwareSafety(), scenario.pile.bar_width)


def test_the_recipe_crosses_a_process_boundary_and_builds_the_same_layer(layer):
    planner, original = layer
    rebuilt = pickle.loads(pickle.dumps(LayerRecipe.of(original))).build()
    rng = np.random.default_rng(0)
    postures = [planner.q_home, planner.q_home + 0.3, planner.q_home - 0.8]
    postures += [planner.q_home + rng.normal(0, 0.5, 7) for _ in range(20)]
    for q in postures:
        assert rebuilt.check_command(q) == original.check_command(q)
        np.testing.assert_allclose(rebuilt.workspace.tool_points(q), original.workspace.tool_points(q), atol=1e-12)
    assert any(original.check_command(q) for q in postures) and original.check_command(planner.q_home) is None


SCRIPT = textwrap.dedent(
    f"""
    import json, subprocess, sys, threading, time
    import numpy as np
    from pydrake.lcm import DrakeLcm
    from pile_drake.arm.scene import board_pose
    from pile_drake.arm.station import make_push_planner
    from pile_drake.hardware.command_stream import SampledTrajectory
    from pile_drake.hardware.config import HardwareSafety
    from pile_drake.hardware.controller import safety_layer
    from pile_drake.hardware.fake_driver import FakeIiwaDriver
    from pile_drake.hardware.robot_sim import robot_sim_scenario
    from pile_drake.hardware.stream_process import StreamProcess


    def parts():
        scenario = robot_sim_scenario(seed=0, carrots=10)
        planner, _ = make_push_planner(board_pose(None), scenario.push_cycle, scenario.pusher.arm, scenario.pile)
        safety = HardwareSafety(status_timeout=1.0, command_timeout=1.0)
        return planner, safety, safety_layer(planner, safety, scenario.pile.bar_width)


    def driver(seconds):  # in a process of its own: steady, whatever the controller's process does
        planner, safety, layer = parts()
        lcm = DrakeLcm("{TEST_URL}")
        fake = FakeIiwaDriver(lcm, planner.q_home, step_bound=layer.limits.step_bound)
        quit = threading.Event()
        def pump():
            while not quit.is_set():  # a zero wait: HandleSubscriptions keeps the lock while it waits
                lcm.HandleSubscriptions(0); time.sleep(0.0005)
        threading.Thread(target=pump, daemon=True).start()
        fake.start()
        time.sleep(seconds)
        fake.stop(); quit.set()
        window = fake.published_at_last_command - fake.published_at_first_command + 1
        print(json.dumps({{"driver": fake.log.summary(), "answered_in_window": fake.log.answered / window,
                          "last": fake.log.positions()[-1].tolist()}}))


    def controller():
        planner, safety, layer = parts()
        stream = StreamProcess("{TEST_URL}", layer, safety)
        stream.start()
        assert stream.wait_started(20.0), stream.fault
        end = time.monotonic() + 2.0
        x = 0
        while time.monotonic() < end:  # a slow planner, in Python, in the controller's process
            x += 1
        q0 = stream.hold_position()
        delta = np.zeros(7); delta[0] = 0.1
        plan = SampledTrajectory.of(lambda t: q0 + delta * (3 * (t / 0.8) ** 2 - 2 * (t / 0.8) ** 3), 0.8, 0.005)
        stream.play(plan)
        while stream.finished < 1 and stream.fault is None:
            time.sleep(0.01)
        time.sleep(0.1)
        stream.stop(); stream.join(10.0)
        print(json.dumps({{"stream": stream.summary(), "fault": stream.fault, "target": (q0 + delta).tolist()}}))


    if __name__ == "__main__":  # the stream's child process is spawned: it imports this file
        if sys.argv[1] == "driver":
            driver(float(sys.argv[2]))
        else:
            controller()
    """
)


@pytest.mark.skipif(namespace_unavailable() is not None, reason=namespace_unavailable() or "")
def test_the_child_answers_a_steady_driver_whatever_the_parent_computes(tmp_path):
    (tmp_path / "run.py").write_text(SCRIPT)
    run = f"{sys.executable} {tmp_path / 'run.py'}"
    proc = subprocess.run(
        namespace_command(f"{run} driver 20 > {tmp_path}/driver.json & D=$!; {run} controller; R=$?; wait $D; exit $R"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    driven = json.loads((tmp_path / "driver.json").read_text().strip().splitlines()[-1])
    d = driven["driver"]
    assert out["fault"] is None
    # from the stream's first command to its last (not the driver's statuses before and after it ran)
    # loose, because this asserts real time on a shared machine: with the suite's other
    # worker, the driver, the parent's busy loop and the child on 2 cores, a clean-clone CI
    # run answered 69 % of the window. What it guards against is a stream stalled by the
    # parent's 2 s of work: it would miss 400 of these ~600 statuses (answer a third of the
    # window) and leave a 2 s gap. benchmarks/command_stream.py measures the quiet numbers.
    assert driven["answered_in_window"] > 0.5 and d["commands"] > 250, driven
    assert d["longest_command_gap_s"] < 1.0, d
    assert d["largest_step_fraction_of_bound"] <= 1.0 + 1e-9, d
    np.testing.assert_allclose(driven["last"], out["target"], atol=1e-9)  # played to its end, then held
    assert out["stream"]["priority"].startswith("child process")
