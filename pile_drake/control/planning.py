"""Receding-horizon planning over the action grid: a beam search of ``horizon`` pushes.

The greedy controller (:func:`~pile_drake.control.greedy.greedy_action`, horizon 1) takes
the push of least predicted ``V`` one step ahead. With horizon ``H`` > 1 and beam width
``K``: score the grid on the image, keep the ``K`` best pushes and predict their images;
on each of those, score the whole grid again (the compiled scorer makes that one product
per image for the switched-linear model) and keep the ``K`` best two-push sequences of
all ``K x A``; and so on to depth ``H``. The first push of the sequence of least
predicted ``V`` after ``H`` pushes is executed, and the plan is made again from the next
image. A model plugs in if it predicts images from images alone (not the oracle, whose
foresight needs the true pile state, which a predicted image does not carry).
"""

from __future__ import annotations

import numpy as np

from .greedy import GreedyChoice, greedy_action


def check_plan(horizon: int, beam: int) -> None:
    """Raise ValueError unless ``horizon`` and ``beam`` are whole numbers >= 1."""
    for name, value in (("horizon", horizon), ("beam", beam)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"planning {name} must be a whole number >= 1, got {value!r}")


def candidates_per_decision(horizon: int, beam: int, actions: int) -> int:
    """The candidate pushes :func:`plan_action` scores for one decision over a grid of
    ``actions`` pushes: the whole grid on the image, then the whole grid again on each
    image the beam keeps at every further depth (``min(beam, candidates)`` of them). The
    greedy step (horizon 1) scores the grid once."""
    check_plan(horizon, beam)
    total, kept = actions, min(beam, actions)
    for _depth in range(1, horizon):
        total += kept * actions
        kept = min(beam, kept * actions)
    return total


def plan_action(
    model, image, actions, lyapunov, horizon: int = 1, beam: int = 1, pile_state=None, allowed=None
) -> GreedyChoice:
    """The first push of the best ``horizon``-push sequence found by a beam of width
    ``beam`` (``horizon`` 1: the greedy choice, exactly). ``allowed`` (a boolean per
    action) leaves out pushes the robot cannot execute, at every depth. The choice's
    ``predicted_value`` is the model's ``V`` after its first push (as the greedy one's);
    ``sequence`` holds the grid indices of the whole plan and ``sequence_value`` the
    predicted ``V`` at its end."""
    check_plan(horizon, beam)
    first = greedy_action(model, image, actions, lyapunov, pile_state, allowed)
    if horizon == 1:
        return first
    if getattr(model, "requires_pile_state", False):
        name = getattr(model, "name", type(model).__name__)
        raise ValueError(
            f"model {name!r} needs the true pile state, which a predicted image does not carry: "
            "it plans one push ahead only (horizon 1)"
        )
    actions = np.asarray(actions, dtype=float)
    barred = None if allowed is None else ~np.asarray(allowed, dtype=bool)
    # The greedy search's scores already leave out the barred pushes. Ties go to the
    # earlier grid index, as there (a stable sort).
    keep = np.argsort(first.scores, kind="stable")[:beam]
    keep = keep[np.isfinite(first.scores[keep])]
    sequences = [(int(i),) for i in keep]
    values = first.scores[keep]
    images = model.predict(image, actions[keep])
    for _depth in range(1, horizon):
        scores = np.stack([np.asarray(model.lyapunov_values(img, actions, lyapunov), dtype=float) for img in images])
        if barred is not None:
            scores[:, barred] = np.inf
        flat = np.argsort(scores, axis=None, kind="stable")[:beam]
        flat = flat[np.isfinite(scores.ravel()[flat])]
        if not len(flat):  # every continuation predicts an empty image: keep the plan so far
            break
        parent, push = np.unravel_index(flat, scores.shape)
        sequences = [sequences[p] + (int(a),) for p, a in zip(parent, push)]
        values = scores[parent, push]
        images = model.predict(images[parent], actions[push])
    best = int(np.argmin(values))
    i = sequences[best][0]
    return GreedyChoice(
        i,
        actions[i].copy(),
        float(first.scores[i]),
        first.scores,
        sequence=sequences[best],
        sequence_value=float(values[best]),
    )
