"""The iiwa scene, the push planner, the arm station and the arm closed loop."""

import logging

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from pile_drake.arm.config import ArmPushCycle, arm_push_cycle
from pile_drake.arm.push_planner import ArmPushPlanner
from pile_drake.arm.scene import load_arm_scene, make_arm_control_plant
from pile_drake.diagrams import build_closed_loop
from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.params import PileParams
from pile_drake.scenario import ClosedLoopScenario, Iiwa, MultibodyPile, arm_scenario

REFERENCE_LIMITS = [2.96706, 2.09440, 2.96706, 2.09440, 2.96706, 2.09440, 3.05433]
REFERENCE_SPEEDS = [1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619]


@pytest.fixture(scope="module")
def planner():
    scene = load_arm_scene(MultibodyPlant(0.0))
    plant, _ = make_arm_control_plant()
    return ArmPushPlanner(
        plant, plant.GetFrameByName("pusher"), scene.X_WB, arm_push_cycle(), ArmPushCycle(), PileParams()
    )


def test_scene_has_the_reference_kinematics_and_places_the_board():
    plant = MultibodyPlant(0.0)
    scene = load_arm_scene(plant)
    assert plant.num_positions(scene.arm) == 7 and plant.num_actuators() == 7
    np.testing.assert_allclose(plant.GetPositionUpperLimits(), REFERENCE_LIMITS)
    np.testing.assert_allclose(plant.GetVelocityUpperLimits(), REFERENCE_SPEEDS)
    ctx = plant.CreateDefaultContext()
    # Straight up at q = 0: the link offsets add up (0.36 shoulder + 0.42 + 0.40 + 0.126
    # to the flange), then the 0.15 m tool; the pusher frame P points down the tool.
    X_WP = scene.pusher_frame.CalcPoseInWorld(ctx)
    np.testing.assert_allclose(X_WP.translation(), [0, 0, 0.36 + 0.42 + 0.40 + 0.126 + 0.15], atol=1e-6)
    np.testing.assert_allclose(X_WP.rotation().col(2), [0, 0, -1], atol=1e-9)
    # the board lies flat in front of the arm, y away from it
    np.testing.assert_allclose(scene.X_WB.rotation().matrix(), np.eye(3), atol=1e-12)
    assert scene.X_WB.translation()[1] > 0.3
    total = sum(plant.GetBodyByName(f"iiwa_link_{i}").default_mass() for i in range(8))
    assert total == pytest.approx(5.0 + 5.76 + 6.35 + 3.5 * 3 + 1.8 + 1.2)


def test_planned_pushes_keep_the_bar_flat_on_the_path_within_limits(planner):
    grid = ActionGridSpec().build(PileParams().board)
    rng = np.random.default_rng(3)
    plant = planner.plant
    ctx = plant.CreateDefaultContext()
    reachable = 0
    for action in grid[rng.choice(len(grid), 6, replace=False)]:
        plan = planner.plan(action, planner.q_home)
        if not plan.reachable:
            continue
        reachable += 1
        assert planner.max_speed_ratio(plan.trajectory) <= 1.0
        for tau in np.linspace(planner.cycle.approach_time, planner.lift_end(action), 25):
            q = plan.q(tau)
            assert np.all(q <= planner.q_upper + 1e-9) and np.all(q >= planner.q_lower - 1e-9)
            plant.SetPositions(ctx, q)
            X_WP = planner.P.CalcPoseInWorld(ctx)
            X_cmd = planner.X_WP(planner.pose(action, plan.heading, tau))
            assert np.linalg.norm(X_WP.translation() - X_cmd.translation()) < 2e-3
            # bar flat: its axis (P y) level and along the commanded bar
            assert abs(X_WP.rotation().col(1) @ X_cmd.rotation().col(1)) > 0.999
            assert abs(X_WP.rotation().col(1)[2]) < 1e-2
        # it ends at home, at rest
        np.testing.assert_allclose(plan.q(plan.trajectory.end_time()), planner.q_home, atol=1e-9)
        np.testing.assert_allclose(plan.v(plan.trajectory.end_time() - 1e-6), 0, atol=1e-3)
    assert reachable >= 5


