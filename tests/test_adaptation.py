"""Online adaptation of the switched-linear model (foresight/switched_linear/adaptation.py)."""

import numpy as np
import pytest

from pile_drake.foresight.registry import shipped_model_path
from pile_drake.foresight.switched_linear.adaptation import OnlineAdaptation
from pile_drake.foresight.switched_linear.model import CompiledScorer, SwitchedLinearModel
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.board import Board
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target
from pile_drake.vision.raster import PileRasterizer

BOARD = Board()


@pytest.fixture(scope="module")
def shipped():
    return SwitchedLinearModel.load(shipped_model_path("linear"), resolution=32, board=BOARD)


def pushes(params: PileParams, seed: int, count: int):
    """(before, action, after) images of ``count`` pushes through the pile's middle."""
    physics, state = PilePhysics.random(params, seed)
    raster = PileRasterizer(physics.shapes, BOARD, 32)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        poses = physics.carrot_poses(state)
        heading = rng.uniform(-np.pi, np.pi)
        start = np.clip(
            poses[rng.integers(len(poses)), :2] - 0.06 * np.array([np.cos(heading), np.sin(heading)]), -0.2, 0.2
        )
        action = np.array([*start, heading, 0.12])
        after = simulate_cycle(physics, state, action, PushCycle())
        out.append((raster.render(poses), action, raster.render(physics.carrot_poses(after))))
        state = after
    return out


def error(model, pair):
    before, action, after = pair
    return float(np.linalg.norm(model.predict(before, action[None])[0] - after))


def test_the_pushes_it_sees_teach_it_and_the_file_model_is_unchanged(shipped):
    """On a pile of low friction (outside the training range) the next push is predicted
    better after 20 pushes of adaptation; rows stay non-negative; the loaded model keeps
    its matrices."""
    slippery = pushes(PileParams(count=120, friction=0.2), 7, 30)
    online = OnlineAdaptation(shipped)
    original = [m.copy() for m in shipped.matrices]
    for pair in slippery[:20]:
        online.observe(*pair)
    fixed = np.mean([error(shipped, p) for p in slippery[20:]])
    adapted = np.mean([error(online.model, p) for p in slippery[20:]])
    assert adapted < fixed
    assert online.rows_updated > 0 and all(m.data.min() >= 0 for m in online.model.matrices)
    assert all((a != b).nnz == 0 for a, b in zip(original, shipped.matrices))


def test_an_updated_scorer_equals_a_fresh_compile(shipped):
    online = OnlineAdaptation(shipped)
    lyap = LyapunovFunction(make_target("square", BOARD), 32)
    actions = ActionGridSpec().build(BOARD)[::13]
    scorer = online.model.compile(actions, lyap)  # compiled before, updated by observe
    for pair in pushes(PileParams(count=100, friction=1.2), 3, 6):
        online.observe(*pair)
    image = pushes(PileParams(count=100), 11, 1)[0][0]
    fresh = CompiledScorer(online.model, actions, lyap)
    np.testing.assert_allclose(scorer.scores(image), fresh.scores(image), rtol=1e-5)
    assert not np.allclose(scorer.scores(image), shipped.compile(actions, lyap).scores(image), rtol=1e-5)


def test_bad_pushes_and_settings_are_refused(shipped):
    online = OnlineAdaptation(shipped)
    image = np.zeros((32, 32))
    with pytest.raises(ValueError, match="image before the push must be a finite"):
        online.observe(np.zeros((16, 16)), np.zeros(4), image)
    with pytest.raises(ValueError, match="the push must be a finite"):
        online.observe(image, np.array([0, 0, np.nan, 0.1]), image)
    with pytest.raises(ValueError, match="forgetting factor"):
        OnlineAdaptation(shipped, forgetting=0.0)
    with pytest.raises(ValueError, match="compiled without updatable"):
        shipped.compile(
            ActionGridSpec().build(BOARD)[:5], LyapunovFunction(make_target("square", BOARD), 32)
        ).update_rows(0, np.array([0]), np.zeros((1, 1024)))


def test_a_reference_model_is_scored_on_the_same_pushes_and_learns_nothing(shipped):
    """The report's bound: a reference scored beside the adapting model records its own
    error per push, and is never changed by what the adaptation learns."""
    from pile_drake.foresight.base import IdentityModel

    seen = pushes(PileParams(count=80, friction=1.2), 5, 4)
    reference = SwitchedLinearModel([m * 0.5 for m in shipped.matrices], shipped.lengths, BOARD)
    before = [m.copy() for m in reference.matrices]
    online = OnlineAdaptation(shipped, reference=reference)
    for pair in seen:
        online.observe(*pair)
    np.testing.assert_allclose(online.reference_errors, [error(reference, p) for p in seen], rtol=1e-6)
    assert all((a != b).nnz == 0 for a, b in zip(before, reference.matrices))
    assert online.history()["reference_errors"] == online.reference_errors
    # any model with predict plugs in; without one the history has no reference
    assert len(OnlineAdaptation(shipped, reference=IdentityModel(32)).history()["reference_errors"]) == 0
    assert "reference_errors" not in OnlineAdaptation(shipped).history()
