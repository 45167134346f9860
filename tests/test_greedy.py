import numpy as np
import pytest

from pile_drake.control.greedy import greedy_action
from pile_drake.foresight import ForesightModel
from pile_drake.pile.board import Board
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target


class ToyModel(ForesightModel):
    """Predicts that an action moves all mass to the pixel its push ends on."""

    name = "toy"

    def predict(self, images, actions, pile_state=None):
        images, actions = self._broadcast(images, actions)
        board = Board()
        out = np.zeros_like(images)
        for i, (x, y, th, length) in enumerate(actions):
            c, r = np.floor(board.to_pixel([x + length * np.cos(th), y + length * np.sin(th)], self.resolution)).astype(
                int
            )
            out[i, min(r, self.resolution - 1), min(c, self.resolution - 1)] = images[i].sum()
        return out


def test_greedy_picks_the_argmin_of_the_model():
    lyap = LyapunovFunction(make_target("square"), 16)
    image = np.zeros((16, 16), np.float32)
    image[0, 0] = 1
    actions = np.array(
        [[0.2, 0.2, 0.0, 0.04], [-0.2, -0.2, np.pi, 0.04], [0.0, 0.2, -np.pi / 2, 0.2], [0.2, 0.0, np.pi, 0.05]]
    )
    model = ToyModel(16)
    choice = greedy_action(model, image, actions, lyap)
    expected = lyap.values(model.predict(image, actions))
    assert choice.index == int(np.argmin(expected)) == 2  # ends at (0, 0), inside the square
    assert choice.predicted_value == expected[2] == 0.0
    assert np.array_equal(choice.action, actions[2])


class Scripted:
    name = "scripted"
    requires_pile_state = False

    def __init__(self, scores):
        self.scores = np.asarray(scores, dtype=float)

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        return self.scores


def test_ties_go_to_the_first_action_and_bad_scores_are_reported():
    lyap = LyapunovFunction(make_target("square"), 16)
    image = np.ones((16, 16))
    acts = np.zeros((3, 4)) + [0, 0, 0, 0.1]
    assert greedy_action(Scripted([2.0, 1.0, 1.0]), image, acts, lyap).index == 1
    assert greedy_action(Scripted([np.inf, 3.0, np.inf]), image, acts, lyap).index == 1
    with pytest.raises(ValueError, match="'scripted' returned NaN"):
        greedy_action(Scripted([1.0, np.nan, 0.0]), image, acts, lyap)
    with pytest.raises(ValueError, match="returned \\(2,\\) scores for 3"):
        greedy_action(Scripted([1.0, 2.0]), image, acts, lyap)
    with pytest.raises(ValueError, match="no action with a finite"):
        greedy_action(Scripted([np.inf] * 3), image, acts, lyap)


def test_disallowed_actions_are_never_chosen():
    lyap = LyapunovFunction(make_target("square"), 16)
    image = np.zeros((16, 16), np.float32)
    image[0, 0] = 1
    actions = np.array([[0.2, 0.2, 0.0, 0.04], [0.0, 0.2, -np.pi / 2, 0.2], [0.2, 0.0, np.pi, 0.05]])
    model = ToyModel(16)
    best = greedy_action(model, image, actions, lyap)
    allowed = np.ones(3, bool)
    allowed[best.index] = False
    second = greedy_action(model, image, actions, lyap, allowed=allowed)
    assert second.index != best.index
    assert second.predicted_value == pytest.approx(np.sort(best.scores)[1])
    with pytest.raises(ValueError, match="at least one True"):
        greedy_action(model, image, actions, lyap, allowed=np.zeros(3, bool))
