"""The oracle: simulate each candidate push on a copy of the true pile.

It is the upper bound every learned model is compared with: it uses the very dynamics of
the closed loop (:func:`pile_drake.pile.push_cycle.simulate_cycle`), the same camera and
the same ``V``. Its price is one pile simulation per candidate, so it scores:

- every action whose push rectangle (grown by a piece radius and the bar thickness)
  touches no piece centroid as ``V`` of the current image, exactly: a bar sweeping empty
  board moves nothing while the pile is at rest;
- at most ``max_simulated`` of the touching actions by simulation: with a ``proposal``
  model (the default is the shipped switched-linear one, see
  :func:`pile_drake.foresight.make_model`) the ones it predicts lowest ``V`` for; without
  one a random subset, drawn from a generator seeded by ``seed`` and the pile state (so
  the same state gives the same subset in any Context or process);
- the touching actions left out as ``inf`` (never chosen).

Why a proposal: the grid has 3,240 pushes and a simulation costs ~15 ms, so the oracle
can only afford a few dozen per step. Drawn at random those dozens rarely contain the
best push, and the oracle fell behind the models it should bound. Ranked by the proposal
they contain the proposal's own choice, so each greedy step of the oracle reaches a true
``V`` no higher than the proposal's controller would from the same state: a per-step
upper bound on that controller (not a global one: both are greedy in one step).
"""

from __future__ import annotations

import zlib

import numpy as np

from ..pile.actions import points_in_push_rectangles
from ..pile.push_cycle import PushCycle, simulate_cycle
from ..pile.pymunk_engine import PilePhysics
from ..vision.raster import PileRasterizer
from .base import ForesightModel


class OracleModel(ForesightModel):
    name = "oracle"
    requires_pile_state = True

    def __init__(
        self,
        physics: PilePhysics,
        cycle: PushCycle,
        resolution: int = 32,
        max_simulated: int = 48,
        seed: int = 0,
        proposal: ForesightModel | None = None,
    ):
        super().__init__(resolution)
        if max_simulated < 1:
            raise ValueError(f"OracleModel.max_simulated must be >= 1, got {max_simulated}")
        self.physics = physics
        self.cycle = cycle
        self.max_simulated = int(max_simulated)
        self.seed = int(seed)
        if proposal is not None and (proposal.requires_pile_state or proposal.resolution != resolution):
            raise ValueError(
                f"the oracle's proposal must be an image model at {resolution}x{resolution}, "
                f"got {proposal.name!r} at {proposal.resolution}"
            )
        self.proposal = proposal
        self.rasterizer = PileRasterizer(physics.shapes, physics.params.board, resolution)

    def _require_state(self, pile_state):
        if pile_state is None:
            raise ValueError(
                "the oracle model needs the true pile state (connect the controller's "
                "'pile_state' input); it cannot predict from an image alone"
            )
        state = np.asarray(pile_state, dtype=float)
        self.physics.layout.pieces(state)  # validates the size
        return state

    def touching(self, pile_state, actions) -> np.ndarray:
        """(A,) boolean: whether each push can touch a piece."""
        p = self.physics.params
        xy = self.physics.layout.carrot_poses(pile_state)[:, :2]
        pad = p.carrot_radius + 0.5 * p.bar_thickness
        return points_in_push_rectangles(xy, actions, p.bar_width, pad).any(axis=1)

    def prepare(self, actions, lyapunov) -> None:
        if self.proposal is not None:
            self.proposal.prepare(actions, lyapunov)

    def simulated_subset(self, pile_state, actions, image=None, lyapunov=None) -> np.ndarray:
        """Indices (ascending) of the actions the oracle simulates for this state: the
        ``max_simulated`` touching ones with the lowest proposal ``V`` (ties by index),
        or, without a proposal, a seeded random subset. ``image`` and ``lyapunov`` are
        the proposal's inputs, needed only when there is one."""
        candidates = np.flatnonzero(self.touching(pile_state, actions))
        if len(candidates) <= self.max_simulated:
            return candidates
        if self.proposal is not None:
            if image is None or lyapunov is None:
                raise ValueError("the oracle's proposal ranks candidates from the image: pass image and lyapunov")
            predicted = np.asarray(self.proposal.lyapunov_values(image, actions, lyapunov), dtype=float)[candidates]
            best = np.argsort(predicted, kind="stable")[: self.max_simulated]
            return np.sort(candidates[best])
        digest = zlib.crc32(np.ascontiguousarray(pile_state).tobytes())
        rng = np.random.default_rng([self.seed, digest])
        return np.sort(rng.choice(candidates, self.max_simulated, replace=False))

    def predict(self, images, actions, pile_state=None):
        """Images (A, N, N) after each action, by simulating it from ``pile_state`` (the
        images are not used: the oracle predicts from the true pile)."""
        state = self._require_state(pile_state)
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        return np.stack([self._simulate(state, a) for a in actions])

    def _simulate(self, state, action) -> np.ndarray:
        final = simulate_cycle(self.physics, state, action, self.cycle)
        return self.rasterizer.render(self.physics.layout.carrot_poses(final))

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        state = self._require_state(pile_state)
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        scores = np.full(len(actions), np.inf)
        touching = self.touching(state, actions)
        scores[~touching] = lyapunov.value(image)
        chosen = self.simulated_subset(state, actions, image, lyapunov)
        if len(chosen):
            scores[chosen] = lyapunov.values(np.stack([self._simulate(state, a) for a in actions[chosen]]))
        return scores
