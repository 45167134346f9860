"""Prediction error of foresight models on a test set, and the least-squares comparison."""

from __future__ import annotations

import numpy as np

from ..pile.board import Board
from .switched_linear import lstsq
from .switched_linear.fit import push_frame_pairs
from .switched_linear.model import SwitchedLinearModel


def prediction_errors(model, arrays: dict, batch: int = 256) -> np.ndarray:
    """``||I_{k+1} - f(I_k, u)||_F`` for every pair in ``arrays``."""
    before, after, actions = arrays["before"], arrays["after"], arrays["action"]
    if before.shape[-1] != model.resolution:
        raise ValueError(
            f"test set is {before.shape[-1]}x{before.shape[-1]} but model {model.name!r} is "
            f"{model.resolution}x{model.resolution}"
        )
    errs = np.empty(len(before))
    for lo in range(0, len(before), batch):
        hi = min(lo + batch, len(before))
        pred = model.predict(before[lo:hi], actions[lo:hi])
        errs[lo:hi] = np.linalg.norm((after[lo:hi] - pred).reshape(hi - lo, -1), axis=1)
    return errs


def summarize(errors: np.ndarray) -> dict:
    return {"mean_frobenius": float(np.mean(errors)), "std_frobenius": float(np.std(errors)), "n": int(len(errors))}


def lstsq_comparison(
    arrays: dict,
    length: float,
    board: Board = Board(),
    train: int = 800,
    test: int = 200,
    seed: int = 0,
    methods=lstsq.METHODS,
    workers: int = 1,
    progress: bool = True,
) -> dict:
    """The paper's comparison: the pairs of one push length split ``train``/``test``
    (shuffled by ``seed``), one matrix fitted by each method, test error in image space
    (push-frame prediction, un-warped and blended, as the model predicts), beside identity."""
    idx = np.flatnonzero(np.isclose(arrays["action"][:, 3], length))
    if len(idx) < train + test:
        raise ValueError(f"only {len(idx)} pairs with push length {length} m; need {train + test}")
    idx = np.random.default_rng(seed).permutation(idx)[: train + test]
    tr, te = idx[:train], idx[train:]
    X, Y = push_frame_pairs(arrays["before"][tr], arrays["after"][tr], arrays["action"][tr], board)
    test_arrays = {k: arrays[k][te] for k in ("before", "after", "action")}
    n = arrays["before"].shape[-1]
    rows = {
        "identity": summarize(
            np.linalg.norm((test_arrays["after"] - test_arrays["before"]).reshape(len(te), -1), axis=1)
        )
    }
    import time

    for method in methods:
        t = time.perf_counter()
        A = lstsq.fit(X, Y, method, workers=workers, progress=progress)
        seconds = time.perf_counter() - t
        model = SwitchedLinearModel(A[None], [length], board, n)
        rows[method] = {
            **summarize(prediction_errors(model, test_arrays)),
            "train_frobenius": float(np.linalg.norm(Y - X @ A.T) / np.sqrt(len(tr))),
            "kkt_residual": lstsq.kkt_residual(A, X, Y, method),
            "fit_seconds": seconds,
            "negative_fraction": float(np.mean(A < 0)),
        }
    return {"length": float(length), "train": int(train), "test": int(test), "seed": int(seed), "results": rows}
