"""The controller against the simulated robot in one process, over memq:// with one
shared DrakeLcm: the closed loop through messages alone, malformed messages, the
watchdogs, refused commands and the hold."""

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image_array
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from test_hardware_messages import status

from pile_drake.hardware.config import HardwareSafety, RobotSimRates
from pile_drake.hardware.controller import build_hardware_controller
from pile_drake.hardware.messages import decode_color_image
from pile_drake.hardware.robot_sim import build_robot_sim, robot_sim_scenario
from pile_drake.loops.hardware_loop import HardwareLoop
from pile_drake.util.faults import HardwareFault
from pile_drake.vision.calibration import calibrate


class FakeClock:
    """Wall time that moves only when the test says: the watchdogs judge the simulated
    robot's time, so a loaded machine cannot trip them (only the watchdog tests move it
    past a limit on purpose)."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def setup(pushes=2, safety=HardwareSafety(), clock=None, camera_period=0.5):
    lcm = DrakeLcm("memq://")
    scenario = robot_sim_scenario(seed=1, carrots=60).replace(pushes=pushes)
    robot = build_robot_sim(scenario, lcm, rates=RobotSimRates(camera_period=camera_period))
    frames = []
    lcm.Subscribe("PILE_CAMERA", frames.append)
    sim = Simulator(robot.diagram)
    sim.Initialize()
    robot.advance_to(sim, 0.6)  # the camera renders synchronously, in this thread: frames at 0 and 0.5 s
    lcm.HandleSubscriptions(0)
    calibration = calibrate(decode_color_image(lcmt_image_array.decode(frames[-1])))
    loop = HardwareLoop(
        build_hardware_controller(scenario, calibration, lcm, safety=safety),
        lcm,
        safety=safety,
        **({"clock": clock} if clock else {}),
    )
    return lcm, robot, sim, loop


def step(robot, sim, loop, clock=None, dt=0.005):
    robot.advance_to(sim, sim.get_context().get_time() + dt)
    if clock is not None:
        clock.t += dt
    loop.poll(0)


@pytest.fixture(scope="module")
def closed_loop():
    clock = FakeClock()  # the watchdogs judge simulated time, however busy the machine is
    lcm, robot, sim, loop = setup(pushes=2, clock=clock)
    poses0 = robot.pile.GetOutputPort("carrot_poses").Eval(robot.pile.GetMyContextFromRoot(sim.get_context())).copy()
    # a malformed status (3 joints) mid-run: rejected with a message, never a crash
    bad = status(3, 0.0)
    injected = False
    while not loop.done and sim.get_context().get_time() < 40:
        step(robot, sim, loop, clock)
        if not injected and loop.phase_name() == "pushing":
            lcm.Publish("IIWA_STATUS", bad.encode())
            injected = True
    poses1 = robot.pile.GetOutputPort("carrot_poses").Eval(robot.pile.GetMyContextFromRoot(sim.get_context())).copy()
    return loop, loop.result(), poses0, poses1


def test_two_pushes_run_through_messages_alone(closed_loop):
    loop, result, poses0, poses1 = closed_loop
    assert loop.done and len(result["steps"]) == 2 and "partial" not in result
    moved = np.linalg.norm(
        poses1[:, :2] - poses0[:, :2] if poses0.ndim == 2 else (poses1 - poses0).reshape(-1, 3)[:, :2], axis=1
    )
    assert 0 < np.sum(moved > 1e-3) < len(moved)  # the tool pushed some carrots, not all
    # the evaluation channel was read: V_true follows the true pile, V the calibrated image
    assert result["initial"]["V_true"] > 0 and result["final"]["V_true"] != result["initial"]["V_true"]
    assert abs(result["final"]["V"] - result["final"]["V_true"]) < 0.02
    assert result["arm_tracking"]["contact_samples"] > 100
    assert result["arm_tracking"]["max_contact_tracking_error_m"] < 0.02
    assert result["latency_image_to_push_s"]["count"] == 2


def test_a_malformed_status_is_rejected_and_counted(closed_loop):
    loop, result, _, _ = closed_loop
    assert result["rejected_messages"]["status"] == 1  # and the run above went on to the end


def test_the_gate_passes_good_messages_to_drakes_receiver_and_holds_the_last_over_bad_ones():
    from pydrake.common.value import Value
    from pydrake.manipulation import IiwaStatusReceiver
    from pydrake.systems.framework import DiagramBuilder

    from pile_drake.hardware.message_gate import LcmMessageGate
    from pile_drake.hardware.messages import check_status

    builder = DiagramBuilder()
    gate = builder.AddSystem(LcmMessageGate(lcmt_iiwa_status, lambda m: check_status(m, 7), "a status"))
    receiver = builder.AddSystem(IiwaStatusReceiver(7))
    builder.Connect(gate.GetOutputPort("message"), receiver.get_input_port())
    builder.ExportInput(gate.GetInputPort("message"), "message")
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = sim.get_mutable_context()

    port = diagram.get_input_port(0)

    def measured():
        return receiver.get_position_measured_output_port().Eval(receiver.GetMyContextFromRoot(context))

    port.FixValue(context, Value[object](status(7, 0.3, utime=300_000)))
    sim.AdvanceTo(0.01)
    np.testing.assert_allclose(measured(), 0.3)
    port.FixValue(context, Value[object](status(3, 0.9, utime=900_000)))  # would abort IiwaStatusReceiver
    sim.AdvanceTo(0.02)
    np.testing.assert_allclose(measured(), 0.3)
    gate_context = gate.GetMyContextFromRoot(context)
    assert (gate.passed(gate_context), gate.rejected(gate_context)) == (1, 1)


def test_no_status_for_longer_than_the_timeout_stops_and_holds():
    clock = FakeClock()
    lcm, robot, sim, loop = setup(clock=clock)
    for _ in range(300):  # 1.5 s: past the settling, into the loop
        step(robot, sim, loop, clock)
    held = []
    lcm.Subscribe("IIWA_COMMAND", lambda d: held.append(lcmt_iiwa_command.decode(d)))
    clock.t += 0.2  # the robot goes quiet for 0.2 s
    with pytest.raises(HardwareFault, match="no iiwa status on IIWA_STATUS for 0.2"):
        loop.poll(0)
    loop.safety = HardwareSafety(hold_time=0.0)
    loop.hold()
    lcm.HandleSubscriptions(0)
    assert held and np.allclose(held[-1].joint_position, loop.seen.status_position)


def test_no_image_for_longer_than_the_timeout_stops():
    clock = FakeClock()
    # a camera that dies: after the frame the calibration used, the next comes at t = 60 s
    lcm, robot, sim, loop = setup(clock=clock, safety=HardwareSafety(image_timeout=2.0), camera_period=60.0)
    with pytest.raises(HardwareFault, match="no valid camera image on PILE_CAMERA"):
        for _ in range(1000):  # statuses keep coming
            step(robot, sim, loop, clock)
    assert clock.t - 100.0 > 2.0


def test_a_command_beyond_the_allowed_deviation_is_refused_and_the_loop_stops():
    clock = FakeClock()
    lcm, robot, sim, loop = setup(safety=HardwareSafety(max_deviation=1e-4), clock=clock)
    with pytest.raises(HardwareFault, match="refused: joint .* from the measured position"):
        for _ in range(4000):
            step(robot, sim, loop, clock)
    guard = loop.c.safety
    context = guard.GetMyContextFromRoot(loop.context)
    held = guard.GetOutputPort("position_command").Eval(context)
    robot.advance_to(sim, sim.get_context().get_time() + 0.01)
    lcm.HandleSubscriptions(0)
    loop.simulator.AdvanceTo(loop.seen.status_utime * 1e-6)
    # stopped: the command stays at the hold position whatever the plan says
    assert np.allclose(guard.GetOutputPort("position_command").Eval(context), held)


def test_ctrl_c_holds_at_the_measured_position_and_returns_the_pushes_finished():
    clock = FakeClock()
    lcm, robot, sim, loop = setup(pushes=3, clock=clock)
    sent = []
    lcm.Subscribe("IIWA_COMMAND", lambda d: sent.append(lcmt_iiwa_command.decode(d)))
    real_poll = loop.poll

    def poll(timeout_ms=5):
        robot.advance_to(sim, sim.get_context().get_time() + 0.005)
        clock.t += 0.005
        real_poll(0)
        if loop.c.sequencer.status(loop._sub(loop.c.sequencer))[3] >= 2:  # the second push has begun
            raise KeyboardInterrupt

    loop.poll = poll
    loop.safety = HardwareSafety(hold_time=0.0)
    result = loop.run(progress=False)
    lcm.HandleSubscriptions(0)
    assert result["partial"] is True and len(result["steps"]) == 1
    # the last command out is the hold, at the position last measured
    np.testing.assert_allclose(sent[-1].joint_position, loop.seen.status_position)


def test_a_calibration_for_another_image_size_stops_the_run_naming_both_sizes():
    import dataclasses

    clock = FakeClock()
    lcm, robot, sim, loop = setup(clock=clock)
    calibration = dataclasses.replace(loop.c.calibration, image_size=(1280, 960))
    loop = HardwareLoop(build_hardware_controller(loop.c.scenario, calibration, lcm), lcm, clock=clock)
    with pytest.raises(
        HardwareFault, match="rejected, the last being a 640x480 camera image; the calibration is for 1280x960"
    ):
        for _ in range(1000):
            step(robot, sim, loop, clock)
