"""The multibody pile (pile_drake.multibody.physics): Drake's free bodies behind the
PilePhysics interface."""

import dataclasses

import numpy as np
import pytest

from pile_drake.multibody.bodies import extruded_prism, foot_points
from pile_drake.multibody.config import MultibodyPileConfig
from pile_drake.multibody.layout import PIECE_Q, MultibodyPileLayout
from pile_drake.multibody.physics import MultibodyPilePhysics
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.pile.shapes import CarrotShapes
from pile_drake.pile.state import PusherPose
from pile_drake.util.faults import PileFault

PARAMS = PileParams(count=30)


@pytest.fixture(scope="module")
def pile():
    return MultibodyPilePhysics.random(PARAMS, 4)


def test_layout_reads_planar_poses_off_quaternions():
    layout = MultibodyPileLayout(2)
    state = np.zeros(layout.size)
    pieces = layout.pieces(state)
    for i, yaw in enumerate((0.3, -2.5)):
        pieces[i, :4] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        pieces[i, 4:7] = [0.1 * i, -0.05, 0.005]
    poses = layout.carrot_poses(state)
    assert np.allclose(poses, [[0.0, -0.05, 0.3], [0.1, -0.05, -2.5]])
    with pytest.raises(ValueError, match="must have"):
        layout.pieces(np.zeros(5))


def test_same_seed_same_pile_as_pymunk(pile):
    physics, state = pile
    pymunk_physics, pymunk_state = PilePhysics.random(PARAMS, 4)
    assert all(np.array_equal(a, b) for a, b in zip(physics.shapes.vertices, pymunk_physics.shapes.vertices))
    moved = np.linalg.norm(
        physics.carrot_poses(state)[:, :2] - pymunk_physics.layout.carrot_poses(pymunk_state)[:, :2], axis=1
    )
    assert moved.max() < 2e-3  # settling again in Drake barely moves the pymunk pile
    assert physics.at_rest(state) and physics.layers(state) == 1
    z = physics.layout.heights(state)
    assert np.all(np.abs(z - (0.5 * physics.config.height + physics.config.foot_drop)) < 1e-3)


def test_feet_stand_under_the_prism():
    verts = PilePhysics.random(PileParams(count=1), 0)[0].shapes.vertices[0]
    feet = foot_points(verts, 8, 0.001)
    assert feet.shape == (8, 2)
    assert np.all(np.linalg.norm(feet, axis=1) < np.linalg.norm(verts, axis=1).max())
    prism = extruded_prism(verts, 0.01)
    assert prism.shape == (3, 2 * len(verts)) and np.allclose(sorted(set(prism[2])), [-0.005, 0.005])


def test_step_is_a_pure_function(pile):
    physics, state = pile
    pusher = PusherPose(-0.2, 0.0, 0.0, 0.0)
    moving = state.copy()
    physics.layout.pieces(moving)[:, 10] = 0.01
    a = physics.step(moving, pusher)
    physics.step(state, PusherPose(0.1, 0.1, 1.0, 0.0))  # something else in between
    b = physics.step(moving, pusher)
    assert np.array_equal(a, b)


def test_a_push_moves_the_pieces_it_touches_and_not_the_others(pile):
    physics, state = pile
    poses = physics.carrot_poses(state)
    target = poses[np.argmin(np.abs(poses[:, 1]) + np.abs(poses[:, 0]))]
    action = np.array([target[0] - 0.06, target[1], 0.0, 0.12])
    after = simulate_cycle(physics, state, action, PushCycle())
    moved = np.linalg.norm(physics.carrot_poses(after)[:, :2] - poses[:, :2], axis=1) > 1e-3
    assert moved.any()
    # nothing moves that was far from the bar's swept rectangle (bar 80 mm wide, 120 mm push)
    dx, dy = poses[:, 0] - action[0], poses[:, 1] - action[1]
    far = (dx < -0.05) | (dx > 0.12 + 0.08) | (np.abs(dy) > 0.04 + 0.06)
    assert not np.any(moved & far)
    # the bar pushed the touched pieces along +x
    assert np.all(physics.carrot_poses(after)[moved, 0] > poses[moved, 0] - 2e-3)
    # it came to rest: velocities zeroed once the fastest piece was under rest_speed
    assert physics.at_rest(after)


