"""SafetyLayer and ToolWorkspace: single commands and whole push trajectories of the real
arm model against the joint limits and the tool's box over the board."""

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from pile_drake.arm.scene import board_pose
from pile_drake.arm.station import make_push_planner
from pile_drake.hardware.config import HardwareSafety
from pile_drake.hardware.controller import safety_layer
from pile_drake.hardware.robot_sim import robot_sim_scenario
from pile_drake.pile.state import PusherPose


@pytest.fixture(scope="module")
def arm():
    scenario = robot_sim_scenario(seed=0, carrots=20)
    planner, _ = make_push_planner(board_pose(None), scenario.push_cycle, scenario.pusher.arm, scenario.pile)
    layer = safety_layer(planner, HardwareSafety(), scenario.pile.bar_width)
    plan = planner.plan(np.array([0.0, -0.1, np.pi / 2, 0.15]), planner.q_home)
    assert plan.reachable, plan.reason
    return planner, layer, plan


def test_the_tool_points_are_the_bar_ends_in_the_board_frame(arm):
    planner, layer, plan = arm
    points = layer.workspace.tool_points(planner.q_home)
    home = np.array(planner.arm_cycle.home)
    np.testing.assert_allclose(points.mean(axis=1), home, atol=2e-3)  # the bar's centre at home
    assert np.linalg.norm(points[:, 0] - points[:, 1]) == pytest.approx(0.08, abs=1e-9)


def test_home_and_a_planned_push_pass_and_the_push_reaches_the_board(arm):
    planner, layer, plan = arm
    assert layer.check_command(planner.q_home) is None
    traj = plan.trajectory
    assert layer.check_trajectory(plan.q, traj.end_time(), planner.q_home) is None
    lowest = min(layer.workspace.tool_points(plan.q(t))[2].min() for t in np.linspace(0, traj.end_time(), 200))
    assert lowest < 0.03  # the bar comes down to the carrots, inside the box


def test_a_posture_that_drives_the_tool_into_the_board_is_refused(arm):
    planner, layer, plan = arm
    tau = planner.cycle.push_start + 0.2  # in contact
    q = plan.q(tau)
    pose = planner.pose(plan.action, plan.heading, tau)
    lowered = planner.solve_ik(PusherPose(pose.x, pose.y, pose.theta, -0.03), q)
    assert lowered is not None
    reason = layer.check_command(lowered)
    assert reason is not None and "below the workspace's z = -0.010 m" in reason, reason


def test_a_trajectory_played_too_fast_or_starting_elsewhere_is_refused(arm):
    planner, layer, plan = arm
    traj = plan.trajectory
    fast = lambda tau: plan.q(3.0 * tau)  # noqa: E731 - the same path in a third of the time
    reason = layer.check_trajectory(fast, traj.end_time() / 3.0, planner.q_home)
    assert reason is not None and ("steps" in reason or "accelerates" in reason), reason
    elsewhere = planner.q_home + 0.02
    reason = layer.check_trajectory(plan.q, traj.end_time(), elsewhere)
    assert reason is not None and reason.startswith("at 0.000 s"), reason


def test_a_step_to_rest_from_full_speed_fails_the_acceleration_bound(arm):
    planner, layer, plan = arm
    q0 = planner.q_home
    step = 0.9 * layer.limits.step_bound
    moving = PiecewisePolynomial.FirstOrderHold([0.0, 0.05, 0.1], np.column_stack([q0, q0 + 10 * step, q0 + 10 * step]))
    reason = layer.check_trajectory(lambda t: moving.value(t).ravel(), 0.1, q0)
    assert reason is not None and "accelerates" in reason, reason
