"""The empty board's colour, measured once at calibration (no Drake).

A photo of the empty board from the calibrated camera is read on the board's top plane
and summarised per place (:class:`~pile_drake.vision.segmentation.BoardBackground`), so
that the segmentation compares each sample with the board as it looks there (wood grain,
a stain, the light's falloff) rather than with a fixed colour range.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .board_sampling import BoardSampler
from .calibration import BoardCalibration
from .camera_following import follow_markers
from .marker_detection import as_gray
from .segmentation import BoardBackground, carrot_samples, chroma_and_hue, chroma_threshold, lab

#: an empty-board photo with more than this fraction of orange samples has carrots on it
MAX_EMPTY_BOARD_CARROT = 0.02


def with_background(calibration: BoardCalibration, empty_rgb) -> BoardCalibration:
    """``calibration`` with the background of an empty-board photo (same camera, same
    size; the camera is followed on its markers). ValueError for a photo of another size
    or one that shows carrots."""
    from .pile_perception import check_photo

    empty_rgb = check_photo(empty_rgb, calibration)
    seen, _ = follow_markers(calibration, as_gray(empty_rgb), max_motion_mm=np.inf)
    samples = BoardSampler(seen, 32, 8, (0.0,)).sample(empty_rgb)[0.0]
    background = BoardBackground.from_samples(samples)
    # against the board's median, not the per-place background the carrots would be part of
    c, _ = chroma_and_hue(lab(samples))
    orange = carrot_samples(samples, float(np.median(c)), chroma_threshold(np.zeros(1), background.spread))
    if orange.mean() > MAX_EMPTY_BOARD_CARROT:
        raise ValueError(
            f"--empty-board: {100 * orange.mean():.1f}% of the board looks like carrot in the empty-board photo; "
            f"take it with the board empty"
        )
    return dataclasses.replace(calibration, background=background.to_dict())
