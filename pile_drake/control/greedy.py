"""The Lyapunov-greedy action search: u* = argmin_u V(f(I_k, u)) over the action grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GreedyChoice:
    """The push chosen (``index`` into the grid, ``action``), the model's ``V`` after it,
    and every action's one-step score. A plan of several pushes
    (:func:`~pile_drake.control.planning.plan_action`) also gives its ``sequence`` of grid
    indices and the predicted ``V`` at its end (``sequence_value``)."""

    index: int
    action: np.ndarray
    predicted_value: float
    scores: np.ndarray
    sequence: tuple = ()
    sequence_value: float = float("nan")


def greedy_action(model, image, actions, lyapunov, pile_state=None, allowed=None) -> GreedyChoice:
    """Score every action with ``model`` and return the one of least predicted ``V``.

    Ties go to the first action in grid order, so the choice is deterministic. A model
    that returns NaN or the wrong number of scores is reported by name. ``allowed`` (a
    boolean per action) leaves out actions the robot cannot execute."""
    actions = np.asarray(actions, dtype=float)
    scores = np.asarray(model.lyapunov_values(image, actions, lyapunov, pile_state), dtype=float)
    name = getattr(model, "name", type(model).__name__)
    if scores.shape != (len(actions),):
        raise ValueError(f"model {name!r} returned {scores.shape} scores for {len(actions)} actions")
    if np.any(np.isnan(scores)):
        raise ValueError(f"model {name!r} returned NaN Lyapunov values for {int(np.isnan(scores).sum())} actions")
    if not np.any(np.isfinite(scores)):
        raise ValueError(f"model {name!r} scored no action with a finite Lyapunov value")
    if allowed is not None:
        allowed = np.asarray(allowed, dtype=bool)
        if allowed.shape != (len(actions),) or not allowed.any():
            raise ValueError(f"allowed must be a boolean per action with at least one True, got shape {allowed.shape}")
        scores = np.where(allowed, scores, np.inf)
        if not np.any(np.isfinite(scores)):
            raise ValueError(f"model {name!r} scored no allowed action with a finite Lyapunov value")
    i = int(np.argmin(scores))
    return GreedyChoice(i, actions[i].copy(), float(scores[i]), scores)
