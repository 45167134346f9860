"""From a colour photograph of the board to the N x N pile image (no Drake).

Two steps, each a well-kept OpenCV operation:

1. **Colour threshold** (:func:`carrot_mask`): a pixel shows carrot when its hue is
   orange, its saturation high and it is not black. Saturation, unlike brightness, does
   not change when a face is shaded, so lit tops and shaded sides of a piece both pass;
   the board (pale wood), the rim (brown, saturation ~0.55), the pusher and the arm
   (greys) do not. With the renderer's light straight down
   (:func:`pile_drake.arm.camera.add_renderer`) the pieces' vertical sides are dark and
   fail the brightness bound, so only their tops, the footprint, count.
2. **Board homography** (:func:`board_to_pixel_homography`): the plane ``z = h`` of the
   board frame B seen by a pinhole camera (intrinsics ``K``, pose ``X_CB`` of B in the
   camera's optical frame C: x right, y down, z forward) maps to pixels by the 3 x 3
   homography ``K [r1 r2 h r3 + t]``. The mask is warped onto a fine board grid
   (``supersample`` x N per side) and averaged down to N x N, so each pixel holds the
   fraction of its area seen as carrot: the convention of the raster camera. Any camera
   pose that sees the board works, not only straight down.

``h`` should be the carrots' top-face height: that is the surface the camera sees.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..pile.board import Board, check_resolution
from ..util.config import Range, Validated


@dataclass(frozen=True)
class CarrotColor(Validated):
    """HSV bounds (hue in degrees, saturation and value in [0, 1]) of carrot pixels."""

    hue_min: float = 8.0
    hue_max: float = 45.0
    saturation_min: float = 0.75
    value_min: float = 0.45

    RANGES = {
        "hue_min": Range(0.0, 360.0),
        "hue_max": Range(0.0, 360.0),
        "saturation_min": Range(0.0, 1.0),
        "value_min": Range(0.0, 1.0),
    }

    def validate(self) -> None:
        super().validate()
        if self.hue_min > self.hue_max:
            raise ValueError(f"CarrotColor.hue_min {self.hue_min} is above hue_max {self.hue_max}")


def carrot_mask(rgb: np.ndarray, color: CarrotColor = CarrotColor()) -> np.ndarray:
    """(H, W) float32 mask, 1 where the (H, W, 3 or 4) uint8 image shows carrot."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] not in (3, 4) or rgb.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3|4) uint8 colour image, got shape {rgb.shape} dtype {rgb.dtype}")
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb[..., :3]), cv2.COLOR_RGB2HSV)  # H in [0, 180), S, V in [0, 255]
    h = hsv[..., 0].astype(np.float32) * 2.0
    s = hsv[..., 1].astype(np.float32) / 255.0
    v = hsv[..., 2].astype(np.float32) / 255.0
    keep = (h >= color.hue_min) & (h <= color.hue_max) & (s >= color.saturation_min) & (v >= color.value_min)
    return keep.astype(np.float32)


def intrinsic_matrix(width: int, height: int, fov_y: float) -> np.ndarray:
    """K of a pinhole camera with square pixels, principal point at the image centre and
    pixel centres at integer coordinates (Drake's ``CameraInfo(width, height, fov_y)``)."""
    f = 0.5 * height / np.tan(0.5 * fov_y)
    return np.array([[f, 0.0, 0.5 * width - 0.5], [0.0, f, 0.5 * height - 0.5], [0.0, 0.0, 1.0]])


def board_to_pixel_homography(K: np.ndarray, X_CB: np.ndarray, plane_height: float = 0.0) -> np.ndarray:
    """3 x 3 ``H`` with ``[u, v, 1] ~ H [x, y, 1]`` for points (x, y, plane_height) of B.

    ``X_CB`` is the 4 x 4 pose of the board frame in the camera's optical frame."""
    X_CB = np.asarray(X_CB, dtype=float)
    R, t = X_CB[:3, :3], X_CB[:3, 3]
    return np.asarray(K, dtype=float) @ np.column_stack([R[:, 0], R[:, 1], plane_height * R[:, 2] + t])


class PileImageFromRgb:
    """Turns colour images of one fixed camera into N x N pile images.

    The fine-grid-to-camera map is built once; each call is a colour threshold, one
    ``cv2.warpPerspective`` and a block mean (~1 ms at 480 x 480)."""

    def __init__(
        self,
        K,
        X_CB,
        board: Board = Board(),
        resolution: int = 32,
        plane_height: float = 0.015,
        supersample: int = 8,
        color: CarrotColor = CarrotColor(),
    ):
        self._setup(board_to_pixel_homography(K, X_CB, plane_height), board, resolution, supersample, color)

    @classmethod
    def from_homography(
        cls, H, board: Board = Board(), resolution: int = 32, supersample: int = 8, color: CarrotColor = CarrotColor()
    ) -> PileImageFromRgb:
        """The converter of a measured board-to-pixel homography ``H`` (e.g. from markers,
        :mod:`pile_drake.vision.calibration`) instead of a camera model. ``H`` may have either
        sign (a fitted one is defined up to scale): it is oriented so that the board lies
        in front of the camera."""
        H = np.asarray(H, dtype=float)
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * board.half
        depths = (np.column_stack([corners, np.ones(4)]) @ H.T)[:, 2]
        converter = cls.__new__(cls)
        converter._setup(H * np.sign(depths.mean()), board, resolution, supersample, color)
        return converter

    def _setup(self, H, board: Board, resolution: int, supersample: int, color: CarrotColor) -> None:
        self.board = board
        self.resolution = check_resolution(resolution)
        self.supersample = int(supersample)
        self.color = color
        fine = self.resolution * self.supersample
        s = board.side / fine
        # Fine-grid pixel (col, row), centres at integers, to board (x, y): the Board convention.
        fine_to_board = np.array([[s, 0.0, -board.half + 0.5 * s], [0.0, -s, board.half - 0.5 * s], [0.0, 0.0, 1.0]])
        self.H = np.asarray(H, dtype=float)
        self._fine_to_pixel = self.H @ fine_to_board
        self._fine = fine
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * board.half
        self.board_corners_px = self.project(corners)
        # Depth of the corners along the optical axis: negative when behind the camera.
        self._corner_depths = (np.column_stack([corners, np.ones(4)]) @ self.H.T)[:, 2]

    def project(self, xy: np.ndarray) -> np.ndarray:
        """Camera pixel coordinates (u, v) of board points (..., 2) on the plane."""
        xy = np.asarray(xy, dtype=float)
        p = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1) @ self.H.T
        return p[..., :2] / p[..., 2:3]

    def sees_whole_board(self, width: int, height: int) -> bool:
        u, v = self.board_corners_px.T
        return bool(
            np.all(self._corner_depths > 0) and np.all((u >= 0) & (u <= width - 1) & (v >= 0) & (v <= height - 1))
        )

    def __call__(self, rgb: np.ndarray) -> np.ndarray:
        mask = carrot_mask(rgb, self.color)
        fine = cv2.warpPerspective(
            mask,
            self._fine_to_pixel,
            (self._fine, self._fine),
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0.0,
        )
        n, k = self.resolution, self.supersample
        return fine.reshape(n, k, n, k).mean(axis=(1, 3)).astype(np.float32)
