import numpy as np
import pytest

from pile_drake.control.decision import Decision, DecisionPolicy
from pile_drake.control.planning import plan_action
from pile_drake.foresight import IdentityModel
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target

ACTIONS = np.array([[0.0, 0.0, 0.0, 0.1], [0.1, 0.0, 1.0, 0.1], [-0.1, 0.1, 2.0, 0.2]])


class Scripted(IdentityModel):
    name = "scripted"

    def __init__(self, scores):
        super().__init__(16)
        self.scores = np.asarray(scores, float)
        self.prepared = []

    def prepare(self, actions, lyapunov):
        self.prepared.append(len(actions))

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        return self.scores


class Recorder:
    """An adaptation that records what it is shown."""

    def __init__(self, model):
        self.model = model
        self.seen = []

    def observe(self, before, action, after):
        self.seen.append((before, np.asarray(action), after))


def image():
    img = np.zeros((16, 16), np.float32)
    img[0, 0] = 1.0
    return img


def test_the_decision_is_the_plan_with_its_values_and_prepares_once():
    lyap = LyapunovFunction(make_target("square"), 16)
    model = Scripted([0.3, 0.1, 0.2])
    policy = DecisionPolicy(model, lyap, ACTIONS)
    assert model.prepared == [3]
    d = policy.decide(image())
    assert isinstance(d, Decision)
    expected = plan_action(model, image(), ACTIONS, lyap)
    assert np.array_equal(d.action, ACTIONS[1]) and np.array_equal(d.action, expected.action)
    assert d.predicted_value == expected.predicted_value == 0.1
    assert d.value == lyap.value(image())
    assert d.seconds >= 0 and d.choice.index == 1
    allowed = np.array([True, False, True])
    assert np.array_equal(policy.decide(image(), allowed=allowed).action, ACTIONS[2])
    assert model.prepared == [3]  # not again per decision


def test_the_adaptation_learns_from_the_previous_push_before_scoring():
    lyap = LyapunovFunction(make_target("square"), 16)
    model = Scripted([0.3, 0.1, 0.2])
    adaptation = Recorder(model)
    policy = DecisionPolicy(model, lyap, ACTIONS, adaptation=adaptation)
    first = policy.decide(image())
    assert adaptation.seen == []  # nothing to learn from before the first push
    now = np.roll(image(), 1)
    policy.decide(now, previous=(image(), first.action))
    ((before, action, after),) = adaptation.seen
    assert np.array_equal(before, image()) and np.array_equal(action, first.action) and after is now


def test_bad_setups_fail_before_any_decision():
    lyap = LyapunovFunction(make_target("square"), 16)
    model = Scripted([0.3, 0.1, 0.2])
    with pytest.raises(ValueError, match="adaptation's model"):
        DecisionPolicy(model, lyap, ACTIONS, adaptation=Recorder(Scripted([1, 2, 3])))
    with pytest.raises(ValueError, match="horizon"):
        DecisionPolicy(model, lyap, ACTIONS, horizon=0)
    with pytest.raises(ValueError, match="non-empty"):
        DecisionPolicy(model, lyap, np.zeros((0, 4)))
    with pytest.raises(ValueError, match="resolution 32 differs"):
        DecisionPolicy(IdentityModel(32), lyap, ACTIONS)
    assert model.prepared == []


def test_a_model_without_its_own_prepare_plugs_in():
    lyap = LyapunovFunction(make_target("square"), 16)
    d = DecisionPolicy(IdentityModel(16), lyap, ACTIONS).decide(image())  # the interface's no-op prepare
    assert np.array_equal(d.action, ACTIONS[0]) and d.predicted_value == lyap.value(image())
