import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from pile_drake.foresight import IdentityModel, OracleModel
from pile_drake.pile.push_cycle import PushCycle
from pile_drake.systems import LyapunovGreedyController
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target


class Scripted(IdentityModel):
    name = "scripted"

    def __init__(self, scores):
        super().__init__(16)
        self.scores = np.asarray(scores, float)

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        return self.scores


ACTIONS = np.array([[0.0, 0.0, 0.0, 0.1], [0.1, 0.0, 1.0, 0.1], [-0.1, 0.1, 2.0, 0.2]])


def test_controller_picks_the_argmin_and_reports_values():
    lyap = LyapunovFunction(make_target("square"), 16)
    ctrl = LyapunovGreedyController(Scripted([0.3, 0.1, 0.2]), lyap, ACTIONS, period=4.0)
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    image = np.zeros((16, 16), np.float32)
    image[0, 0] = 1.0
    ctrl.GetInputPort("image").FixValue(ctx, image)
    assert np.isnan(ctrl.GetOutputPort("lyapunov_value").Eval(ctx)[0])  # nothing decided yet
    sim.AdvanceTo(0.1)
    assert np.array_equal(ctrl.GetOutputPort("action").Eval(ctx), ACTIONS[1])
    assert ctrl.GetOutputPort("predicted_lyapunov_value").Eval(ctx)[0] == 0.1
    assert ctrl.GetOutputPort("lyapunov_value").Eval(ctx)[0] == pytest.approx(lyap.value(image))
    assert ctrl.GetOutputPort("control_seconds").Eval(ctx)[0] >= 0
    assert ctrl.decisions(ctx) == 1
    sim.AdvanceTo(4.1)
    assert ctrl.decisions(ctx) == 2


def test_oracle_gets_a_pile_state_port_and_bad_setups_fail(small_pile):
    physics, _ = small_pile
    lyap = LyapunovFunction(make_target("square"), 32)
    oracle = OracleModel(physics, PushCycle(), 32)
    ctrl = LyapunovGreedyController(oracle, lyap, ACTIONS, 4.0, pile_state_size=physics.layout.size)
    assert ctrl.GetInputPort("pile_state").size() == physics.layout.size
    with pytest.raises(ValueError, match="pile_state_size"):
        LyapunovGreedyController(oracle, lyap, ACTIONS, 4.0)
    with pytest.raises(ValueError, match="resolution 16 differs"):
        LyapunovGreedyController(IdentityModel(16), lyap, ACTIONS, 4.0)
    with pytest.raises(ValueError, match="non-empty"):
        LyapunovGreedyController(IdentityModel(32), lyap, np.zeros((0, 4)), 4.0)
