"""The camera that sees the markers: its lens, focal length and pose, fitted to the
16 detected marker corners in one of three ways (no Drake).

1. **given** intrinsics (``pile-drake calibrate-camera``): the corners are undistorted
   and give the pose by PnP (6 unknowns);
2. **estimated**: without intrinsics, the markers alone measure the focal length and the
   first radial distortion coefficient with the pose
   (:func:`~pile_drake.vision.board_camera.self_calibrate`, 8 unknowns from 32 numbers):
   a phone's barrel distortion would otherwise cost 2-4 mm on the board;
3. **homography** (or **assumed**, where the view does not determine the focal length): the
   markers' plane by its 8-dof homography, the focal length from it for the height steps;
   the fallback for images that no pinhole camera with a centred principal point made.

Each says how sure it is: the spread of the focal length and of the board's top points
(mm, one standard deviation) when the corners move by their own residual noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .board_camera import (
    FocalEstimate,
    LensDistortion,
    PlaneHomographies,
    centred_camera_matrix,
    estimate_focal_length,
    self_calibrate,
    solve_board_pose,
)
from .marker_layout import CORNER_SIGNS

#: a phone's main camera (26 mm equivalent): f = 26 / 43.27 of the image diagonal,
#: the focal length assumed where a view straight down does not determine it
ASSUMED_FOCAL_PER_DIAGONAL = 0.6
ASSUMED_FOCAL_RELATIVE_STD = 0.4
#: a focal estimate spread wider than this is no better than the assumption
FOCAL_TRUSTED_RELATIVE_STD = 0.2
#: the camera model (with its lens) is adopted when its corners fit better than this
#: fraction of the homography's RMS: it then explains a distortion the plane cannot;
#: where both fit alike, the homography (exact for a distortion-free pinhole) is kept
CAMERA_MODEL_GAIN = 0.8
#: perturbed fits that measure how sure an estimated camera is
UNCERTAINTY_SAMPLES = 24


@dataclass(frozen=True)
class PlaneFit:
    """The board's planes fitted to detected marker corners, and how well they fit."""

    planes: PlaneHomographies
    rms_px: float
    max_px: float
    residuals_px: np.ndarray  # (n,) per corner, photo pixels
    board_pose: np.ndarray | None
    lens: LensDistortion | None = None

    def photo_pixels(self, xy, z: float) -> np.ndarray:
        """Photo pixels of board points (..., 2) on the plane ``z``."""
        ideal = self.planes.project(xy, z)
        return ideal if self.lens is None else self.lens.distort(ideal)


def fit_planes(board_xy, pixels, marker_height: float, K, distortion, fixed_pose: bool) -> PlaneFit:
    """Planes from marker corners ``board_xy`` (n, 2, on the plane ``marker_height``) seen
    at photo ``pixels`` (n, 2). ``fixed_pose``: the 6-dof pose by PnP (intrinsics known);
    else the marker plane's 8-dof homography, with ``K`` setting the height step."""
    lens = None if distortion is None else LensDistortion(K, distortion)
    ideal = pixels if lens is None else lens.undistort(pixels)
    pose = None
    if fixed_pose:
        # solved on the markers' own plane (z = 0 there, as IPPE wants), then moved to B
        pose = solve_board_pose(np.column_stack([board_xy, np.zeros(len(board_xy))]), ideal, K)
        pose[:3, 3] -= marker_height * pose[:3, 2]
        planes = PlaneHomographies.from_pose(K, pose)
    else:
        H, _ = cv2.findHomography(np.asarray(board_xy, np.float64), np.asarray(ideal, np.float64), 0)
        if H is None or not np.all(np.isfinite(H)):
            raise ValueError("the marker corners do not determine a board homography (are the markers in a line?)")
        # without a camera matrix (a calibration of the single-plane format) one plane only
        planes = PlaneHomographies(H, np.zeros(3)) if K is None else PlaneHomographies.from_plane(H, marker_height, K)
    projected = planes.project(board_xy, marker_height)
    if lens is not None:
        projected = lens.distort(projected)
    err = np.linalg.norm(projected - pixels, axis=1)
    return PlaneFit(planes, float(np.sqrt(np.mean(err**2))), float(err.max()), err, pose, lens)


@dataclass(frozen=True)
class CameraFit:
    """The planes fitted, how (``source``), the camera matrix and distortion used, and how
    sure: ``focal_std_px``, ``uncertainty_mm`` (1 sigma of the board's top points)."""

    fit: PlaneFit
    source: str
    camera_matrix: np.ndarray
    distortion: np.ndarray | None
    focal_std_px: float
    uncertainty_mm: float