def test_unreachable_push_is_reported_not_silently_skipped(planner):
    action = np.array([0.0, 0.0, 0.0, 0.2])
    board = planner.X_WB
    try:
        planner.X_WB = RigidTransform([0.0, 1.9, 0.45])  # the board 1.5 m further away
        plan = planner.plan(action, planner.q_home)
    finally:
        planner.X_WB = board
    assert not plan.reachable and "no IK solution" in plan.reason
    np.testing.assert_allclose(plan.q(2.0), planner.q_home)
    assert planner.plan(action, planner.q_home).reachable


def test_arm_config_is_validated():
    with pytest.raises(ValueError, match="home"):
        ArmPushCycle(home=[0.0, 0.0]).validate()
    with pytest.raises(ValueError, match="max_pitch"):
        ArmPushCycle(max_pitch=2.0).validate()
    with pytest.raises(ValueError, match="push period of at least"):
        arm_scenario().replace(pusher=Iiwa(push_cycle=ClosedLoopScenario().push_cycle))
    with pytest.raises(ValueError, match="board model is 0.5 m"):
        build_closed_loop(
            arm_scenario(ClosedLoopScenario(model="identity"), camera="raster").replace(pile=PileParams(board_side=0.6))
        )


def test_arm_closed_loop_pushes_the_pile_tracks_the_path_and_sees_it_through_the_camera():
    sc = arm_scenario(ClosedLoopScenario(model="linear", pushes=2, seed=1))
    run = run_closed_loop(sc, progress=False)
    r = run.result
    arm = r["arm_tracking"]
    assert arm["pushes"] == 2 and arm["unreachable_pushes"] == 0 and arm["contact_samples"] > 100
    assert arm["max_contact_tracking_error_m"] < 0.005
    assert arm["max_joint_speed_over_limit"] < 1.0 and arm["max_joint_position_over_limit"] < 1.0
    assert all(s["push_reachable"] for s in r["steps"])
    assert r["camera_vs_raster_mean_abs"] < 0.05
    # the arm's pushes move the pile: V_true changes
    assert r["final"]["V_true"] != pytest.approx(r["initial"]["V_true"], abs=1e-4)


def test_arm_loop_context_clones_the_pile_and_the_arm():
    sc = arm_scenario(ClosedLoopScenario(model="linear", pushes=1, seed=2), camera="raster")
    loop = build_closed_loop(sc)
    sim = Simulator(loop.diagram)
    sim.Initialize()
    sim.AdvanceTo(2.5)  # mid-push
    clone = sim.get_context().Clone()
    plant = loop.arm.plant
    q_mid = plant.GetPositions(plant.GetMyContextFromRoot(clone)).copy()
    sim.AdvanceTo(3.5)
    a = loop.diagram.GetOutputPort("carrot_poses").Eval(sim.get_context()).copy()
    qa = plant.GetPositions(plant.GetMyContextFromRoot(sim.get_context())).copy()
    sim2 = Simulator(loop.diagram, clone)
    sim2.Initialize()
    sim2.AdvanceTo(3.5)
    b = loop.diagram.GetOutputPort("carrot_poses").Eval(sim2.get_context())
    qb = plant.GetPositions(plant.GetMyContextFromRoot(sim2.get_context()))
    np.testing.assert_allclose(a, b, atol=1e-9)
    np.testing.assert_allclose(qa, qb, atol=1e-9)
    # and the arm moved between the clone and the end
    assert np.abs(qa - q_mid).max() > 1e-2


