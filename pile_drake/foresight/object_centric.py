"""The object-centric transport model: pixels as particles, pushed into a box ahead of the bar.

Every pixel with carrot mass is a particle at its pixel centre, weighted by its value. A
push moves the particles inside its push rectangle to a small uniform distribution right in
front of the rectangle (``front_depth`` deep along the push, the bar's width across) and
leaves the others; the rim clamps what would land off the board. The model scores the
*particle* Lyapunov function directly, no image synthesised: with a fixed set of
quasi-random sample points standing for the uniform distribution, the expected ``V`` of
an action is

    V(u) = (sum_out m d(p) + (sum_in m) * mean_s d(q_s(u))) / sum m

so the whole grid is scored with one (A, P) membership test and an (A, S) distance
lookup. ``front_depth`` (one per push-length bin) is fitted from push-frame pairs: the depth
ahead of the rectangle's front edge that holds 90% of the mass that appeared there (the
thresholded image difference of the paper's justification figure). ``predict`` renders
the particles (the moved ones drawn from the distribution with a seeded generator) for
display and for the prediction-error table.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from ..pile.actions import nearest_length_bin, points_in_push_rectangles
from ..pile.board import Board
from ..util.files import atomic_write_json, format_file, format_path, read_json
from .base import ForesightModel
from .push_frame import bilinear_splat, push_frame_batch

FORMAT = "pile_drake.object_centric/1"


class ObjectCentricModel(ForesightModel):
    name = "object-centric"

    def __init__(
        self,
        lengths,
        front_depths,
        board: Board = Board(),
        resolution: int = 32,
        bar_width: float = 0.08,
        samples: int = 32,
        seed: int = 0,
        threshold: float = 1e-3,
        metadata: dict | None = None,
    ):
        super().__init__(resolution)
        self.lengths = np.asarray(lengths, dtype=float)
        self.front_depths = np.asarray(front_depths, dtype=float)
        if self.lengths.shape != self.front_depths.shape or np.any(self.front_depths <= 0):
            raise ValueError("front_depths must be positive, one per push length")
        self.board = board
        self.bar_width = float(bar_width)
        self.threshold = float(threshold)
        self.seed = int(seed)
        self.metadata = dict(metadata or {})
        # Quasi-random (2-D Halton, from its second point: the first is the corner) points
        # in the unit square: a deterministic, even stand-in for the uniform distribution.
        from scipy.stats import qmc  # scipy.stats takes ~1 s to import: only when a model is built

        halton = qmc.Halton(d=2, scramble=False)
        halton.fast_forward(1)
        self._unit = halton.random(samples)
        x, y = board.pixel_centers(resolution)
        self._centers = np.stack([x.ravel(), y.ravel()], axis=1)

    def depth(self, lengths) -> np.ndarray:
        return self.front_depths[nearest_length_bin(lengths, self.lengths)]

    def front_points(self, actions, unit=None) -> np.ndarray:
        """(A, S, 2) points of each action's front distribution, clamped onto the board."""
        a = np.asarray(actions, dtype=float).reshape(-1, 4)
        unit = self._unit if unit is None else unit
        d = np.stack([np.cos(a[:, 2]), np.sin(a[:, 2])], axis=1)
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1)
        along = a[:, 3:4] + unit[None, :, 0] * self.depth(a[:, 3])[:, None]
        across = (unit[None, :, 1] - 0.5) * self.bar_width
        pts = a[:, None, :2] + along[..., None] * d[:, None, :] + across[..., None] * nrm[:, None, :]
        lim = self.board.half - 1e-6
        return np.clip(pts, -lim, lim)

    def particles(self, image) -> tuple[np.ndarray, np.ndarray]:
        flat = np.asarray(image, dtype=float).ravel()
        keep = flat > self.threshold
        return self._centers[keep], flat[keep]

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        xy, m = self.particles(image)
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        total = m.sum()
        if total <= 0:
            return np.full(len(actions), np.inf)
        d = lyapunov.target.distance_at(xy, lyapunov.p)
        inside = points_in_push_rectangles(xy, actions, self.bar_width)
        m_in = inside @ m
        d_in = inside @ (m * d)
        front = self.front_points(actions)
        d_front = lyapunov.target.distance_at(front.reshape(-1, 2), lyapunov.p).reshape(front.shape[:2]).mean(axis=1)
        return (np.dot(m, d) - d_in + m_in * d_front) / total

    def predict(self, images, actions, pile_state=None):
        images, actions = self._broadcast(images, actions)
        n = self.resolution
        out = np.empty((len(actions), n, n), np.float32)
        for i, (img, a) in enumerate(zip(images, actions)):
            xy, m = self.particles(img)
            inside = points_in_push_rectangles(xy, a[None], self.bar_width)[0]
            rng = np.random.default_rng([self.seed, zlib.crc32(np.ascontiguousarray(a).tobytes())])
            moved = xy.copy()
            if inside.any():
                moved[inside] = self.front_points(a[None], rng.uniform(size=(int(inside.sum()), 2)))[0]
            out[i] = (bilinear_splat(self.board.to_pixel(moved, n), n) @ m).reshape(n, n)
        return out

    # -- fitting and files -----------------------------------------------------------
    @staticmethod
    def fit(
        arrays: dict,
        lengths,
        board: Board = Board(),
        bar_width: float = 0.08,
        threshold: float = 0.1,
        quantile: float = 0.9,
        **kwargs,
    ) -> ObjectCentricModel:
        """Fit the front depth of every length bin from push-frame pairs."""
        n = arrays["before"].shape[-1]
        px = board.side / n
        lengths = np.asarray(lengths, dtype=float)
        bins = nearest_length_bin(arrays["action"][:, 3], lengths)
        cols = (np.arange(n) + 0.5) * px - board.half  # push-frame x of every column (m)
        rows = board.half - (np.arange(n) + 0.5) * px
        depths = []
        for b, length in enumerate(lengths):
            idx = np.flatnonzero(bins == b)
            X = push_frame_batch(arrays["before"][idx], arrays["action"][idx], board).reshape(-1, n, n)
            Y = push_frame_batch(arrays["after"][idx], arrays["action"][idx], board).reshape(-1, n, n)
            gain = np.clip(Y - X, 0, None) * ((Y - X) > threshold)
            ahead = cols[None, :] - 0.5 * length  # distance past the front edge
            lateral = np.abs(rows)[:, None] <= 0.5 * bar_width + px
            weight = (gain * (lateral & (ahead > -px))[None]).sum(axis=0)
            dist = np.broadcast_to(np.clip(ahead, 0, None), (n, n))
            order = np.argsort(dist.ravel())
            cum = np.cumsum(weight.ravel()[order])
            depth = dist.ravel()[order][np.searchsorted(cum, quantile * cum[-1])] if cum[-1] > 0 else px
            depths.append(float(max(depth, px)))
        meta = {"fitted_from": int(len(bins)), "threshold": threshold, "quantile": quantile}
        return ObjectCentricModel(lengths, depths, board, n, bar_width, metadata=meta, **kwargs)

    def save(self, path) -> Path:
        path = format_path(path, ".json")
        doc = {
            **self.metadata,
            "format": FORMAT,
            "model": "object-centric transport",
            "resolution": self.resolution,
            "board_side": self.board.side,
            "push_lengths": self.lengths.tolist(),
            "front_depths": self.front_depths.tolist(),
            "bar_width": self.bar_width,
            "seed": self.seed,
        }
        return atomic_write_json(path, doc)

    @staticmethod
    def load(path, resolution: int | None = None, board: Board | None = None) -> ObjectCentricModel:
        path = format_file(path, ".json", "object-centric model")
        doc = read_json(path, "object-centric model", FORMAT)
        if board is not None and abs(doc["board_side"] - board.side) > 1e-9:
            raise ValueError(
                f"model {str(path)!r} was fitted on a {doc['board_side']} m board, but the board is {board.side} m"
            )
        n = int(resolution or doc["resolution"])
        return ObjectCentricModel(
            doc["push_lengths"],
            doc["front_depths"],
            Board(doc["board_side"]),
            n,
            doc["bar_width"],
            seed=doc.get("seed", 0),
            metadata=doc,
        )