def _residual_noise(board_xy, pixels) -> float:
    H, _ = cv2.findHomography(np.asarray(board_xy, np.float64), np.asarray(pixels, np.float64), 0)
    if H is None:
        return 0.1
    p = cv2.perspectiveTransform(np.asarray(board_xy, np.float64).reshape(-1, 1, 2), H).reshape(-1, 2)
    return max(0.1, float(np.sqrt(np.mean(np.sum((p - pixels) ** 2, axis=1)) / 2)))


def _board_points(board_side: float) -> np.ndarray:
    return CORNER_SIGNS * 0.5 * board_side


def _spread_mm(nominal: PlaneFit, models, board_side: float) -> float:
    """1 sigma (mm, the largest over the board's corners) of where ``models`` (each
    (planes, lens)) read the pixels at which ``nominal`` sees the board's top corners."""
    corners = _board_points(board_side)
    pixels = nominal.photo_pixels(corners, 0.0)
    seen = []
    for planes, lens in models:
        ideal = pixels if lens is None else lens.undistort(pixels)
        seen.append(planes.to_board(ideal, 0.0))
    if not seen:
        return float("inf")
    seen = np.asarray(seen)
    return 1000.0 * float(np.sqrt(np.mean(np.sum((seen - corners) ** 2, axis=-1), axis=0)).max())


def fit_board_camera(
    board_xy, pixels, marker_height: float, image_size, limit_px: float, K=None, distortion=None, carrot_height=0.0
) -> CameraFit:
    """The camera of marker corners ``board_xy`` (n, 2, on the plane ``marker_height``)
    seen at photo ``pixels`` (n, 2): with ``K`` (and ``distortion``) given, by PnP; else
    estimated (focal length and k1), falling back to the plane's homography where that
    fits within ``limit_px`` and the camera model does not."""
    board_xy, pixels = np.asarray(board_xy, float), np.asarray(pixels, float)
    width, height = (int(v) for v in image_size)
    board_side = 2.0 * float(np.abs(board_xy).max())  # only sets where uncertainty is measured
    if K is not None:
        return CameraFit(
            fit_planes(board_xy, pixels, marker_height, K, distortion, True), "given", K, distortion, 0.0, 0.0
        )
    noise = _residual_noise(board_xy, pixels)
    centre = ((width - 1) / 2, (height - 1) / 2)
    estimate = estimate_focal_length(board_xy, pixels, centre, noise)
    diagonal = float(np.hypot(width, height))
    guess = estimate.focal_px if np.isfinite(estimate.focal_px) else ASSUMED_FOCAL_PER_DIAGONAL * diagonal
    camera = self_calibrate(board_xy, pixels, marker_height, (width, height), guess)
    if camera is not None:
        fit = fit_planes(board_xy, pixels, marker_height, camera.camera_matrix, camera.distortion, True)
        if fit.rms_px <= limit_px and fit.rms_px <= CAMERA_MODEL_GAIN * np.sqrt(2.0) * noise:
            noise = max(0.1, fit.rms_px / np.sqrt(2.0))  # the camera model's own residual, per coordinate
            rng = np.random.default_rng(0)
            models, focals = [], []
            for _ in range(UNCERTAINTY_SAMPLES):
                s = self_calibrate(
                    board_xy, pixels + rng.normal(0, noise, pixels.shape), marker_height, (width, height), guess
                )
                if s is not None:
                    models.append(
                        (
                            PlaneHomographies.from_pose(s.camera_matrix, s.X_CB),
                            LensDistortion(s.camera_matrix, s.distortion),
                        )
                    )
                    focals.append(s.camera_matrix[0, 0])
            focal_std = float(np.std(focals)) if focals else float("inf")
            return CameraFit(
                fit,
                "estimated",
                camera.camera_matrix,
                camera.distortion,
                focal_std,
                _spread_mm(fit, models, board_side),
            )
    # the homography of the markers' plane, with a focal length for the height steps
    if np.isfinite(estimate.focal_px) and estimate.relative_std < FOCAL_TRUSTED_RELATIVE_STD:
        source = "homography"
    else:
        source = "assumed"
        estimate = FocalEstimate(guess, ASSUMED_FOCAL_RELATIVE_STD * guess)
    Kf = centred_camera_matrix(estimate.focal_px, width, height)
    fit = fit_planes(board_xy, pixels, marker_height, Kf, None, False)
    others = []
    for sign in (-1.0, 1.0):
        K2 = centred_camera_matrix(estimate.focal_px + sign * estimate.std_px, width, height)
        if K2[0, 0] > 0:
            others.append((fit_planes(board_xy, pixels, marker_height, K2, None, False).planes, None))
    heights_differ = abs(marker_height) > 1e-12 or abs(carrot_height) > 1e-12
    spread = _spread_mm(fit, others, board_side) if heights_differ else 0.0
    return CameraFit(fit, source, Kf, None, float(estimate.std_px), spread)
