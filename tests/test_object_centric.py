import numpy as np
import pytest

from pile_drake.foresight.object_centric import ObjectCentricModel
from pile_drake.foresight.registry import shipped_model_path
from pile_drake.pile.board import Board
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target

BOARD = Board()


@pytest.fixture(scope="module")
def model():
    return ObjectCentricModel([0.1, 0.2], [0.03, 0.05], BOARD, 32, seed=1)


def test_scores_equal_the_mean_of_the_rendered_particles(model):
    lyap = LyapunovFunction(make_target("square", BOARD), 32)
    image = np.zeros((32, 32), np.float32)
    image[16, 2] = 1.0  # a particle at x ~ -0.227, y ~ 0
    acts = np.array(
        [
            [-0.24, -0.0, 0.0, 0.2],  # pushes it towards the target
            [0.2, 0.2, 0.0, 0.1],
        ]
    )  # misses it
    v = model.lyapunov_values(image, acts, lyap)
    assert v[1] == pytest.approx(lyap.value(image))
    assert v[0] < v[1]
    # the moved mass lands 0.2 to 0.25 m along the push: inside the target's reach
    pred = model.predict(image, acts[:1])[0]
    assert pred.sum() == pytest.approx(1.0) and pred[:, :8].sum() == 0


def test_front_points_stay_on_the_board(model):
    pts = model.front_points(np.array([[0.2, 0.0, 0.0, 0.2]]))
    assert np.all(np.abs(pts) < BOARD.half)
    assert pts.shape == (1, 32, 2)


def test_predict_is_seeded(model):
    rng = np.random.default_rng(0)
    image = (rng.uniform(size=(32, 32)) > 0.8).astype(np.float32)
    acts = np.array([[0.0, 0.0, 1.0, 0.2]])
    assert np.array_equal(model.predict(image, acts), model.predict(image, acts))
    assert model.predict(image, acts)[0].sum() == pytest.approx(image.sum(), rel=1e-6)


def test_fit_save_load(tmp_path):
    from pile_drake.data.collect import CollectConfig
    from pile_drake.data.dataset import PushDataset, collect

    path = tmp_path / "push.zarr"
    collect(CollectConfig(samples=20, chunk=10, resolution=16, carrots_min=60, carrots_max=80), path, progress=False)
    fitted = ObjectCentricModel.fit(PushDataset(path).arrays(), [0.04, 0.08, 0.12, 0.16, 0.2], BOARD)
    assert fitted.front_depths.shape == (5,) and np.all(fitted.front_depths > 0)
    saved = fitted.save(tmp_path / "oc")
    loaded = ObjectCentricModel.load(saved)
    assert np.allclose(loaded.front_depths, fitted.front_depths) and loaded.resolution == 16
    with pytest.raises(ValueError, match="0.6 m"):
        ObjectCentricModel.load(saved, board=Board(0.6))
    saved.write_text("{")
    with pytest.raises(ValueError, match="corrupt"):
        ObjectCentricModel.load(saved)


def test_shipped_model_loads():
    m = ObjectCentricModel.load(shipped_model_path("object-centric"), resolution=32, board=BOARD)
    assert len(m.front_depths) == 5 and m.metadata["fitted_from"] == 5000