def test_a_bar_driven_hard_into_a_wall_of_pieces_keeps_every_piece_on_the_board():
    params = PileParams(count=30)
    physics = MultibodyPilePhysics(params, PilePhysics.random(params, 3)[0].shapes)
    rng = np.random.default_rng(0)
    pymunk_physics = PilePhysics(params, physics.shapes)
    state = physics.settle(
        physics.from_planar_state(pymunk_physics.settle(pymunk_physics.spawn(rng, center=(0.2, 0.0), half_size=0.04)))
    )
    state = simulate_cycle(physics, state, np.array([0.05, 0.0, 0.0, 0.2]), PushCycle(speed=1.0))
    poses = physics.carrot_poses(state)
    assert physics.off_board_count(state) == 0
    assert np.abs(poses[:, :2]).max() < params.board.half
    assert physics.layers(state) <= 2
    physics.check(state)  # no fault


def test_resting_pile_does_not_creep():
    config = MultibodyPileConfig(rest_speed=0.0, rest_angular_speed=0.0)  # never frozen: the physics alone
    physics, state = MultibodyPilePhysics.random(PileParams(count=20), 1, config)
    start = physics.layout.pieces(state)[:, 4:7].copy()
    for _ in range(40):  # 2 s
        state = physics.step(state, physics.layout.pusher(state))
    creep = np.linalg.norm(physics.layout.pieces(state)[:, 4:7] - start, axis=1).max()
    assert creep < 0.5e-3


def test_a_piece_pressed_into_its_neighbour_is_pushed_out_within_a_fifth_of_a_second():
    # two 10 mm squares side by side, pressed 0.9 mm into each other (a push leaves such
    # pairs): SAP's contact damping (relaxation_time) sets how fast they part, and a
    # pressed piece may not be frozen, so it must part before the image is taken
    square = 0.005 * np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    shapes = CarrotShapes((square, square), np.full(2, 1e-4))

    def deepest_after(relaxation_time, updates=4):
        # the board as quick as the pieces: its own, longer relaxation time lets feet the
        # parting pieces rock onto sink in, and this measures the pieces' pair alone
        config = MultibodyPileConfig(
            relaxation_time=relaxation_time,
            board_relaxation_time=relaxation_time,
            rest_speed=0.0,
            rest_angular_speed=0.0,
        )
        physics = MultibodyPilePhysics(PileParams(count=2), shapes, config)
        half = 0.005 * (1.0 - config.inset / np.linalg.norm(square[0]))  # the collision prism's
        state = np.zeros(physics.layout.size)
        state[:4] = physics.layout.bar(state)[:4] = physics.home_pusher().as_array()
        pieces = physics.layout.pieces(state)
        pieces[:, 0] = 1.0
        pieces[:, 4] = [-(half - 0.00045), half - 0.00045]
        pieces[:, 6] = 0.5 * config.height + config.foot_drop
        pieces[:, PIECE_Q + 3] = 1e-3  # moving, so that the update is simulated
        for _ in range(updates):
            state = physics.step(state, physics.home_pusher())
        return physics.penetrations().max()

    assert deepest_after(MultibodyPileConfig().relaxation_time) < 0.03e-3
    assert deepest_after(0.1) > 0.1e-3  # Drake's default relaxation time: still pressed in


def test_escaped_or_non_finite_pieces_raise_a_pile_fault(pile):
    physics, state = pile
    for row, value, what in ((6, -0.05, "under the board"), (4, 0.4, "beyond the rim"), (5, np.nan, "non-finite")):
        bad = state.copy()
        physics.layout.pieces(bad)[3, row] = value
        with pytest.raises(PileFault, match=f"carrot 3 .*{what}"):
            physics.check(bad)


def test_sleeping_pieces_keep_their_state(pile):
    physics, state = pile
    xy = physics.carrot_poses(state)[:, :2]
    spots = np.stack(np.meshgrid(np.linspace(-0.22, 0.22, 12), np.linspace(-0.22, 0.22, 12)), -1).reshape(-1, 2)
    spot = spots[np.argmax([np.linalg.norm(xy - p, axis=1).min() for p in spots])]
    pusher = PusherPose(spot[0], spot[1], 0.0, 0.0)  # lowered where it is farthest from every piece
    assert np.linalg.norm(xy - spot, axis=1).min() > 0.08
    state = state.copy()
    state[:4] = pusher.as_array()  # and it was there already: its path is that point
    awake = physics.awake(state, pusher)
    assert not awake.any()
    moving = state.copy()
    physics.layout.pieces(moving)[0, PIECE_Q + 3] = 0.01  # one piece spinning: it and its neighbours wake
    awake = physics.awake(moving, pusher)
    assert awake[0] and awake.sum() < physics.params.count
    after = physics.step(moving, pusher)
    asleep = ~awake
    assert np.array_equal(physics.layout.pieces(after)[asleep], physics.layout.pieces(moving)[asleep])


