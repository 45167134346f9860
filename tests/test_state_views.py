"""The named views of the state vectors that loops read: one definition, next to the
system that writes the vector, and the layout the system declares."""

import numpy as np

from pile_drake.arm import push_executor
from pile_drake.arm.push_executor import ArmMetrics, ArmPushStatus


def test_the_arm_views_match_the_executor_and_monitor_layouts():
    assert ArmPushStatus.get_fields() == ("pushes", "unreachable_pushes", "last_reachable")
    assert (push_executor._PUSHES, push_executor._UNREACHABLE, push_executor._LAST_OK) == (0, 1, 2)
    assert push_executor._T_LATCH == len(ArmPushStatus.get_fields())  # the output is the state before it
    m = ArmMetrics(np.array([0.1, 0.2, 0.3, 4.0]))
    assert (
        m.max_contact_tracking_error,
        m.max_joint_speed_over_limit,
        m.max_joint_position_over_limit,
        m.contact_samples,
    ) == (0.1, 0.2, 0.3, 4.0)
