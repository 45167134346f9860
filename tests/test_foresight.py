import numpy as np
import pytest

from pile_drake.foresight import IdentityModel, OracleModel, make_model
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.push_cycle import PushCycle
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target
from pile_drake.vision.raster import PileRasterizer


@pytest.fixture(scope="module")
def setup(pile100):
    physics, state = pile100
    board = physics.params.board
    lyap = LyapunovFunction(make_target("square", board), 32)
    image = PileRasterizer(physics.shapes, board, 32).render(physics.carrot_poses(state))
    actions = ActionGridSpec(positions=5, headings=4).build(board)
    return physics, state, lyap, image, actions


def test_identity_predicts_no_change(setup):
    _, _, lyap, image, actions = setup
    model = IdentityModel(32)
    pred = model.predict(image, actions[:3])
    assert pred.shape == (3, 32, 32) and np.array_equal(pred[1], image)
    assert np.allclose(model.lyapunov_values(image, actions, lyap), lyap.value(image))
    with pytest.raises(ValueError, match="images must be"):
        model.predict(np.zeros((16, 16)), actions[:2])


def test_oracle_scores(setup):
    physics, state, lyap, image, actions = setup
    oracle = OracleModel(physics, PushCycle(), 32, max_simulated=12, seed=0)  # random subset
    scores = oracle.lyapunov_values(image, actions, lyap, pile_state=state)
    touching = oracle.touching(state, actions)
    chosen = oracle.simulated_subset(state, actions)
    assert 0 < touching.sum() < len(actions) and len(chosen) == 12
    assert np.all(scores[~touching] == lyap.value(image))  # empty sweeps change nothing
    left_out = np.setdiff1d(np.flatnonzero(touching), chosen)
    assert np.all(np.isinf(scores[left_out]))
    direct = lyap.values(oracle.predict(None, actions[chosen], pile_state=state))
    assert np.array_equal(scores[chosen], direct)
    assert scores.min() < lyap.value(image)  # some push improves the scattered pile


def test_oracle_subset_is_a_function_of_the_state(setup):
    physics, state, _, _, actions = setup
    a = OracleModel(physics, PushCycle(), 32, max_simulated=10, seed=3).simulated_subset(state, actions)
    b = OracleModel(physics, PushCycle(), 32, max_simulated=10, seed=3).simulated_subset(state.copy(), actions)
    c = OracleModel(physics, PushCycle(), 32, max_simulated=10, seed=4).simulated_subset(state, actions)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_oracle_needs_the_pile_state(setup):
    physics, _, lyap, image, actions = setup
    oracle = OracleModel(physics, PushCycle(), 32)
    with pytest.raises(ValueError, match="needs the true pile state"):
        oracle.lyapunov_values(image, actions, lyap)
    with pytest.raises(ValueError, match="needs the true pile state"):
        oracle.predict(image, actions)


def test_guided_oracle_simulates_what_its_proposal_ranks_best(setup):
    physics, state, lyap, _, _ = setup
    board = physics.params.board
    image = PileRasterizer(physics.shapes, board, 32).render(physics.carrot_poses(state))
    actions = ActionGridSpec(positions=9, headings=8).build(board)
    linear = make_model("linear", board=board)
    oracle = make_model("oracle", physics=physics, cycle=PushCycle(), oracle_max_simulated=8)
    assert oracle.proposal is not None and oracle.proposal.name == linear.name
    chosen = oracle.simulated_subset(state, actions, image, lyap)
    touching = np.flatnonzero(oracle.touching(state, actions))
    predicted = linear.lyapunov_values(image, actions, lyap)
    assert len(chosen) == 8 and set(chosen) <= set(touching)
    # every touching action left out is predicted no better than the worst one simulated
    left_out = np.setdiff1d(touching, chosen)
    assert predicted[left_out].min() >= predicted[chosen].max()
    # so the oracle's step reaches a true V no higher than the linear controller's step
    scores = oracle.lyapunov_values(image, actions, lyap, pile_state=state)
    linear_choice = int(np.argmin(predicted))
    linear_true = lyap.value(oracle.predict(None, actions[[linear_choice]], pile_state=state)[0])
    assert scores.min() <= linear_true + 1e-12
    with pytest.raises(ValueError, match="pass image and lyapunov"):
        oracle.simulated_subset(state, actions)
    with pytest.raises(ValueError, match="unknown oracle proposal 'best'"):
        make_model("oracle", physics=physics, cycle=PushCycle(), oracle_proposal="best")
    with pytest.raises(ValueError, match="proposal must be an image model at 32x32"):
        OracleModel(physics, PushCycle(), 32, proposal=IdentityModel(64))


def test_registry(setup):
    physics = setup[0]
    assert isinstance(make_model("oracle", physics=physics, cycle=PushCycle()), OracleModel)
    assert make_model("oracle", physics=physics, cycle=PushCycle(), oracle_proposal="random").proposal is None
    assert make_model("oracle", physics=physics, cycle=PushCycle()).proposal.name == "linear"  # auto


def test_auto_proposal_falls_back_to_random_where_no_linear_model_fits(setup, caplog):
    physics = setup[0]
    oracle = make_model("oracle", physics=physics, cycle=PushCycle(), resolution=16)  # no 16x16 model shipped
    assert oracle.proposal is None and "random subset" in caplog.text
    with pytest.raises(FileNotFoundError):
        make_model("oracle", physics=physics, cycle=PushCycle(), resolution=16, oracle_proposal="linear")
    assert isinstance(make_model("identity", physics=physics, cycle=PushCycle()), IdentityModel)
    with pytest.raises(ValueError, match="unknown foresight model 'dvf'"):
        make_model("dvf", physics=physics, cycle=PushCycle())
