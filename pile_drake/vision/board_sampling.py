"""A photo resampled onto the board: each plane of B seen on a fine square grid (no Drake).

The pile image counts carrot per board pixel, so the photo is read where the board is,
at the resolution the pile image needs (``supersample`` x N samples per side, 2 mm at the
defaults), whatever the photo's own size: a 4032 x 3024 photo is first reduced by area
averaging to about two photo pixels per sample, then remapped (one ``cv2.remap`` per
plane, lens distortion included in the map). Segmentation then works on a few hundred
thousand samples, not twelve million pixels.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..pile.board import Board, check_resolution

#: photo pixels kept per fine sample when the photo is reduced before remapping
PIXELS_PER_SAMPLE = 2.0


def fine_grid_points(board: Board, fine: int) -> np.ndarray:
    """(fine, fine, 2) board points (m) of the fine grid's cell centres, row 0 the far
    (+y) edge, column 0 the -x edge (the Board convention)."""
    s = board.side / fine
    c = -board.half + (np.arange(fine) + 0.5) * s
    x, y = np.meshgrid(c, -c)
    return np.stack([x, y], axis=-1)


class BoardSampler:
    """The photo of one calibration read on the planes ``heights`` (m) of B.

    ``calibration``: a :class:`~pile_drake.vision.calibration.BoardCalibration` (its planes,
    lens and image size). ``sample(rgb)`` returns ``{z: (fine, fine, 3) uint8}`` and the
    mask of samples that fall inside the photo."""

    def __init__(self, calibration, resolution: int = 32, supersample: int = 8, heights=(0.0,)):
        self.resolution = check_resolution(resolution)
        if not (isinstance(supersample, (int, np.integer)) and 1 <= supersample <= 64):
            raise ValueError(f"supersample must be an integer in [1, 64], got {supersample!r}")
        self.supersample = int(supersample)
        self.fine = self.resolution * self.supersample
        self.calibration = calibration
        self.heights = tuple(float(z) for z in heights)
        width, height = calibration.image_size
        points = fine_grid_points(calibration.board, self.fine).reshape(-1, 2)
        pixels = {z: calibration.project(points, z).reshape(self.fine, self.fine, 2) for z in self.heights}
        # Reduce the photo so that a sample spans about PIXELS_PER_SAMPLE photo pixels.
        span = np.linalg.norm(np.diff(pixels[self.heights[0]], axis=1), axis=-1)
        per_sample = float(np.median(span))
        self.scale = min(1.0, PIXELS_PER_SAMPLE / per_sample) if per_sample > 0 else 1.0
        self.reduced_size = (max(1, round(width * self.scale)), max(1, round(height * self.scale)))
        sx, sy = self.reduced_size[0] / width, self.reduced_size[1] / height
        self._maps = {}
        self.inside = np.ones((self.fine, self.fine), bool)
        for z, uv in pixels.items():
            u = (uv[..., 0] + 0.5) * sx - 0.5  # pixel centres at integers, in the reduced photo
            v = (uv[..., 1] + 0.5) * sy - 0.5
            self.inside &= (uv[..., 0] >= -0.5) & (uv[..., 0] <= width - 0.5)
            self.inside &= (uv[..., 1] >= -0.5) & (uv[..., 1] <= height - 0.5)
            self._maps[z] = cv2.convertMaps(u.astype(np.float32), v.astype(np.float32), cv2.CV_16SC2)
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * calibration.board.half
        self.board_corners_px = calibration.project(corners, 0.0)

    def reduce(self, rgb: np.ndarray) -> np.ndarray:
        """The photo at the sampler's reduced size (area averaging)."""
        rgb = np.ascontiguousarray(np.asarray(rgb)[..., :3])
        if self.scale >= 1.0:
            return rgb
        return cv2.resize(rgb, self.reduced_size, interpolation=cv2.INTER_AREA)

    def sample(self, rgb: np.ndarray) -> dict[float, np.ndarray]:
        """``{z: (fine, fine, 3) uint8}``: the photo seen on each plane; samples outside
        the photo are black (``inside`` says which)."""
        reduced = self.reduce(rgb)
        return {
            z: cv2.remap(reduced, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
            for z, (m1, m2) in self._maps.items()
        }

    def sees_whole_board(self, width: int, height: int) -> bool:
        u, v = self.board_corners_px.T
        return bool(np.all((u >= 0) & (u <= width - 1) & (v >= 0) & (v <= height - 1)) and self.inside.all())
