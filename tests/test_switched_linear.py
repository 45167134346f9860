import json

import numpy as np
import pytest

from pile_drake.foresight.switched_linear.model import SwitchedLinearModel
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.board import Board
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target

BOARD = Board()
N = 16
LENGTHS = [0.05, 0.1]


def shift_matrix(n, k):
    """Moves every push-frame pixel k columns towards +x (the push direction)."""
    A = np.zeros((n * n, n * n))
    for r in range(n):
        for c in range(n):
            A[r * n + min(c + k, n - 1), r * n + c] = 1.0
    return A


@pytest.fixture(scope="module")
def image():
    rng = np.random.default_rng(0)
    return (rng.uniform(size=(N, N)) * (rng.uniform(size=(N, N)) < 0.3)).astype(np.float32)


def test_identity_matrices_predict_no_change(image):
    model = SwitchedLinearModel(np.stack([np.eye(N * N)] * 2), LENGTHS, BOARD)
    acts = np.array([[0.0, 0.0, 0.4, 0.05], [0.1, -0.1, 2.0, 0.1]])
    assert np.allclose(model.predict(image, acts), image[None], atol=1e-6)
    paper = SwitchedLinearModel(np.stack([np.eye(N * N)] * 2), LENGTHS, BOARD, blend="paper")
    assert not np.allclose(paper.predict(image, acts), image[None], atol=1e-3)  # the round-trip blur


def test_a_shift_matrix_moves_mass_along_the_push():
    model = SwitchedLinearModel(np.stack([shift_matrix(N, 3)] * 2), LENGTHS, BOARD)
    img = np.zeros((N, N), np.float32)
    img[8, 5] = 1.0  # left of centre
    pred = model.predict(img, np.array([[-0.1, 0.0, 0.0, 0.1]]))[0]  # push towards +x
    cols = np.arange(N)
    assert (pred.sum(axis=0) * cols).sum() / pred.sum() > 7.0


@pytest.mark.parametrize("blend", ["residual", "paper"])
def test_compiled_scores_equal_the_naive_path(image, blend):
    rng = np.random.default_rng(1)
    mats = np.abs(rng.normal(size=(2, N * N, N * N))) * (rng.uniform(size=(2, N * N, N * N)) < 0.01)
    model = SwitchedLinearModel(mats + np.eye(N * N), LENGTHS, BOARD, blend=blend)
    lyap = LyapunovFunction(make_target("circle", BOARD), N)
    actions = ActionGridSpec(positions=3, headings=4, lengths=LENGTHS).build(BOARD)
    compiled = model.lyapunov_values(image, actions, lyap)
    naive = lyap.values(model.predict(image, actions))
    np.testing.assert_allclose(compiled, naive, rtol=1e-6)  # predict() returns float32 images


def test_the_scorers_two_products_agree_and_a_wrong_size_image_is_refused(image, monkeypatch):
    """scipy's kernel called directly and the public sparse product give the same scores;
    an image of another size is refused before the kernel reads past the weights."""
    from pile_drake.foresight.switched_linear import model as switched_linear

    rng = np.random.default_rng(3)
    mats = np.abs(rng.normal(size=(2, N * N, N * N))) * (rng.uniform(size=(2, N * N, N * N)) < 0.01)
    model = SwitchedLinearModel(mats + np.eye(N * N), LENGTHS, BOARD)
    lyap = LyapunovFunction(make_target("circle", BOARD), N)
    scorer = model.compile(ActionGridSpec(positions=3, headings=4, lengths=LENGTHS).build(BOARD), lyap)
    direct = scorer.scores(image)
    monkeypatch.setattr(switched_linear, "csr_matvecs", None)
    np.testing.assert_allclose(scorer.scores(image), direct, rtol=1e-6)
    monkeypatch.undo()
    assert switched_linear.csr_matvecs is not None  # this scipy has the kernel: the fast path ran
    with pytest.raises(ValueError, match=f"the image has {4 * N * N} pixels, the scorer {N * N}"):
        scorer.scores(np.ones((2 * N, 2 * N)))


@pytest.mark.parametrize("blend", ["residual", "paper"])
def test_the_compile_kernel_gives_the_weights_of_the_public_transpose_bit_for_bit(blend, monkeypatch):
    """The compile multiplies by each operator's transpose with scipy's kernel on the
    operator's own arrays; without it (``A.T @ v``) every weight has the same bits."""
    from pile_drake.foresight.switched_linear import model as switched_linear

    rng = np.random.default_rng(5)
    mats = np.abs(rng.normal(size=(2, N * N, N * N))) * (rng.uniform(size=(2, N * N, N * N)) < 0.01)
    model = SwitchedLinearModel(mats + np.eye(N * N), LENGTHS, BOARD, blend=blend)
    lyap = LyapunovFunction(make_target("L", BOARD), N)
    actions = ActionGridSpec(positions=3, headings=5, lengths=LENGTHS).build(BOARD)
    kernel = switched_linear.CompiledScorer(model, actions, lyap).weights
    assert switched_linear.csc_matvec is not None  # this scipy has the kernel: the fast path ran
    monkeypatch.setattr(switched_linear, "csc_matvec", None)
    np.testing.assert_array_equal(switched_linear.CompiledScorer(model, actions, lyap).weights, kernel)


