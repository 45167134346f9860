import numpy as np
import pytest

from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle
from pile_drake.pile.state import PusherPose

PARAMS = PileParams(count=5)
HOME = PusherPose(0.0, -0.25, np.pi / 2, 0.1)


def test_phases_of_one_cycle():
    cycle = PushCycle()
    action = [-0.1, 0.05, 0.0, 0.12]

    def pose(tau):
        return cycle.pose(action, HOME, tau, PARAMS)

    assert pose(-0.01) == HOME
    # approach: raised all the way, ends above the start
    for tau in np.linspace(0, cycle.approach_time - 1e-6, 7):
        assert pose(tau).z == cycle.raised_height
    assert np.isclose(pose(cycle.approach_time - 1e-9).x, -0.1, atol=1e-6)
    # lowering, then the push at constant speed on the board
    mid_lower = pose(cycle.approach_time + cycle.lower_time / 2)
    assert 0 < mid_lower.z < cycle.raised_height and (mid_lower.x, mid_lower.y) == (-0.1, 0.05)
    t0 = cycle.push_start
    p1, p2 = pose(t0 + 0.2), pose(t0 + 0.4)
    assert p1.z == 0.0 and p2.z == 0.0
    assert np.isclose(p2.x - p1.x, 0.2 * cycle.speed) and np.isclose(p1.y, 0.05)
    # lift at the end of the push, then park raised beyond the near rim
    lifted = t0 + 0.12 / cycle.speed + cycle.lift_time
    end = pose(lifted - 1e-9)
    assert np.isclose(end.x, 0.02) and np.isclose(end.z, cycle.raised_height)
    assert (end.x, end.y) == (cycle.end_pose(action, PARAMS).x, cycle.end_pose(action, PARAMS).y)
    halfway = pose(lifted + cycle.park_time / 2)
    assert halfway.z == cycle.raised_height and np.isclose(halfway.y, (0.05 - 0.45) / 2)
    parked = pose(lifted + cycle.park_time + 0.1)
    assert (parked.x, parked.y, parked.z) == (0.0, -0.45, cycle.raised_height)
    # parking off, the bar holds over the end of the push
    held = PushCycle(park_time=0.0).pose(action, HOME, lifted + 0.5, PARAMS)
    assert held == cycle.end_pose(action, PARAMS)


def test_push_toward_the_rim_is_cut_short():
    cycle = PushCycle()
    end = cycle.end_pose([0.2, 0.0, 0.0, 0.2], PARAMS)
    assert np.isclose(end.x, 0.25 - cycle.rim_margin)


def test_update_times_and_fit_checks():
    cycle = PushCycle()
    taus = cycle.update_taus(0.05)
    assert len(taus) == 80 and np.isclose(taus[0], -cycle.latch_delay)
    cycle.check_fits(0.2)
    with pytest.raises(ValueError, match="push period of at least"):
        cycle.check_fits(0.4)
    with pytest.raises(ValueError, match="whole number"):
        PushCycle(period=4.01).update_taus(0.05)
    with pytest.raises(ValueError, match="speed"):
        PushCycle(speed=0.0)
    with pytest.raises(ValueError, match="park_time"):
        PushCycle(park_time=0.6, min_settle_time=0.5)


def test_cycle_times_on_the_update_grid_are_those_of_the_drake_free_loop():
    cycle = PushCycle()
    h = 0.05
    taus = cycle.update_taus(h)
    t_latch = 40.0 + cycle.latch_delay  # a diagram's clock, ten periods in
    for i in (0, 1, 2, 3, 17, 79):
        since = (40.0 + i * h) - t_latch  # rounds differently from i * h - latch_delay
        assert cycle.tau_at(since, h) == taus[i]
    assert any((40.0 + i * h) - t_latch != taus[i] for i in range(80))  # the subtraction really differs
    assert cycle.tau_at(0.123, h) == 0.123  # off the grid (e.g. a Meshcat publish): the clock's value
