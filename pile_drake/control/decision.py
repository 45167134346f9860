"""The one decision both loops make at each push, Drake-free.

The controller LeafSystem (:class:`~pile_drake.systems.controller.LyapunovGreedyController`)
and the Drake-free loop (:mod:`pile_drake.loops.core_loop`) both call
:meth:`DecisionPolicy.decide`, so the timing of the decision, the pairing of the image
last decided on with the image now (for online adaptation) and the choice itself
(:func:`~pile_drake.control.planning.plan_action`) are written once and cannot drift apart.

The policy remembers nothing between decisions: the caller keeps the previous image and
action (the controller in its Context, the loop in a local), so that a cloned Drake
Context stays independent. The one thing that learns is the adaptation's own copy of the
model, which the run owns.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .greedy import GreedyChoice
from .planning import check_plan, plan_action


@dataclass(frozen=True)
class Decision:
    """One decision: the push to execute (``action``), ``V`` of the image it was made from
    (``value``), the model's ``V`` after the push (``predicted_value``), the wall time of
    the search (``seconds``, the adaptation's update not included) and the search's
    ``choice`` (grid index, scores, plan)."""

    action: np.ndarray
    value: float
    predicted_value: float
    seconds: float
    choice: GreedyChoice


class DecisionPolicy:
    """Chooses the push from an image: ``model`` scored over the grid ``actions`` with
    ``lyapunov``, ``horizon`` pushes ahead with a beam of width ``beam``. With
    ``adaptation`` (whose ``model`` must be ``model``), each decision first lets the model
    learn from the last push. Builds once what depends only on the grid and the target
    (``model.prepare``)."""

    def __init__(self, model, lyapunov, actions, horizon: int = 1, beam: int = 1, adaptation=None):
        if adaptation is not None and adaptation.model is not model:
            raise ValueError("the controller's model must be the adaptation's model")
        check_plan(horizon, beam)
        self.model = model
        self.lyapunov = lyapunov
        self.actions = np.asarray(actions, dtype=float)
        if self.actions.ndim != 2 or self.actions.shape[1] != 4 or len(self.actions) == 0:
            raise ValueError(f"the action grid must be a non-empty (A, 4) array, got {self.actions.shape}")
        if model.resolution != lyapunov.resolution:
            raise ValueError(
                f"model resolution {model.resolution} differs from the Lyapunov function's {lyapunov.resolution}"
            )
        self.horizon, self.beam = int(horizon), int(beam)
        self.adaptation = adaptation
        model.prepare(self.actions, lyapunov)

    def decide(self, image, previous=None, pile_state=None, allowed=None) -> Decision:
        """The decision from ``image``. ``previous`` is ``(image, action)`` of the last
        decision once its push has been executed (None before the first): with an
        adaptation, the model learns from that push (the image before it, its action,
        ``image`` after it) before it scores. ``pile_state`` reaches the model (only the
        oracle reads it); ``allowed`` (a boolean per action) leaves out pushes the robot
        cannot execute."""
        if self.adaptation is not None and previous is not None:
            last_image, last_action = previous
            self.adaptation.observe(last_image, last_action, image)
        start = time.perf_counter()
        choice = plan_action(
            self.model, image, self.actions, self.lyapunov, self.horizon, self.beam, pile_state, allowed
        )
        seconds = time.perf_counter() - start
        return Decision(choice.action, self.lyapunov.value(image), choice.predicted_value, seconds, choice)
