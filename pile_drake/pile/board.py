"""The cutting board and the one place where pixels and board coordinates meet.

Board frame B: origin at the board centre, x to the right, y away from the robot.
Images are (N, N) arrays indexed ``[row, col]``; row 0 is the far (+y) edge and col 0
the -x edge, so an image reads like a top-down photograph of the board.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Board:
    """A square board of side ``side`` metres centred on the origin of B."""

    side: float = 0.5

    def __post_init__(self):
        if not (np.isfinite(self.side) and self.side > 0):
            raise ValueError(f"Board.side must be a positive number of metres, got {self.side!r}")

    @property
    def half(self) -> float:
        return 0.5 * self.side

    def pixel_size(self, resolution: int) -> float:
        """Edge length (m) of one pixel of an ``resolution`` x ``resolution`` image."""
        return self.side / check_resolution(resolution)

    def pixel_centers(self, resolution: int) -> tuple[np.ndarray, np.ndarray]:
        """Board coordinates (x, y) of every pixel centre, each of shape (N, N)."""
        n = check_resolution(resolution)
        s = self.side / n
        cols = -self.half + (np.arange(n) + 0.5) * s
        rows = self.half - (np.arange(n) + 0.5) * s
        x, y = np.meshgrid(cols, rows)
        return x, y

    def to_pixel(self, xy: np.ndarray, resolution: int) -> np.ndarray:
        """Continuous pixel coordinates (col, row) of board points ``xy`` (..., 2).

        Pixel (r, c) covers [c, c+1) x [r, r+1) in these coordinates, so its centre is at
        (c + 0.5, r + 0.5). This is the convention cv2 uses for polygon fills and warps.
        """
        n = check_resolution(resolution)
        xy = np.asarray(xy, dtype=float)
        scale = n / self.side
        col = (xy[..., 0] + self.half) * scale
        row = (self.half - xy[..., 1]) * scale
        return np.stack([col, row], axis=-1)

    def to_board(self, colrow: np.ndarray, resolution: int) -> np.ndarray:
        """Inverse of :meth:`to_pixel`."""
        n = check_resolution(resolution)
        colrow = np.asarray(colrow, dtype=float)
        s = self.side / n
        x = colrow[..., 0] * s - self.half
        y = self.half - colrow[..., 1] * s
        return np.stack([x, y], axis=-1)

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points ``xy`` (..., 2) lie on the board, at least ``margin`` from the rim."""
        xy = np.asarray(xy, dtype=float)
        lim = self.half - margin
        return np.all(np.abs(xy) <= lim, axis=-1)


def check_resolution(resolution) -> int:
    """Validate an image resolution N and return it as an int."""
    if isinstance(resolution, bool) or int(resolution) != resolution or resolution < 4:
        raise ValueError(f"image resolution must be an integer >= 4, got {resolution!r}")
    return int(resolution)


def check_image(image, resolution: int | None = None, name: str = "image") -> np.ndarray:
    """Return ``image`` as a float array after checking it is a finite square image.

    Raises ValueError naming the problem (shape, resolution, NaN) so that a wrong camera or
    model output is caught where it enters, not deep in a matrix product.
    """
    arr = np.asarray(image)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be a square (N, N) array, got shape {arr.shape}")
    if resolution is not None and arr.shape[0] != resolution:
        raise ValueError(
            f"{name} has resolution {arr.shape[0]}x{arr.shape[1]} but {resolution}x{resolution} was expected"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite pixels")
    return arr
