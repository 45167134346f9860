"""From a calibrated camera's photo to the N x N pile image, checked at every step (no Drake).

One :class:`PhotoPerception` per calibrated camera. Each photo is

1. **checked** (:func:`check_photo`): a colour uint8 image of the calibration's size, not
   greyscale;
2. **measured against the markers** (:mod:`pile_drake.vision.camera_following`): a camera
   that moved is followed, or refused;
3. **read on the board** (:class:`~pile_drake.vision.board_sampling.BoardSampler`): the
   carrots' top plane and the board's, lens distortion included;
4. **segmented** (:mod:`pile_drake.vision.segmentation`): the footprint on the fine grid,
   averaged to N x N (the fraction of each pixel's area seen as carrot, the raster
   camera's convention); refused when implausible (the board passing as carrot, or the
   mass jumping between frames by more than ``max_mass_change``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .board_sampling import BoardSampler
from .calibration import BoardCalibration
from .camera_following import DEFAULT_MAX_MOTION_MM, CameraCheck, follow_markers
from .marker_detection import as_gray
from .segmentation import MAX_CARROT_FRACTION, BoardBackground, SegmentationReport, segment

#: the change of carrot mass between consecutive frames refused (a fraction of the last)
DEFAULT_MAX_MASS_CHANGE = 0.3


def check_photo(rgb, calibration: BoardCalibration) -> np.ndarray:
    """The (H, W, 3) uint8 view of a colour photo of the calibration's size, or a
    one-line ValueError saying what is wrong with it."""
    arr = np.asarray(rgb)
    if arr.dtype != np.uint8:
        raise ValueError(f"the photo must be 8-bit (uint8), got {arr.dtype}")
    if arr.ndim == 2 or (arr.ndim == 3 and arr.shape[2] == 1):
        raise ValueError("the photo is greyscale: carrots are found by their colour, take a colour photo")
    if arr.ndim != 3 or arr.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 3|4) colour photo, got shape {arr.shape}")
    calibration.check_image(arr.shape[1], arr.shape[0])
    rgb3 = arr[..., :3]
    step = max(1, min(rgb3.shape[:2]) // 256)
    probe = rgb3[::step, ::step].astype(np.int16)
    if np.abs(probe[..., 0] - probe[..., 1]).max() <= 2 and np.abs(probe[..., 1] - probe[..., 2]).max() <= 2:
        raise ValueError("the photo is greyscale (its three channels are equal): carrots are found by their colour")
    return rgb3


@dataclass
class PerceivedPhoto:
    """One photo as the perception saw it: the pile image, the calibration used for it,
    the camera's check and the segmentation's report."""

    image: np.ndarray  # (N, N) float32
    calibration: BoardCalibration
    camera: CameraCheck
    segmentation: SegmentationReport
    footprint: np.ndarray  # (fine, fine) bool, on the carrots' top plane

    @property
    def carrot_area_m2(self) -> float:
        n = self.image.shape[0]
        return float(self.image.sum()) * (self.calibration.board_side / n) ** 2

    def to_dict(self) -> dict:
        return {
            "carrot_mass": round(float(self.image.sum()), 4),
            "carrot_area_m2": round(self.carrot_area_m2, 7),
            "camera": self.camera.to_dict(),
            "segmentation": self.segmentation.to_dict(),
        }


class PhotoPerception:
    """The pile images of one calibrated camera: ``perception(rgb)`` is the (N, N) pile
    image, ``perception.perceive(rgb)`` the :class:`PerceivedPhoto` with its checks.

    ``follow``: re-measure the camera on each photo's markers (off: the stored
    calibration always, e.g. for frames rendered by a camera that cannot move).
    ``max_mass_change``: the fraction by which the carrot mass may change between
    consecutive photos (None: unchecked)."""

    def __init__(
        self,
        calibration: BoardCalibration,
        resolution: int = 32,
        supersample: int = 8,
        follow: bool = True,
        max_motion_mm: float = DEFAULT_MAX_MOTION_MM,
        max_mass_change: float | None = None,
    ):
        self.calibration = calibration
        self.resolution = int(resolution)
        self.supersample = int(supersample)
        self.follow = follow
        self.max_motion_mm = float(max_motion_mm)
        self.max_mass_change = max_mass_change
        self.background = None if calibration.background is None else BoardBackground.from_dict(calibration.background)
        self._sampler = self._sampler_for(calibration)
        self._last_mass = None

    @property
    def board(self):
        return self.calibration.board

    @property
    def board_corners_px(self) -> np.ndarray:
        return self._sampler.board_corners_px

    def sees_whole_board(self, width: int, height: int) -> bool:
        return self._sampler.sees_whole_board(width, height)

    def _sampler_for(self, calibration: BoardCalibration) -> BoardSampler:
        heights = (calibration.carrot_height,)
        return BoardSampler(calibration, self.resolution, self.supersample, heights)

    def __call__(self, rgb) -> np.ndarray:
        return self.perceive(rgb).image

    def perceive(self, rgb) -> PerceivedPhoto:
        """The pile image of ``rgb`` and how it was obtained; ValueError (one line) for a
        photo that must not be used."""
        rgb = check_photo(rgb, self.calibration)
        calibration, camera = self.calibration, CameraCheck((), False, None, None)
        sampler = self._sampler
        if self.follow:
            calibration, camera = follow_markers(self.calibration, as_gray(rgb), self.max_motion_mm)
            if camera.followed:
                sampler = self._sampler_for(calibration)
        planes = sampler.sample(rgb)
        top = calibration.carrot_height
        mask, report = segment(planes, self.background, top, split_sides=top > 0)
        if not report.plausible:
            raise ValueError(
                f"{100 * report.carrot_fraction:.0f}% of the board is seen as carrot (more than "
                f"{100 * MAX_CARROT_FRACTION:.0f}%): the board's colour passes as carrot; calibrate with an "
                f"empty-board photo (pile-drake calibrate --empty-board) and check the overlay"
            )
        n, k = self.resolution, self.supersample
        image = (mask & sampler.inside).astype(np.float32).reshape(n, k, n, k).mean(axis=(1, 3))
        mass = float(image.sum())
        if self.max_mass_change is not None and self._last_mass is not None and self._last_mass > 0:
            change = abs(mass - self._last_mass) / self._last_mass
            if change > self.max_mass_change:
                raise ValueError(
                    f"the carrot mass seen changed by {100 * change:.0f}% since the last frame "
                    f"({self._last_mass:.1f} -> {mass:.1f} pixels, limit {100 * self.max_mass_change:.0f}%): "
                    f"something covers the board or the light changed"
                )
        self._last_mass = mass
        return PerceivedPhoto(image, calibration, camera, report, mask)


def pile_image_converter(calibration: BoardCalibration, resolution: int = 32, supersample: int = 8, **options):
    """The :class:`PhotoPerception` of a calibration (the name older code calls it by)."""
    return PhotoPerception(calibration, resolution, supersample, **options)
