"""Push actions u = (x, y, theta, l), the push rectangle they sweep, and the action grid.

A push starts with the bar centre at (x, y) in B and moves along theta (from +x,
counter-clockwise) for l metres; the bar is perpendicular to the push direction. The
controller searches a fixed grid of these, the same grid for every foresight model.
"""

from dataclasses import dataclass, field

import numpy as np

from ..util.config import Range, Validated
from .board import Board

ACTION_FIELDS = ("x", "y", "theta", "l")


def validate_action(action, board: Board) -> np.ndarray:
    """Return ``action`` as a float array of 4, or raise ValueError naming the bad field.

    Rejected: a wrong length, a NaN or infinite field, a zero or negative push length,
    a start point off the board.
    """
    u = np.asarray(action, dtype=float)
    if u.shape != (4,):
        raise ValueError(f"an action has 4 fields (x, y, theta, l), got shape {u.shape}")
    for name, value in zip(ACTION_FIELDS, u):
        if not np.isfinite(value):
            raise ValueError(f"action field '{name}' is {value} (must be finite)")
    if u[3] <= 0:
        raise ValueError(f"action field 'l' (push length) must be positive, got {u[3]!r} m")
    for name, value in zip(("x", "y"), u[:2]):
        if abs(value) > board.half:
            raise ValueError(
                f"action field '{name}' = {value:.4f} m puts the push start off the board "
                f"(|{name}| must be <= {board.half:.4f} m)"
            )
    return u


def validate_actions(actions, board: Board) -> np.ndarray:
    """Vectorised :func:`validate_action` for an (A, 4) array."""
    arr = np.asarray(actions, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"actions must have shape (A, 4), got {arr.shape}")
    bad = ~np.all(np.isfinite(arr), axis=1) | (arr[:, 3] <= 0) | np.any(np.abs(arr[:, :2]) > board.half, axis=1)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        try:
            validate_action(arr[i], board)
        except ValueError as err:
            raise ValueError(f"action {i}: {err}") from None
    return arr


def without_action(allowed: np.ndarray, actions: np.ndarray, action) -> np.ndarray:
    """A copy of the 0/1 mask ``allowed`` over the grid ``actions`` (A, 4) with ``action``
    (wherever it occurs in the grid) taken out: a push the arm found it cannot reach."""
    out = np.array(allowed, dtype=float)
    out[np.all(np.isclose(actions, np.asarray(action, dtype=float), atol=1e-9), axis=1)] = 0.0
    return out


def effective_length(action, board: Board, bar_width: float, margin: float) -> float:
    """The push length the bar can travel before either end of it comes within
    ``margin`` of the rim; the push is cut short there so no piece is crushed against
    the wall. Models see the commanded action; the executed push is this clipped one."""
    x, y, theta, length = (float(v) for v in action)
    d = np.array([np.cos(theta), np.sin(theta)])
    n = np.array([-d[1], d[0]]) * 0.5 * bar_width
    lim = board.half - margin
    s_max = length
    for end in (np.array([x, y]) + n, np.array([x, y]) - n):
        for k in range(2):
            if abs(d[k]) < 1e-12:
                continue
            bound = lim if d[k] > 0 else -lim
            s = (bound - end[k]) / d[k]
            s_max = min(s_max, max(s, 0.0))
    return float(s_max)


def push_rectangle(action, bar_width: float) -> np.ndarray:
    """The four corners (4, 2) in B of the area the bar sweeps, counter-clockwise."""
    x, y, theta, length = (float(v) for v in action)
    d = np.array([np.cos(theta), np.sin(theta)])
    n = np.array([-d[1], d[0]]) * 0.5 * bar_width
    p0 = np.array([x, y])
    p1 = p0 + length * d
    return np.array([p0 - n, p1 - n, p1 + n, p0 + n])


def points_in_push_rectangles(
    points: np.ndarray, actions: np.ndarray, bar_width: float, pad: float = 0.0
) -> np.ndarray:
    """(A, P) boolean: whether each point lies in each action's push rectangle grown by
    ``pad`` on every side. Vectorised over actions and points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    acts = np.asarray(actions, dtype=float).reshape(-1, 4)
    c, s = np.cos(acts[:, 2])[:, None], np.sin(acts[:, 2])[:, None]
    dx = pts[None, :, 0] - acts[:, 0:1]
    dy = pts[None, :, 1] - acts[:, 1:2]
    along = c * dx + s * dy
    across = -s * dx + c * dy
    return (along >= -pad) & (along <= acts[:, 3:4] + pad) & (np.abs(across) <= 0.5 * bar_width + pad)


@dataclass
class ActionGridSpec(Validated):
    """The discrete action set: start points on a ``positions`` x ``positions`` lattice
    spanning ``[-extent, extent]`` in x and y, ``headings`` equally spaced push
    directions, and the push lengths (m). The default, 9 x 9 x 8 x 5 = 3,240 actions,
    covers a 0.5 m board with starts 6 cm apart, the outer ones 1 cm from the rim, and lengths 4-20 cm (5 bins, as in the
    paper)."""

    positions: int = 9
    extent: float = 0.24
    headings: int = 8
    lengths: list[float] = field(default_factory=lambda: [0.04, 0.08, 0.12, 0.16, 0.20])

    RANGES = {
        "positions": Range(1, 201),
        "extent": Range(0.0, 5.0),
        "headings": Range(1, 360),
        "lengths": Range(0.0, 10.0, lo_open=True),  # each push length
    }

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (also run after YAML loading)."""
        super().validate()
        if not 1 <= len(self.lengths) <= 100:
            raise ValueError(f"ActionGridSpec.lengths must hold 1 to 100 push lengths, got {self.lengths!r}")
        if self.positions**2 * self.headings * len(self.lengths) > 1_000_000:
            raise ValueError(
                f"ActionGridSpec: {self.positions} x {self.positions} x {self.headings} x "
                f"{len(self.lengths)} actions is more than the 1,000,000 a grid may hold"
            )

    def build(self, board: Board) -> np.ndarray:
        """All actions as an (A, 4) array, ordered by (x, y, theta, length)."""
        if self.extent > board.half:
            raise ValueError(f"ActionGridSpec.extent {self.extent} m reaches off a board of half-side {board.half} m")
        xs = np.linspace(-self.extent, self.extent, self.positions) if self.positions > 1 else np.zeros(1)
        ths = np.arange(self.headings) * (2 * np.pi / self.headings)
        grid = np.stack(np.meshgrid(xs, xs, ths, np.asarray(self.lengths), indexing="ij"), axis=-1)
        return grid.reshape(-1, 4)

    def length_bin(self, lengths) -> np.ndarray:
        """Index of the nearest push-length bin for each length."""
        return nearest_length_bin(lengths, self.lengths)


def nearest_length_bin(lengths, bin_lengths) -> np.ndarray:
    """Index into ``bin_lengths`` of the bin nearest to each of ``lengths`` (any shape;
    ties go to the shorter bin): how a switched model picks the matrix, network or front
    depth for a push, and how datasets are split by push length."""
    bins = np.asarray(bin_lengths, dtype=float)
    return np.argmin(np.abs(np.asarray(lengths, dtype=float)[..., None] - bins), axis=-1)
