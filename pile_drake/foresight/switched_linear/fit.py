"""Fit a switched-linear model from a push-frame dataset, one matrix per length bin."""

from __future__ import annotations

import time

import numpy as np

from ...pile.actions import nearest_length_bin
from ...pile.board import Board
from ..push_frame import push_frame_batch
from . import lstsq
from .model import SwitchedLinearModel

# Which entries of a matrix row are fitted: only the push-frame neighbourhood its mass can
# come from ("local"), or every one, as the paper does ("full").
SUPPORTS = ("local", "full")


def push_frame_pairs(before, after, actions, board: Board) -> tuple[np.ndarray, np.ndarray]:
    """(X, Y): the before and after images of every pair warped into its own push frame,
    one row per pair."""
    return push_frame_batch(before, actions, board), push_frame_batch(after, actions, board)


def fit_switched_linear(
    arrays: dict,
    lengths,
    method: str = "nnls",
    board: Board = Board(),
    workers: int = 1,
    progress: bool = True,
    training_set: str = "",
    support: str = "full",
    executor=None,
    bar_width: float = 0.08,
) -> SwitchedLinearModel:
    """One least-squares fit per push-length bin of the pairs in ``arrays`` (the fields of
    a :class:`~pile_drake.data.dataset.PushDataset`).

    ``support="local"`` (NNLS only) restricts each row to the push-frame neighbourhood its
    mass can come from (:func:`~pile_drake.foresight.switched_linear.lstsq.push_frame_support`): the push length
    behind it and the bar's half width beside it, plus two pixels. That is what makes
    N = 64 practical; ``"full"`` fits every entry, as the paper does."""
    if support not in SUPPORTS:
        raise ValueError(f"support must be one of {', '.join(SUPPORTS)}, got {support!r}")
    if support == "local" and method != "nnls":
        raise ValueError("a local support is implemented for the nnls fit only")
    lengths = np.asarray(lengths, dtype=float)
    n = arrays["before"].shape[-1]
    bins = nearest_length_bin(arrays["action"][:, 3], lengths)
    mats, per_bin = [], []
    started = time.perf_counter()
    for b in range(len(lengths)):
        idx = np.flatnonzero(bins == b)
        if len(idx) == 0:
            raise ValueError(f"no training pair has a push length near bin {b} ({lengths[b]} m)")
        X, Y = push_frame_pairs(arrays["before"][idx], arrays["after"][idx], arrays["action"][idx], board)
        t = time.perf_counter()
        kwargs = {}
        if method == "nnls":
            kwargs = {"executor": executor, "sparse": True}
            if support == "local":
                px = board.side / n
                kwargs["support"] = lstsq.push_frame_support(n, lengths[b] / px, 0.5 * bar_width / px + 1)
        mats.append(lstsq.fit(X, Y, method, workers=workers, progress=progress, **kwargs))
        per_bin.append(
            {"bin": b, "length": float(lengths[b]), "pairs": int(len(idx)), "fit_seconds": time.perf_counter() - t}
        )
        if progress:
            print(
                f"  bin {b} (l = {lengths[b]:.2f} m): {len(idx)} pairs, {method} in {per_bin[-1]['fit_seconds']:.1f} s"
            )
    meta = {
        "method": method,
        "support": support,
        "training_set": training_set,
        "training_pairs": int(len(bins)),
        "bins": per_bin,
        "fit_seconds": time.perf_counter() - started,
    }
    return SwitchedLinearModel(mats, lengths, board, n, metadata=meta)
