import numpy as np
import pytest

from pile_drake.pile import chipmunk_space
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.pile.shapes import CarrotShapes, polygon_area, polygon_centroid
from pile_drake.pile.state import PusherPose


def test_same_seed_same_pile_and_other_seed_differs():
    a = PilePhysics.random(PileParams(count=30), 3)
    b = PilePhysics.random(PileParams(count=30), 3)
    c = PilePhysics.random(PileParams(count=30), 4)
    assert np.array_equal(a[1], b[1])
    assert all(np.array_equal(u, v) for u, v in zip(a[0].shapes.vertices, b[0].shapes.vertices))
    assert not np.array_equal(a[1], c[1])


def test_carrots_are_convex_hulls_in_the_circle():
    params = PileParams(count=50, carrot_radius=0.012)
    shapes = CarrotShapes.random(params, np.random.default_rng(0))
    for v in shapes.vertices:
        # vertices on the circle about the hull's sampling centre: diameter <= 2 r
        assert np.max(np.linalg.norm(v[:, None] - v[None], axis=-1)) <= 2 * 0.012 + 1e-12
        area = polygon_area(v)
        assert area >= np.pi * 0.012**2 / 3
        # convex and counter-clockwise: every turn is a left turn
        d = np.roll(v, -1, 0) - v
        assert np.all(d[:, 0] * np.roll(d, -1, 0)[:, 1] - d[:, 1] * np.roll(d, -1, 0)[:, 0] > 0)
        assert np.allclose(polygon_centroid(v), 0, atol=1e-12)  # body origin at the centroid


@pytest.mark.parametrize("count", [20, 300])
def test_spawn_and_settle_gives_a_pile_at_rest_on_the_board(count):
    physics, state = PilePhysics.random(PileParams(count=count), 1)
    assert physics.at_rest(state)
    assert physics.off_board_count(state) == 0
    xy = physics.carrot_poses(state)[:, :2]
    dists = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(count)
    assert dists.min() > 0.5 * physics.params.carrot_radius  # settling separated overlaps


def test_fast_space_matches_pymunk_reference_bitwise(small_pile, monkeypatch):
    physics, state = small_pile
    action = [-0.15, 0.0, 0.0, 0.2]
    fast = simulate_cycle(physics, state, action, PushCycle())
    monkeypatch.setattr(physics, "step_space", chipmunk_space.step_space_reference)
    reference = simulate_cycle(physics, state, action, PushCycle())
    assert np.array_equal(fast, reference)
    assert not np.array_equal(fast, state)


def test_step_is_pure(small_pile):
    physics, state = small_pile
    bar = PusherPose(-0.1, 0.0, 0.0, 0.0)
    first = physics.step(state, bar)
    physics.step(first, PusherPose(-0.095, 0.0, 0.0, 0.0))  # unrelated work in between
    assert np.array_equal(physics.step(state, bar), first)


def _push_once(physics, state, action):
    return simulate_cycle(physics, state, action, PushCycle())


def test_push_moves_the_carrots_it_touches_and_not_the_others(pile100):
    physics, state = pile100
    action = np.array([-0.2, -0.05, 0.0, 0.2])
    after = _push_once(physics, state, action)
    before_xy = physics.carrot_poses(state)[:, :2]
    moved = np.linalg.norm(physics.carrot_poses(after)[:, :2] - before_xy, axis=1)
    along = before_xy[:, 0] - action[0]
    across = np.abs(before_xy[:, 1] - action[1])
    in_rect = (along > 0.01) & (along < 0.2 - 0.02) & (across < 0.03)
    far = (across > 0.12) | (along < -0.08)
    assert in_rect.sum() >= 3 and far.sum() >= 20
    assert np.all(moved[in_rect] > 0.005)
    assert np.all(moved[far] == 0.0)  # at rest and never reached: bitwise unchanged


def test_pieces_do_not_pass_through_the_bar(pile100):
    physics, state = pile100
    action = np.array([-0.22, 0.05, 0.0, 0.2])
    after = _push_once(physics, state, action)
    before_xy = physics.carrot_poses(state)[:, :2]
    after_xy = physics.carrot_poses(after)[:, :2]
    end_x = action[0] + 0.2
    ahead = (
        (before_xy[:, 0] > action[0] + 0.01) & (before_xy[:, 0] < end_x) & (np.abs(before_xy[:, 1] - action[1]) < 0.025)
    )
    assert ahead.sum() >= 2
    # every piece swept by the bar centre line ends ahead of the bar's final position
    # or slid off sideways; none is left behind it
    behind = after_xy[ahead, 0] < end_x - 0.005
    slid = np.abs(after_xy[ahead, 1] - action[1]) > 0.035
    assert np.all(~behind | slid)


def test_pieces_do_not_pass_through_the_walls():
    physics, state = PilePhysics.random(PileParams(count=200), 2)
    for action in (
        [0.0, 0.0, 0.0, 0.2],
        [0.1, 0.1, np.pi / 4, 0.2],
        [0.0, -0.1, -np.pi / 2, 0.2],
        [0.24, 0.0, 0.0, 0.2],
    ):
        state = _push_once(physics, state, action)
        xy = physics.carrot_poses(state)[:, :2]
        assert np.all(np.abs(xy) < physics.params.board.half), action
    assert physics.off_board_count(state) == 0


def test_pieces_stop_soon_after_the_bar_stops(pile100):
    physics, state = pile100
    cycle = PushCycle()
    action = [-0.15, 0.0, 0.0, 0.2]
    _, states = simulate_cycle(physics, state, action, cycle, record=True)
    taus = cycle.update_taus(physics.params.time_step)
    bar_stops = cycle.push_start + 0.2 / cycle.speed
    resting = [physics.at_rest(s) for s in states]
    assert not all(resting)
    first_rest_after = next(t for t, r in zip(taus, resting) if t > bar_stops and r)
    assert first_rest_after - bar_stops < 0.5
    assert resting[-1]


def test_bad_inputs(small_pile):
    physics, state = small_pile
    with pytest.raises(ValueError, match="finite"):
        physics.step(state, PusherPose(np.nan, 0, 0, 0))
    with pytest.raises(ValueError, match="entries for 40 carrots"):
        physics.step(state[:-1], PusherPose(0, 0, 0, 0))
    with pytest.raises(ValueError, match="count"):
        PileParams(count=0)
    with pytest.raises(ValueError, match="damping"):
        PileParams(damping=0.0)
