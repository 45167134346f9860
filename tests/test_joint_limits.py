"""JointLimits: what a command to the real arm is checked against before it is sent."""

import numpy as np
import pytest

from pile_drake.hardware.joint_limits import JointLimits

LIMITS = JointLimits(
    lower=[-1.0, -2.0], upper=[1.0, 2.0], velocity=[1.0, 2.0], margin=0.1, velocity_fraction=0.5, max_deviation=0.3
)


def test_a_command_inside_every_limit_passes():
    assert LIMITS.check([0.0, 0.0]) is None
    assert LIMITS.check([0.89, -1.89], q_previous=[0.887, -1.89], dt=0.01, q_measured=[0.8, -1.8]) is None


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


def test_a_command_faster_than_the_allowed_fraction_of_the_velocity_limit_is_refused():
    # joint 2 may move 0.5 * 2 rad/s = 1 rad/s: 0.011 rad in 10 ms is too fast, 0.009 is not
    assert LIMITS.check([0.0, 0.011], q_previous=[0.0, 0.0], dt=0.01) is not None
    assert "joint 2" in LIMITS.check([0.0, 0.011], q_previous=[0.0, 0.0], dt=0.01)
    assert LIMITS.check([0.0, 0.009], q_previous=[0.0, 0.0], dt=0.01) is None


def test_a_command_far_from_the_measured_position_is_refused():
    assert "measured" in LIMITS.check([0.5, 0.0], q_measured=[0.1, 0.0])
    assert LIMITS.check([0.35, 0.0], q_measured=[0.1, 0.0]) is None


def test_inconsistent_limits_are_refused_at_construction():
    with pytest.raises(ValueError, match="one lower, upper and velocity"):
        JointLimits([0.0], [1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="margin"):
        JointLimits([0.0], [0.1], [1.0], margin=0.1)
    with pytest.raises(ValueError, match="velocity_fraction"):
        JointLimits([0.0], [1.0], [1.0], velocity_fraction=1.5)
