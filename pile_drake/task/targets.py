"""Target sets S_d on the board, and their p-norm distance maps.

A target is held as a fine boolean mask over the whole board (``FINE`` cells a side,
0.5 mm on the default board). Distances are exact grid distances on that fine mask from
scipy's distance transforms (Euclidean for p = 2, taxicab for p = 1, chessboard for
p = inf), so one mechanism serves the analytic shapes and arbitrary mask images alike.

Built-in shapes (sizes for the 0.5 m board, scaled by ``scale``), all centred on the board:

- ``square``: side 0.2 m (the default target)
- ``circle``: diameter 0.22 m
- ``pentagon``: circumradius 0.125 m, one vertex towards +y
- ``L``: a 0.24 m L with 0.1 m wide arms, corner at the -x, -y side
- ``ring``: outer radius 0.14 m, inner radius 0.07 m

:func:`fill_scale` sizes a shape to a pile: the scale at which the pile's carrots cover a
stated fraction of the target's area (a 200-piece pile, 0.043 m^2 of carrot, cannot fit
in the 0.04 m^2 default square).

Anything else is read as the path of a mask image (PNG, ...): a square greyscale image
stretched over the whole board, pixels >= 128 being the target. It may have any square
size; a non-square image, an unreadable file or an image with no target pixel raises
``ValueError`` (``FileNotFoundError`` for a missing file).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from ..pile.board import Board, check_resolution
from ..util.files import missing_file_message

FINE = 1000
SHAPES = ("square", "circle", "pentagon", "L", "ring")
NORMS = (1, 2, np.inf)


def _check_norm(p) -> float:
    p = float(p)
    if p not in NORMS:
        raise ValueError(f"distance norm p must be 1, 2 or inf, got {p!r}")
    return p


def _shape_contains(name: str, x: np.ndarray, y: np.ndarray, s: float) -> np.ndarray:
    if name == "square":
        return (np.abs(x) <= 0.1 * s) & (np.abs(y) <= 0.1 * s)
    if name == "circle":
        return np.hypot(x, y) <= 0.11 * s
    if name == "pentagon":
        r = 0.125 * s
        inside = np.ones_like(x, dtype=bool)
        apothem = r * np.cos(np.pi / 5)
        for k in range(5):
            # Edge normals point between vertices; vertex 0 points to +y.
            a = np.pi / 2 + np.pi / 5 + 2 * np.pi * k / 5
            inside &= x * np.cos(a) + y * np.sin(a) <= apothem
        return inside
    if name == "L":
        lo, hi, w = -0.12 * s, 0.12 * s, 0.1 * s
        box = (x >= lo) & (x <= hi) & (y >= lo) & (y <= hi)
        return box & ((x <= lo + w) | (y <= lo + w))
    if name == "ring":
        r = np.hypot(x, y)
        return (r <= 0.14 * s) & (r >= 0.07 * s)
    raise AssertionError(name)


class TargetSet:
    """A region of the board that the pile must be pushed into."""

    def __init__(self, fine_mask: np.ndarray, board: Board, name: str):
        mask = np.asarray(fine_mask, dtype=bool)
        if mask.ndim != 2 or mask.shape[0] != mask.shape[1]:
            raise ValueError(f"target mask must be square (it covers the whole board), got shape {mask.shape}")
        if not mask.any():
            raise ValueError(f"target '{name}' has no target pixel: nothing to push the pile into")
        if mask.shape[0] != FINE:
            mask = cv2.resize(mask.astype(np.uint8), (FINE, FINE), interpolation=cv2.INTER_NEAREST) > 0
        self.fine_mask = mask
        self.board = board
        self.name = name
        self._distance_cache: dict[float, np.ndarray] = {}

    # -- construction ------------------------------------------------------------------
    @staticmethod
    def shape(name: str, board: Board = Board(), scale: float = 1.0) -> TargetSet:
        if name not in SHAPES:
            raise ValueError(f"unknown target shape {name!r}; built-in shapes are {', '.join(SHAPES)}")
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"target scale must be positive, got {scale!r}")
        x, y = board.pixel_centers(FINE)
        s = scale * board.side / 0.5
        return TargetSet(_shape_contains(name, x, y, s), board, name)

    @staticmethod
    def from_mask(mask: np.ndarray, board: Board = Board(), name: str = "mask") -> TargetSet:
        """Target from a boolean (or 0/1) square array stretched over the whole board."""
        mask = np.asarray(mask) > 0
        if mask.ndim == 2 and mask.shape[0] == mask.shape[1] and mask.all():
            raise ValueError(
                f"target '{name}' covers the whole board: every pile is already inside it (V is 0 everywhere), "
                f"nothing to push"
            )
        return TargetSet(mask, board, name)

    @staticmethod
    def from_image_file(path, board: Board = Board()) -> TargetSet:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(missing_file_message("target mask image", path, path))
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise ValueError(f"target mask {str(path)!r} is not a readable image")
        if img.shape[0] != img.shape[1]:
            raise ValueError(
                f"target mask {str(path)!r} is {img.shape[1]}x{img.shape[0]} pixels; it must be "
                "square since it is stretched over the whole (square) board"
            )
        return TargetSet.from_mask(img >= 128, board, name=path.stem)

    # -- distances ---------------------------------------------------------------------
    def fine_distance(self, p=2) -> np.ndarray:
        """(FINE, FINE) distance (m) from every fine cell centre to the target."""
        p = _check_norm(p)
        if p not in self._distance_cache:
            outside = ~self.fine_mask
            if p == 2:
                d = ndimage.distance_transform_edt(outside)
            else:
                metric = "taxicab" if p == 1 else "chessboard"
                d = ndimage.distance_transform_cdt(outside, metric=metric).astype(float)
            self._distance_cache[p] = d * (self.board.side / FINE)
        return self._distance_cache[p]

    def _fine_index(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        colrow = np.floor(self.board.to_pixel(xy, FINE)).astype(int)
        colrow = np.clip(colrow, 0, FINE - 1)
        return colrow[..., 1], colrow[..., 0]

    def distance_at(self, xy: np.ndarray, p=2) -> np.ndarray:
        """p-norm distance (m) from board points ``xy`` (..., 2) to the target."""
        r, c = self._fine_index(np.asarray(xy, dtype=float))
        return self.fine_distance(p)[r, c]

    def contains(self, xy: np.ndarray) -> np.ndarray:
        r, c = self._fine_index(np.asarray(xy, dtype=float))
        return self.fine_mask[r, c]

    def distance_map(self, resolution: int, p=2) -> np.ndarray:
        """``D``: (N, N) distance (m) from each pixel centre to the target, 0 inside."""
        n = check_resolution(resolution)
        x, y = self.board.pixel_centers(n)
        return self.distance_at(np.stack([x, y], axis=-1), p)

    def mask(self, resolution: int) -> np.ndarray:
        """(N, N) boolean: pixels whose centre lies in the target."""
        n = check_resolution(resolution)
        x, y = self.board.pixel_centers(n)
        return self.contains(np.stack([x, y], axis=-1))


def make_target(spec: str, board: Board = Board(), scale: float = 1.0) -> TargetSet:
    """A built-in shape by name, else a mask image by path (see the module docstring)."""
    spec = str(spec)
    if spec in SHAPES:
        return _shape_cached(spec, board, float(scale))
    looks_like_path = any(sep in spec for sep in ("/", "\\")) or Path(spec).suffix != ""
    if looks_like_path:
        return TargetSet.from_image_file(spec, board)
    raise ValueError(f"unknown target {spec!r}: use one of {', '.join(SHAPES)} or the path of a square mask image")


def fill_scale(name: str, carrot_area: float, fill: float, board: Board = Board()) -> float:
    """The scale of shape ``name`` at which ``carrot_area`` (m^2) is ``fill`` of the
    target's area. Raises ValueError if that target does not fit on the board."""
    if name not in SHAPES:
        raise ValueError(f"a target sized to the pile must be a built-in shape ({', '.join(SHAPES)}), got {name!r}")
    if not 0.0 < fill <= 1.0:
        raise ValueError(f"target fill must be in (0, 1], got {fill!r}")
    board_area = board.side**2
    unit = _shape_cached(name, board, 1.0).fine_mask.mean() * board_area
    scale = float(np.sqrt(carrot_area / (fill * unit)))
    # A shape that reaches past the board is clipped: its area falls short of s^2 times
    # the unit shape's.
    if (
        not np.isfinite(scale)
        or _shape_cached(name, board, scale).fine_mask.mean() * board_area < 0.99 * scale**2 * unit
    ):
        raise ValueError(
            f"a {name} target holding {carrot_area:.4f} m^2 of carrot at fill {fill:g} (scale {scale:.2f}) "
            f"does not fit on the {board.side:g} m board"
        )
    return scale


@lru_cache(maxsize=16)
def _shape_cached(name: str, board: Board, scale: float) -> TargetSet:
    # Shapes are immutable functions of their arguments; their distance maps are worth
    # computing once per process (a mask file is re-read, since it may change on disk).
    return TargetSet.shape(name, board, scale)
