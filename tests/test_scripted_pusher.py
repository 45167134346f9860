import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle
from pile_drake.systems import ScriptedPusher
from pile_drake.systems.pile_plant import pusher_pose_in_board

PARAMS = PileParams(count=5)
HOME = None


def build(action):
    from pile_drake.pile.state import PusherPose

    home = PusherPose(0.0, -0.25, np.pi / 2, 0.1)
    builder = DiagramBuilder()
    pusher = builder.AddSystem(ScriptedPusher(PushCycle(), PARAMS, home))
    src = builder.AddSystem(ConstantVectorSource(np.asarray(action, dtype=float)))
    builder.Connect(src.get_output_port(), pusher.GetInputPort("action"))
    return builder.Build(), pusher, home


def pose_at(sim, pusher, t):
    sim.AdvanceTo(t)
    X = pusher.GetOutputPort("pusher_pose").Eval(pusher.GetMyContextFromRoot(sim.get_context()))
    from pydrake.math import RigidTransform

    return pusher_pose_in_board(RigidTransform(), X)


def test_cycle_latches_then_pushes():
    action = [-0.1, 0.05, 0.0, 0.12]
    diagram, pusher, home = build(action)
    sim = Simulator(diagram)
    cycle = PushCycle()
    p = pose_at(sim, pusher, 0.01)  # before the latch
    assert np.allclose([p.x, p.y, p.z], [home.x, home.y, home.z])
    t_push = cycle.latch_delay + cycle.push_start
    p = pose_at(sim, pusher, t_push + 0.5)
    assert p.z == 0.0 and np.isclose(p.x, -0.1 + 0.5 * cycle.speed) and np.isclose(p.y, 0.05)
    p = pose_at(sim, pusher, t_push + 0.12 / cycle.speed + 0.01)  # lifting at the end of the push
    assert np.isclose(p.x, 0.02) and 0 < p.z < cycle.raised_height
    p = pose_at(sim, pusher, cycle.period - 0.01)  # parked raised beyond the near rim
    assert (p.x, p.y, p.z) == (0.0, -0.45, cycle.raised_height)
    # the next cycle starts from where this one ended: the park, towards the push's start
    p = pose_at(sim, pusher, cycle.period + cycle.latch_delay + 0.25)
    assert p.z == cycle.raised_height and -0.1 < p.x < 0.0 and -0.45 < p.y < 0.05


def test_a_nan_action_is_rejected_at_the_latch():
    diagram, pusher, _ = build([0.0, np.nan, 0.0, 0.1])
    sim = Simulator(diagram)
    with pytest.raises(Exception, match="'y'"):
        sim.AdvanceTo(0.2)
