"""The oracle: simulate each candidate push on a copy of the true pile.

It is the upper bound every learned model is compared with: it uses the very dynamics of
the closed loop (:func:`pile_drake.core.push_cycle.simulate_cycle`), the same camera and
the same ``V``. Its price is one pile simulation per candidate, so it scores:

- every action whose push rectangle (grown by a piece radius and the bar thickness)
  touches no piece centroid as ``V`` of the current image, exactly: a bar sweeping empty
  board moves nothing while the pile is at rest;
- a random subset of at most ``max_simulated`` of the touching actions by simulation,
  drawn from a generator seeded by ``seed`` and the pile state (so the same state gives
  the same subset in any Context or process);
- the touching actions left out as ``inf`` (never chosen).
"""

from __future__ import annotations

import zlib

import numpy as np

from ..core.actions import points_in_push_rectangles
from ..core.pile import PilePhysics
from ..core.push_cycle import PushCycle, simulate_cycle
from ..core.raster import PileRasterizer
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
    ):
        super().__init__(resolution)
        if max_simulated < 1:
            raise ValueError(f"OracleModel.max_simulated must be >= 1, got {max_simulated}")
        self.physics = physics
        self.cycle = cycle
        self.max_simulated = int(max_simulated)
        self.seed = int(seed)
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

    def simulated_subset(self, pile_state, actions) -> np.ndarray:
        """Indices of the actions the oracle simulates for this state."""
        candidates = np.flatnonzero(self.touching(pile_state, actions))
        if len(candidates) <= self.max_simulated:
            return candidates
        digest = zlib.crc32(np.ascontiguousarray(pile_state).tobytes())
        rng = np.random.default_rng([self.seed, digest])
        return np.sort(rng.choice(candidates, self.max_simulated, replace=False))

    def predict_from_state(self, pile_state, actions) -> np.ndarray:
        """Images (A, N, N) after each action, by simulating it from ``pile_state``."""
        state = self._require_state(pile_state)
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        return np.stack([self._simulate(state, a) for a in actions])

    def _simulate(self, state, action) -> np.ndarray:
        final = simulate_cycle(self.physics, state, action, self.cycle)
        return self.rasterizer.render(self.physics.layout.carrot_poses(final))

    def predict(self, images, actions):
        self._require_state(None)

    def lyapunov_values(self, image, actions, lyapunov, *, pile_state=None):
        state = self._require_state(pile_state)
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        scores = np.full(len(actions), np.inf)
        touching = self.touching(state, actions)
        scores[~touching] = lyapunov.value(image)
        chosen = self.simulated_subset(state, actions)
        if len(chosen):
            scores[chosen] = lyapunov.values(np.stack([self._simulate(state, a) for a in actions[chosen]]))
        return scores