def test_unreachable_push_in_the_loop_is_logged_and_counted(caplog):
    sc = arm_scenario(ClosedLoopScenario(model="identity", pushes=1, seed=0), camera="raster")
    loop = build_closed_loop(sc)
    loop.arm.executor.planner.X_WB = RigidTransform([0.0, 1.9, 0.45])  # the board out of reach
    sim = Simulator(loop.diagram)
    sim.Initialize()
    with caplog.at_level(logging.WARNING, logger="pile_drake.arm"):
        sim.AdvanceTo(sc.push_cycle.period - 0.01)
    ctx = sim.get_context()
    status = loop.diagram.GetOutputPort("push_status").Eval(ctx)
    assert status.tolist() == [1.0, 1.0, 0.0]
    assert "cannot reach" in caplog.text
    # the controller will not choose that push again
    executor_ctx = loop.arm.executor.GetMyContextFromRoot(ctx)
    allowed = loop.arm.executor.GetOutputPort("allowed_actions").Eval(executor_ctx)
    chosen = loop.controller.GetOutputPort("action").Eval(loop.controller.GetMyContextFromRoot(ctx))
    banned = np.flatnonzero(allowed == 0)
    assert len(banned) == 1 and np.allclose(loop.actions[banned[0]], chosen)
    sim.AdvanceTo(sc.push_cycle.period + 0.01)
    assert not np.allclose(
        loop.controller.GetOutputPort("action").Eval(loop.controller.GetMyContextFromRoot(ctx)), loop.actions[banned[0]]
    )


def test_the_example_arm_scenario_yaml_loads():
    from pathlib import Path

    from pile_drake.scenario import load_scenario

    sc = load_scenario(Path(__file__).resolve().parents[1] / "examples" / "arm_oblique.yaml")
    assert isinstance(sc.pusher, Iiwa) and sc.camera.kind == "rendered" and sc.push_cycle.period == 6.0
    assert sc.camera.eye == [0.75, 0.1, 0.65]
    with pytest.raises(ValueError, match="camera must be one of"):
        sc.replace(camera="lidar")


def test_with_the_multibody_pile_the_tools_own_geometry_pushes_the_pieces():
    sc = arm_scenario(
        ClosedLoopScenario(seed=3, pushes=1, plant=MultibodyPile(), pile=PileParams(count=20)), camera="raster"
    )
    loop = build_closed_loop(sc)
    # the tool's bar has collision geometry in the arm's plant; no PilePlant is fed its pose
    tool = loop.arm.plant.GetBodyByName("pusher")
    assert loop.arm.plant.GetCollisionGeometriesForBody(tool)
    assert not loop.diagram.HasSubsystemNamed("pile_plant")
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    start = loop.diagram.GetOutputPort("carrot_poses").Eval(context).reshape(-1, 3).copy()
    assert np.allclose(start, loop.physics.carrot_poses(loop.initial_state), atol=1e-6)  # the settled pile, in B
    half = 0.5 * sc.push_cycle.period
    simulator.AdvanceTo(half)
    action = loop.diagram.GetOutputPort("action").Eval(context).copy()
    simulator.AdvanceTo(sc.push_cycle.period)
    end = loop.diagram.GetOutputPort("carrot_poses").Eval(context).reshape(-1, 3)
    moved = np.linalg.norm(end[:, :2] - start[:, :2], axis=1) > 1e-3
    assert moved.any()  # the tool touched the pile: physical contact, nothing handed over
    x, y, theta, length = action
    d, n = np.array([np.cos(theta), np.sin(theta)]), np.array([-np.sin(theta), np.cos(theta)])
    rel = start[:, :2] - [x, y]
    far = (np.abs(rel @ n) > 0.5 * sc.pile.bar_width + 0.05) | (rel @ d < -0.05) | (rel @ d > length + 0.1)
    assert not np.any(moved & far)  # only pieces near the push rectangle moved
    state = loop.plant.get_pile_state(loop.plant.GetMyContextFromRoot(context))
    assert loop.physics.off_board_count(state) == 0 and loop.physics.layers(state) <= 2
