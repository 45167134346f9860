import numpy as np
import pytest

from pile_drake.data.collect import CollectConfig
from pile_drake.data.dataset import PushDataset, collect
from pile_drake.foresight import IdentityModel
from pile_drake.foresight.evaluation import lstsq_comparison, prediction_errors, summarize
from pile_drake.foresight.switched_linear.fit import fit_switched_linear
from pile_drake.pile.board import Board


@pytest.fixture(scope="module")
def arrays(tmp_path_factory):
    path = tmp_path_factory.mktemp("fit") / "push.zarr"
    cfg = CollectConfig(kind="push-frame", samples=60, seed=1, resolution=8, chunk=20, carrots_min=40, carrots_max=80)
    collect(cfg, path, progress=False)
    return PushDataset(path).arrays()


def test_fit_gives_one_matrix_per_bin(arrays):
    model = fit_switched_linear(arrays, [0.04, 0.08, 0.12, 0.16, 0.2], "nnls", progress=False, training_set="t")
    assert len(model.matrices) == 5 and all(A.shape == (64, 64) and A.min() >= 0 for A in model.matrices)
    assert model.metadata["method"] == "nnls" and model.metadata["training_pairs"] == 60
    assert [b["pairs"] for b in model.metadata["bins"]] == [12] * 5
    # in-sample, the fit beats predicting no change
    fit_err = prediction_errors(model, arrays).mean()
    assert fit_err < prediction_errors(IdentityModel(8), arrays).mean()


def test_identity_errors_are_the_image_change(arrays):
    errs = prediction_errors(IdentityModel(8), arrays)
    assert np.allclose(errs, np.linalg.norm((arrays["after"] - arrays["before"]).reshape(60, -1), axis=1))
    s = summarize(errs)
    assert s["n"] == 60 and s["mean_frobenius"] == pytest.approx(errs.mean())
    with pytest.raises(ValueError, match="test set is 8x8 but model 'identity' is 16x16"):
        prediction_errors(IdentityModel(16), arrays)


def test_lstsq_comparison_table(arrays):
    result = lstsq_comparison(arrays, 0.12, Board(), train=8, test=4, methods=("ols", "nnls"), progress=False)
    assert set(result["results"]) == {"identity", "ols", "nnls"}
    assert result["results"]["nnls"]["negative_fraction"] == 0.0
    assert result["results"]["nnls"]["kkt_residual"] < 1e-6
    with pytest.raises(ValueError, match="need 1000"):
        lstsq_comparison(arrays, 0.12, Board(), train=800, test=200)


def test_local_support_restricts_kernels_and_stays_close(arrays):
    lengths = [0.04, 0.08, 0.12, 0.16, 0.2]
    full = fit_switched_linear(arrays, lengths, "nnls", progress=False)
    local = fit_switched_linear(arrays, lengths, "nnls", progress=False, support="local")
    assert local.metadata["support"] == "local"
    n = 8
    for b in range(5):
        rows, cols = local.matrices[b].nonzero()
        # mass arrives from behind (smaller column) within the push length, never far ahead
        assert np.all(cols % n - rows % n <= 2)
    assert all(local.matrices[b].nnz <= full.matrices[b].nnz + 64 for b in range(5))
    with pytest.raises(ValueError, match="nnls fit only"):
        fit_switched_linear(arrays, lengths, "ols", progress=False, support="local")


def test_missing_bin_is_reported(arrays):
    with pytest.raises(ValueError, match="no training pair has a push length near bin 5"):
        fit_switched_linear(arrays, [0.04, 0.08, 0.12, 0.16, 0.2, 0.5], "ols", progress=False)
