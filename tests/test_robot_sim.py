"""The simulated robot over memq:// (one process, one DrakeLcm): what it publishes, and
that a command moves the arm and a malformed one does not."""

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image_array, lcmt_scope
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from pile_drake.hardware.messages import check_image_array, decode_color_image
from pile_drake.hardware.robot_sim import build_robot_sim, robot_sim_scenario


@pytest.fixture(scope="module")
def robot():
    lcm = DrakeLcm("memq://")
    sim = build_robot_sim(robot_sim_scenario(seed=3, carrots=40), lcm)
    got = {"status": [], "camera": [], "truth": []}
    lcm.Subscribe("IIWA_STATUS", lambda d: got["status"].append(lcmt_iiwa_status.decode(d)))
    lcm.Subscribe("PILE_CAMERA", lambda d: got["camera"].append(lcmt_image_array.decode(d)))
    lcm.Subscribe("PILE_TRUTH", lambda d: got["truth"].append(lcmt_scope.decode(d)))
    simulator = Simulator(sim.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(1.0)
    lcm.HandleSubscriptions(0)
    return lcm, sim, simulator, got


def command(q):
    msg = lcmt_iiwa_command()
    msg.num_joints, msg.joint_position, msg.num_torques, msg.joint_torque = len(q), list(q), 0, []
    return msg


def test_status_at_the_drivers_200_hz_camera_images_and_true_poses_go_out(robot):
    lcm, sim, simulator, got = robot
    assert 199 <= len(got["status"]) <= 202  # 1 s of simulated time
    assert np.allclose(got["status"][-1].joint_position_measured, sim.q_home, atol=2e-3)  # holds home
    assert len(got["camera"]) == 3  # every 0.5 s from t = 0
    assert check_image_array(got["camera"][-1], 640, 480) is None
    rgb = decode_color_image(got["camera"][-1])
    orange = (rgb[..., 0] > 150) & (rgb[..., 1] < 150) & (rgb[..., 2] < 90)
    assert orange.sum() > 500  # the carrots are in view
    truth = np.asarray(got["truth"][-1].value).reshape(-1, 3)
    poses = sim.pile.GetOutputPort("carrot_poses").Eval(sim.pile.GetMyContextFromRoot(simulator.get_context()))
    np.testing.assert_allclose(truth, poses.reshape(-1, 3))


def test_a_command_moves_the_arm_and_a_malformed_one_is_rejected(robot):
    lcm, sim, simulator, got = robot
    context = simulator.get_mutable_context()
    gate_context = sim.command_gate.GetMyContextFromRoot(context)
    t = context.get_time()
    lcm.Publish("IIWA_COMMAND", command([0.0, 1.0, 2.0]).encode())  # 3 joints: rejected, no crash
    simulator.AdvanceTo(t + 0.05)
    assert sim.command_gate.rejected(gate_context) == 1 and sim.command_gate.passed(gate_context) == 0
    target = np.array(sim.q_home)
    target[0] += 0.05
    lcm.Publish("IIWA_COMMAND", command(target).encode())
    simulator.AdvanceTo(t + 1.0)
    got["status"].clear()
    lcm.HandleSubscriptions(0)
    assert sim.command_gate.passed(gate_context) == 1
    q = np.asarray(got["status"][-1].joint_position_measured)
    assert abs(q[0] - target[0]) < 5e-3 and np.allclose(q[1:], target[1:], atol=5e-3)