def test_save_and_load(tmp_path, image):
    rng = np.random.default_rng(2)
    mats = np.abs(rng.normal(size=(2, N * N, N * N))) * (rng.uniform(size=(2, N * N, N * N)) < 0.02)
    model = SwitchedLinearModel(mats, LENGTHS, BOARD, metadata={"method": "nnls"})
    npz, sidecar = model.save(tmp_path / "m")
    meta = json.loads(sidecar.read_text())
    assert meta["storage"] == ["csr", "csr"] and meta["resolution"] == N and meta["method"] == "nnls"
    loaded = SwitchedLinearModel.load(tmp_path / "m.npz", resolution=N, board=BOARD)
    assert all(np.array_equal(a.toarray(), b.toarray()) for a, b in zip(loaded.matrices, model.matrices))
    assert loaded.blend == "residual"
    acts = np.array([[0.0, 0.0, 1.0, 0.1]])
    assert np.array_equal(loaded.predict(image, acts), model.predict(image, acts))


def test_load_errors(tmp_path):
    model = SwitchedLinearModel(np.stack([np.eye(N * N)] * 2), LENGTHS, BOARD)
    npz, sidecar = model.save(tmp_path / "m")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        SwitchedLinearModel.load(tmp_path / "nope.npz")
    with pytest.raises(ValueError, match="16x16 images, but the loop uses 32x32"):
        SwitchedLinearModel.load(npz, resolution=32)
    with pytest.raises(ValueError, match="0.5 m board, but the board is 0.6 m"):
        SwitchedLinearModel.load(npz, board=Board(0.6))
    data = npz.read_bytes()
    npz.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated or corrupt"):
        SwitchedLinearModel.load(npz)
    sidecar.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        SwitchedLinearModel.load(npz)
    sidecar.unlink()
    with pytest.raises(FileNotFoundError, match="sidecar"):
        SwitchedLinearModel.load(npz)


def test_bad_construction():
    with pytest.raises(ValueError, match="square of an image side"):
        SwitchedLinearModel(np.zeros((1, 10, 10)), [0.1])
    with pytest.raises(ValueError, match="2 matrices for 1 push lengths"):
        SwitchedLinearModel(np.zeros((2, 16, 16)), [0.1])
    with pytest.raises(ValueError, match="blend"):
        SwitchedLinearModel(np.zeros((1, 16, 16)), [0.1], blend="soft")


def test_shipped_model_loads_and_beats_identity_on_a_push():
    from pile_drake.foresight.registry import shipped_model_path
    from pile_drake.pile.params import PileParams
    from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
    from pile_drake.pile.pymunk_engine import PilePhysics
    from pile_drake.vision.raster import PileRasterizer

    model = SwitchedLinearModel.load(shipped_model_path("linear"), resolution=32, board=BOARD)
    assert model.metadata["method"] == "nnls" and len(model.lengths) == 5
    physics, state = PilePhysics.random(PileParams(count=150), 5)
    raster = PileRasterizer(physics.shapes, BOARD, 32)
    errs = {"linear": [], "identity": []}
    for action in ([-0.2, 0.0, 0.0, 0.2], [0.0, 0.2, -np.pi / 2, 0.16], [0.1, -0.1, 2.3, 0.12]):
        before = raster.render(physics.carrot_poses(state))
        after = raster.render(physics.carrot_poses(simulate_cycle(physics, state, action, PushCycle())))
        errs["linear"].append(np.linalg.norm(after - model.predict(before, np.array([action]))[0]))
        errs["identity"].append(np.linalg.norm(after - before))
    assert np.mean(errs["linear"]) < np.mean(errs["identity"])


def test_the_float32_scorer_of_the_shipped_model_chooses_the_float64_push():
    """The compiled scorer keeps its weights in float32 and reads only the carrot pixels;
    on piles of 50 and 200 carrots its scores agree with the direct float64 path to 1e-5
    relative and pick the same push, and an image with no carrots scores inf."""
    from pile_drake.foresight.registry import shipped_model_path
    from pile_drake.pile.params import PileParams
    from pile_drake.pile.pymunk_engine import PilePhysics
    from pile_drake.vision.raster import PileRasterizer

    model = SwitchedLinearModel.load(shipped_model_path("linear"), resolution=32, board=BOARD)
    lyap = LyapunovFunction(make_target("square", BOARD), 32)
    actions = ActionGridSpec().build(BOARD)[::11]  # 295 actions of the default grid, every bin
    scorer = model.compile(actions, lyap)
    assert scorer.weights.dtype == np.float32 and scorer.weights.shape == (32 * 32, 2 * len(actions))
    for count in (50, 200):
        physics, state = PilePhysics.random(PileParams(count=count), 3)
        image = PileRasterizer(physics.shapes, BOARD, 32).render(physics.carrot_poses(state))
        assert 0 < np.count_nonzero(image) < image.size
        compiled = scorer.scores(image)
        direct = np.array([lyap.values(model.predict(image.astype(float), a[None]))[0] for a in actions])
        np.testing.assert_allclose(compiled, direct, rtol=1e-5)
        assert np.argmin(compiled) == np.argmin(direct)
    assert np.all(np.isinf(scorer.scores(np.zeros((32, 32)))))