def test_config_is_validated():
    with pytest.raises(ValueError, match="contact_approximation"):
        MultibodyPileConfig(contact_approximation="tamsi")
    with pytest.raises(ValueError, match="ceiling_height"):
        MultibodyPileConfig(ceiling_height=0.015)
    with pytest.raises(ValueError, match="foot_drop"):
        MultibodyPileConfig(foot_drop=0.002)
    assert dataclasses.replace(MultibodyPileConfig(), ceiling_height=0.0).ceiling_height == 0.0


def test_the_board_can_be_left_to_the_feet_alone():
    physics, state = MultibodyPilePhysics.random(PileParams(count=10), 2, MultibodyPileConfig(prism_on_board=False))
    z = physics.layout.heights(state)
    assert physics.at_rest(state) and np.all(np.abs(z - 0.5 * physics.config.height - physics.config.foot_drop) < 1e-3)


@pytest.mark.parametrize("each", [True, False])
def test_a_slow_piece_rests_while_another_still_moves_only_when_each_piece_rests(each):
    physics, state = MultibodyPilePhysics.random(PARAMS, 4, MultibodyPileConfig(rest_each_piece=each))
    xy = physics.carrot_poses(state)[:, :2]
    fast = 0
    slow = int(np.argmax(np.linalg.norm(xy - xy[fast], axis=1)))  # the piece farthest from it
    state = state.copy()
    physics.layout.pieces(state)[fast, PIECE_Q + 3] = 0.4  # sliding at 0.4 m/s: friction stops it in ~0.1 s
    physics.layout.pieces(state)[slow, PIECE_Q + 3] = 0.2 * physics.config.rest_speed
    after = physics.step(state, physics.layout.pusher(state))  # the bar raised: nothing else acts
    speed, _ = physics.layout.speeds(after)
    assert speed[fast] > physics.config.rest_speed
    assert (speed[slow] == 0.0) == each


def test_the_bar_reaches_the_board_as_the_push_starts():
    # lowered onto an empty spot of the board, the bar follows the commanded descent,
    # though it enters the simulated updates only when low (before, the pile is at rest)
    physics, state = MultibodyPilePhysics.random(PileParams(count=3), 0)
    cycle = PushCycle()
    _, states = simulate_cycle(physics, state, np.array([0.2, 0.2, 0.0, 0.05]), cycle, record=True)
    taus = cycle.update_taus(physics.params.time_step)  # each state reaches the command of its tau
    heights = np.array([physics.bar_pose(s).z for s in states])
    start = np.flatnonzero(np.isclose(taus, cycle.push_start))[0]
    assert abs(heights[start]) < 1e-3 and np.abs(heights[start : start + 4]).max() < 5e-3


def test_a_bar_set_down_onto_pieces_does_not_throw_them():
    physics, state = MultibodyPilePhysics.random(PileParams(count=30), 2)
    poses, rest = physics.carrot_poses(state), physics.layout.heights(state).max()
    rng = np.random.default_rng(1)
    cycle = PushCycle()
    for i in rng.choice(len(poses), 12, replace=False):  # the bar's middle or ends onto a piece
        heading, along = rng.uniform(-np.pi, np.pi), rng.uniform(-0.035, 0.035)
        x, y = poses[i, :2] + along * np.array([-np.sin(heading), np.cos(heading)])
        _, states = simulate_cycle(physics, state, np.array([x, y, heading, 0.05]), cycle, record=True)
        # the bar pushes at 0.1 m/s; a piece pinched under it and shot out is far faster
        assert max(physics.layout.speeds(s)[0].max() for s in states) < 0.4  # m/s
        assert max(physics.layout.heights(s).max() for s in states) - rest < physics.config.height
