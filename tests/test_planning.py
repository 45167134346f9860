"""The receding-horizon planner (control/planning.py): a beam search that looks past the
greedy step."""

import numpy as np
import pytest

from pile_drake.control.greedy import greedy_action
from pile_drake.control.planning import check_plan, plan_action
from pile_drake.foresight import ForesightModel

N = 4
# A pile that is one unit of mass on one pixel; an action moves it along a graph.
# Pixel 0 starts (V 1). Action 0 goes to pixel 1 (V 0.5), a dead end; action 1 to pixel 2
# (V 0.6), from which action 2 reaches pixel 3 (V 0, the target). Action 2 from 0 stays.
NEXT = {0: (1, 2, 0), 1: (1, 1, 1), 2: (2, 2, 3), 3: (3, 3, 3)}
VALUE = np.zeros(N * N)
VALUE[[0, 1, 2, 3]] = (1.0, 0.5, 0.6, 0.0)
ACTIONS = np.array([[0.0, 0.0, 0.0, 0.05], [0.0, 0.0, 1.0, 0.05], [0.0, 0.0, 2.0, 0.05]])


class GraphModel(ForesightModel):
    name = "graph"

    def predict(self, images, actions, pile_state=None):
        images, actions = self._broadcast(images, actions)
        out = np.zeros_like(images)
        for i, (img, a) in enumerate(zip(images, actions)):
            pixel = int(np.argmax(img))
            nxt = NEXT[pixel][int(np.argmin(np.abs(ACTIONS[:, 2] - a[2])))]
            out[i].flat[nxt] = img.sum()
        return out


class PixelValue:
    """A Lyapunov function: the mass-weighted mean of VALUE."""

    resolution = N
    d = VALUE

    def values(self, images):
        flat = np.asarray(images, float).reshape(len(images), -1)
        return flat @ VALUE / flat.sum(axis=1)


def start():
    image = np.zeros((N, N), np.float32)
    image.flat[0] = 1.0
    return image


def test_horizon_one_is_the_greedy_choice():
    model, image = GraphModel(N), start()
    plan, greedy = (
        plan_action(model, image, ACTIONS, PixelValue(), 1, 4),
        greedy_action(model, image, ACTIONS, PixelValue()),
    )
    assert plan.index == greedy.index == 0 and plan.predicted_value == greedy.predicted_value == 0.5


def test_two_pushes_ahead_the_planner_leaves_the_dead_end():
    choice = plan_action(GraphModel(N), start(), ACTIONS, PixelValue(), horizon=2, beam=2)
    assert choice.index == 1 and choice.sequence == (1, 2) and choice.sequence_value == 0.0
    assert choice.predicted_value == pytest.approx(0.6)  # the first push's own prediction, as greedy reports it


def test_a_beam_of_one_keeps_only_the_greedy_prefix():
    choice = plan_action(GraphModel(N), start(), ACTIONS, PixelValue(), horizon=3, beam=1)
    assert choice.sequence[0] == 0 and choice.sequence_value == 0.5


def test_pushes_the_robot_cannot_make_are_left_out_at_every_depth():
    allowed = np.array([True, True, False])  # without push 2, pixel 3 is out of reach
    choice = plan_action(GraphModel(N), start(), ACTIONS, PixelValue(), horizon=2, beam=3, allowed=allowed)
    assert choice.index == 0 and 2 not in choice.sequence


@pytest.mark.parametrize("horizon, beam", [(0, 1), (2, 0), (1.5, 2), (True, 1)])
def test_bad_plans_are_refused(horizon, beam):
    with pytest.raises(ValueError, match="planning (horizon|beam) must be a whole number"):
        check_plan(horizon, beam)


def test_a_model_that_needs_the_pile_state_plans_one_push_only():
    class NeedsState(GraphModel):
        name = "needs-state"
        requires_pile_state = True

    with pytest.raises(ValueError, match="'needs-state' needs the true pile state"):
        plan_action(NeedsState(N), start(), ACTIONS, PixelValue(), horizon=2, beam=2)


def test_the_switched_linear_plan_looks_further_than_its_first_push():
    """On a real pile the linear model's two-push plan ends at a V no greedy pair beats
    on the plan's own terms: the best sequence's end value is at most the greedy push
    followed by the greedy push from its prediction."""
    from pile_drake.pile.params import PileParams
    from pile_drake.scenario import ClosedLoopScenario
    from pile_drake.scenario_parts import make_actions, make_lyapunov, make_model, make_pile
    from pile_drake.vision.raster import PileRasterizer

    sc = ClosedLoopScenario(target_fill=0.6, pile=PileParams(count=200))
    physics, state = make_pile(sc)
    lyap, actions, model = make_lyapunov(sc), make_actions(sc)[::7], make_model(sc, physics)
    image = PileRasterizer(physics.shapes, sc.pile.board, 32).render(physics.carrot_poses(state))
    plan = plan_action(model, image, actions, lyap, horizon=2, beam=4)
    greedy = greedy_action(model, image, actions, lyap)
    after = model.predict(image, actions[greedy.index][None])[0]
    greedy_pair = greedy_action(model, after, actions, lyap).predicted_value
    assert len(plan.sequence) == 2 and plan.sequence_value <= greedy_pair + 1e-9


class CountingModel(GraphModel):
    """GraphModel that counts the candidate pushes it is asked to score."""

    scored = 0

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        self.scored += len(actions)
        return super().lyapunov_values(image, actions, lyapunov, pile_state)


@pytest.mark.parametrize(("horizon", "beam"), [(1, 1), (2, 1), (2, 2), (3, 2), (3, 5), (4, 100)])
def test_the_candidate_count_is_what_the_planner_scores(horizon, beam):
    from pile_drake.control.planning import candidates_per_decision

    model = CountingModel(N)
    plan_action(model, start(), ACTIONS, PixelValue(), horizon, beam)
    assert model.scored == candidates_per_decision(horizon, beam, len(ACTIONS))
