"""Every frame checked against the markers: a camera that moved is followed, or refused
(no Drake).

The markers are in every photo, so each one re-measures the board's planes: with three or
more markers visible the calibration is refitted from them (the lens and the focal length
stay the stored ones; only the pose changes), and the result says how far the board
would have been misread with the stored calibration. With one or two the motion is only
measured, and refused above a limit; with none (the arm over them) the stored calibration
is the fallback. A sheet turned since the calibration is refused, never followed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .calibration import BoardCalibration, CalibrationError
from .calibration_checks import default_rms_limit, robot_side_turn
from .camera_fit import fit_planes
from .marker_detection import as_gray, find_markers
from .marker_layout import CORNER_SIGNS

#: the camera motion (mm on the board) refused when too few markers are seen to follow it
DEFAULT_MAX_MOTION_MM = 5.0
#: markers a camera is followed on: two (both on one side of the board) leave the far
#: side's points a centimetre off, three span the board
MIN_MARKERS_TO_FOLLOW = 3


@dataclass(frozen=True)
class CameraCheck:
    """How one frame's markers agreed with the stored calibration. ``moved_mm``: the
    largest displacement of the board's corners between the stored calibration and this
    frame's (None when no marker was seen); ``followed``: this frame's own fit was used."""

    markers_found: tuple[int, ...]
    followed: bool
    moved_mm: float | None
    rms_px: float | None

    def to_dict(self) -> dict:
        return {
            "markers_found": list(self.markers_found),
            "followed": self.followed,
            "moved_mm": None if self.moved_mm is None else round(self.moved_mm, 3),
            "rms_px": None if self.rms_px is None else round(self.rms_px, 3),
        }

    def summary(self) -> str:
        if self.followed:
            return f"camera followed on {len(self.markers_found)} markers (moved {self.moved_mm:.1f} mm)"
        if not self.markers_found:
            return "markers hidden: the stored calibration is used"
        return f"{len(self.markers_found)} marker(s) seen, moved {self.moved_mm:.1f} mm: the stored calibration is used"


def board_motion_mm(before: BoardCalibration, after: BoardCalibration) -> float:
    """Largest distance (mm) between where ``before`` and ``after`` put the board's corners
    (read through ``before`` at the pixels where ``after`` sees them)."""
    corners = CORNER_SIGNS * before.board.half
    moved = before.to_board(after.project(corners))
    return 1000.0 * float(np.linalg.norm(moved - corners, axis=1).max())


def follow_markers(
    calibration: BoardCalibration, image, max_motion_mm: float = DEFAULT_MAX_MOTION_MM, found: dict | None = None
) -> tuple[BoardCalibration, CameraCheck]:
    """This frame's calibration and how it was checked. ValueError when the camera moved
    more than ``max_motion_mm`` with too few markers visible to follow it, or when the
    sheet was turned since the calibration."""
    layout = calibration.layout
    if found is None:
        found = find_markers(as_gray(image), layout)
    ids = tuple(int(i) for i in layout.ids if i in found)
    if not ids:
        return calibration, CameraCheck((), False, None, None)
    truth = calibration.marker_points()
    board_xy = np.concatenate([truth[i] for i in ids])
    pixels = np.concatenate([found[i] for i in ids])
    m = calibration.marker_height
    seen = calibration.to_board(pixels, m)
    moved = 1000.0 * float(np.linalg.norm(seen - board_xy, axis=1).max())

    def stored(why: str, rms=None):
        if moved > max_motion_mm:
            raise ValueError(
                f"the camera moved: marker{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))} "
                f"{'are' if len(ids) > 1 else 'is'} {moved:.1f} mm from where the calibration sees "
                f"{'them' if len(ids) > 1 else 'it'}, and {why} (limit {max_motion_mm:g} mm); uncover the "
                f"markers or recalibrate"
            )
        return calibration, CameraCheck(ids, False, moved, rms)

    if len(ids) < MIN_MARKERS_TO_FOLLOW:
        return stored(f"only {len(ids)} of the 4 markers {'is' if len(ids) == 1 else 'are'} visible to follow it")
    pose_known = calibration.intrinsics_source in ("given", "estimated")
    fit = fit_planes(board_xy, pixels, m, calibration.camera_matrix, calibration.distortion, pose_known)
    width, height = calibration.image_size
    if fit.rms_px > default_rms_limit(width, height):
        # a marker half under the arm is detected off: the visible ones do not fit one board
        return stored(f"the visible markers do not fit one board ({fit.rms_px:.1f} px RMS)", fit.rms_px)
    if robot_side_turn(fit.planes, calibration.robot_side) != robot_side_turn(
        calibration.planes, calibration.robot_side
    ):
        raise CalibrationError("the marker sheet was turned since the calibration: lay it back and recalibrate", found)
    followed = calibration.with_planes(fit.planes, board_pose=fit.board_pose, rms_px=fit.rms_px, max_px=fit.max_px)
    return followed, CameraCheck(ids, True, board_motion_mm(calibration, followed), fit.rms_px)
