"""The foresight-model interface shared by every model, and the identity floor.

Models are scored in batches over the action grid: ``lyapunov_values(image, actions,
lyapunov)`` returns ``V(f(I, u))`` for every action at once, so a model whose prediction
has structure (the switched-linear model's is linear in the image) can score the grid far
faster than by predicting each image; ``predict(images, actions)`` produces the images.
Both take ``pile_state``, the simulator's true pile state vector, which only a model that
declares ``requires_pile_state`` (the oracle) reads and every other model ignores, so a
caller never asks which kind of model it holds. Models are immutable after construction:
nothing about one control step is remembered for the next, which keeps Drake Contexts
independent. The one exception is asked for by name: a run with online adaptation
(:mod:`pile_drake.foresight.switched_linear.adaptation`) controls with its own copy of the
switched-linear model, which learns from every push.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..pile.board import check_resolution


class ForesightModel(ABC):
    """Base class: subclasses implement :meth:`predict`, and may override
    :meth:`lyapunov_values` with something faster than predicting every image."""

    #: short name used by the CLI and in result files
    name: str = "model"
    #: True for models that need the simulator's true pile state (the oracle)
    requires_pile_state: bool = False
    #: images per predict() call in the default batched scoring
    batch_size: int = 256

    def __init__(self, resolution: int = 32):
        self.resolution = check_resolution(resolution)

    def prepare(self, actions, lyapunov) -> None:  # noqa: B027 (a no-op default, not abstract)
        """Precompute whatever depends only on the action grid and the target set, so
        control steps pay only for scoring (called once when a controller is built, on
        every model: callers do not ask whether a model has it). The default does
        nothing."""

    @abstractmethod
    def predict(self, images: np.ndarray, actions: np.ndarray, pile_state=None) -> np.ndarray:
        """Predicted images (A, N, N) after each action; ``images`` is one (N, N) image
        applied to every action, or (A, N, N) aligned with ``actions`` (A, 4)."""

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None) -> np.ndarray:
        """``V(f(image, u))`` for every action row, shape (A,)."""
        actions = np.asarray(actions, dtype=float)
        out = np.empty(len(actions))
        for lo in range(0, len(actions), self.batch_size):
            batch = actions[lo : lo + self.batch_size]
            out[lo : lo + len(batch)] = lyapunov.values(self.predict(image, batch, pile_state))
        return out

    def _broadcast(self, images, actions) -> tuple[np.ndarray, np.ndarray]:
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        images = np.asarray(images, dtype=np.float32)
        n = self.resolution
        if images.shape == (n, n):
            images = np.broadcast_to(images, (len(actions), n, n))
        elif images.shape != (len(actions), n, n):
            raise ValueError(
                f"{self.name}: images must be ({n}, {n}) or ({len(actions)}, {n}, {n}) for "
                f"{len(actions)} actions, got {images.shape}"
            )
        return images, actions

    def __repr__(self) -> str:
        return f"{type(self).__name__}(resolution={self.resolution})"


class IdentityModel(ForesightModel):
    """Predicts that nothing changes: the floor every learned model must beat."""

    name = "identity"

    def predict(self, images, actions, pile_state=None):
        images, _ = self._broadcast(images, actions)
        return np.array(images, dtype=np.float32)

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        return np.full(len(np.asarray(actions).reshape(-1, 4)), lyapunov.value(image))


def describe_sidecar(meta) -> str:
    """What a model's JSON sidecar ``meta`` (its parsed document) describes, in a user's
    words: a DVF-Affine model's bin, another model, or a file that is not a sidecar."""
    meta = meta if isinstance(meta, dict) else {}
    model, fmt = meta.get("model"), meta.get("format")
    if model == "dvf-affine" and "bin" in meta:
        return f"the sidecar of bin {meta['bin']} of a DVF-Affine model"
    if model:
        return f"the sidecar of a {model} model"
    return f"a file of format {fmt!r}" if fmt else "not a model's sidecar"
