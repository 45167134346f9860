"""The named views of the state vectors that loops read: one definition, next to the
system that writes the vector, and the layout the system declares."""

import numpy as np

from pile_drake.arm import push_executor
from pile_drake.arm.push_executor import ArmMetrics, ArmPushStatus
from pile_drake.hardware import push_sequencer
from pile_drake.hardware.push_sequencer import PushStatus


def test_the_push_status_view_names_the_sequencers_whole_state():
    assert push_sequencer._SIZE == len(PushStatus.get_fields()) == 11
    x = np.arange(11.0)
    s = PushStatus(x)
    assert (s.phase, s.started, s.done, s.unreachable, s.image_used) == (0, 3, 4, 5, 7)
    assert (s.max_tracking_error, s.tracking_samples, s.t_first) == (8, 9, 10)
    s.done += 1  # a view: writes go to the vector
    assert x[4] == 5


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
