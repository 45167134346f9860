"""JointLimits: what a command to the real arm is checked against before it is sent."""

import numpy as np
import pytest

from pile_drake.hardware.joint_limits import MAX_STEP, JointLimits

# joint 2 may step 0.5 * 2 rad/s * 10 ms = 0.01 rad per command; its step may change by
# 50 rad/s² * (10 ms)² = 0.005 rad from one command to the next
LIMITS = JointLimits(
    lower=[-1.0, -2.0],
    upper=[1.0, 2.0],
    velocity=[1.0, 2.0],
    margin=0.1,
    velocity_fraction=0.5,
    max_deviation=0.3,
    acceleration=50.0,
    period=0.01,
)


def test_a_command_inside_every_limit_passes():
    assert LIMITS.check([0.0, 0.0]) is None
    assert (
        LIMITS.check([0.89, -1.89], q_previous=[0.887, -1.89], q_before=[0.885, -1.89], q_measured=[0.8, -1.8]) is None
    )


@pytest.mark.parametrize(
    "q, words",
    [
        ([0.95, 0.0], ["joint 1", "margin"]),  # inside the limit, inside the margin
        ([0.0, -2.5], ["joint 2", "outside"]),
        ([np.nan, 0.0], ["not finite"]),
        ([0.0], ["1 joint positions", "has 2"]),
    ],
)
def test_positions_outside_the_limits_less_the_margin_are_refused(q, words):
    reason = LIMITS.check(q)
    assert reason is not None and all(w in reason for w in words), reason


def test_a_step_above_the_per_period_bound_is_refused_however_long_ago_the_last_command_was():
    np.testing.assert_allclose(LIMITS.step_bound, [0.005, 0.01])
    reason = LIMITS.check([0.0, 0.011], q_previous=[0.0, 0.0])
    assert reason is not None and "joint 2" in reason and "0.0110 rad" in reason, reason
    assert LIMITS.check([0.0, 0.009], q_previous=[0.0, 0.0]) is None


def test_no_velocity_limit_allows_a_step_above_the_largest_step():
    fast = JointLimits([-3.0], [3.0], [100.0], period=0.005)
    assert fast.step_bound[0] == MAX_STEP
    assert fast.check([0.06], q_previous=[0.0]) is not None


def test_a_change_of_step_above_the_acceleration_limit_is_refused():
    # steady at 0.008 rad per command; stopping dead is a change of 0.008 > 0.005
    assert LIMITS.check([0.0, 0.016], q_previous=[0.0, 0.008], q_before=[0.0, 0.0]) is None
    reason = LIMITS.check([0.0, 0.008], q_previous=[0.0, 0.008], q_before=[0.0, 0.0])
    assert reason is not None and "accelerates at 80.0 rad/s²" in reason, reason


def test_a_command_far_from_the_measured_position_is_refused():
    assert "measured" in LIMITS.check([0.5, 0.0], q_measured=[0.1, 0.0])
    assert LIMITS.check([0.35, 0.0], q_measured=[0.1, 0.0]) is None


def test_a_measured_position_outside_the_limits_themselves_is_named():
    assert LIMITS.check_measured([0.95, 0.0]) is None  # inside the margin band is not a stop
    reason = LIMITS.check_measured([1.2, 0.0])
    assert "joint 1 is measured at +1.2000 rad" in reason
    assert "finite" in LIMITS.check_measured([np.nan, 0.0])


def test_braking_comes_to_rest_within_the_step_and_acceleration_bounds_and_the_limits():
    q_before, q_previous = np.array([0.5, 1.5]), np.array([0.505, 1.51])  # full speed towards the limits
    commands = [q_before, q_previous]
    for _ in range(20):
        commands.append(LIMITS.brake(commands[-1], commands[-2]))
    q = np.array(commands)
    steps = np.diff(q, axis=0)
    assert np.all(np.abs(steps) <= LIMITS.step_bound + 1e-12)
    assert np.all(np.abs(np.diff(steps, axis=0)) <= LIMITS.step_change_bound + 1e-12)
    assert np.all(q <= LIMITS.upper - LIMITS.margin + 1e-12)
    np.testing.assert_allclose(steps[-1], 0.0)  # at rest
    assert np.all(steps[2:] * steps[1] >= 0)  # it slows down, it never turns back


def test_inconsistent_limits_are_refused_at_construction():
    with pytest.raises(ValueError, match="one lower, upper and velocity"):
        JointLimits([0.0], [1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="margin"):
        JointLimits([0.0], [0.1], [1.0], margin=0.1)
    with pytest.raises(ValueError, match="velocity_fraction"):
        JointLimits([0.0], [1.0], [1.0], velocity_fraction=1.5)
    with pytest.raises(ValueError, match="acceleration"):
        JointLimits([0.0], [1.0], [1.0], acceleration=0.0)
