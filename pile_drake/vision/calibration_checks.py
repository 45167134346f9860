"""The gates a board calibration passes before it is used, each refusing with the number
and the likely cause (no Drake).

- **Reprojection** (:func:`check_reprojection`): the markers' corners must fit the board's
  planes to within a limit scaled to the image (:func:`default_rms_limit`). Above it,
  the cause is looked for: one marker glued back turned (its corners fit once
  cyclically shifted), or marker sizes that are not the printed ones (the ratio of the
  markers' outer to inner corners).
- **Which edge faces the robot** (:func:`robot_side_turn`): the sheet's robot edge must
  appear at the image edge where the camera sees the robot; a sheet laid a quarter or
  half turn off is refused (or corrected, by the caller's choice), never used turned.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..pile.board import Board
from .marker_layout import MarkerLayout, marker_corners

#: the reprojection error (px RMS) refused, per pixel of the image's diagonal: 1.6 px at
#: 1280 x 960, 5 px at 4032 x 3024, where sharp markers fit to a few tenths
RMS_LIMIT_PER_DIAGONAL = 0.001
MIN_RMS_LIMIT_PX = 1.0


class CalibrationError(ValueError):
    """A calibration that must not be used: the message says why. ``found`` holds the
    markers that were detected (id -> (4, 2) pixels), so that an overlay can still show
    them."""

    def __init__(self, message: str, found: dict | None = None):
        super().__init__(message)
        self.found = dict(found or {})


_SIDE_ANGLE = {"right": 0.0, "bottom": 90.0, "left": 180.0, "top": -90.0}  # image angles, v down


def default_rms_limit(width: int, height: int) -> float:
    """The reprojection error (px RMS) above which a calibration is refused."""
    return max(MIN_RMS_LIMIT_PX, RMS_LIMIT_PER_DIAGONAL * float(np.hypot(width, height)))


def check_reprojection(fit, layout: MarkerLayout, board: Board, found: dict, limit_px: float, marker_height: float):
    """Raise CalibrationError when ``fit`` (a :class:`~pile_drake.vision.calibration.PlaneFit`
    of the layout's 16 corners, in the layout's id order) is off by more than
    ``limit_px`` RMS, naming the likely cause."""
    if fit.rms_px <= limit_px:
        return
    cause = _turned_marker(layout, board, found) or _marker_size_mismatch(layout, board, found)
    raise CalibrationError(
        f"the markers fit the board's plane to {fit.rms_px:.1f} px RMS ({fit.max_px:.1f} px max), "
        f"more than the {limit_px:.1f} px allowed for this image: {cause}",
        found,
    )


def _homography_rms(board_xy, pixels) -> float:
    H, _ = cv2.findHomography(np.asarray(board_xy, np.float64), np.asarray(pixels, np.float64), 0)
    if H is None:
        return float("inf")
    p = cv2.perspectiveTransform(np.asarray(board_xy, np.float64).reshape(-1, 1, 2), H).reshape(-1, 2)
    return float(np.sqrt(np.mean(np.sum((p - pixels) ** 2, axis=1))))


def _turned_marker(layout: MarkerLayout, board: Board, found: dict) -> str | None:
    """'marker k is turned ...' when one marker's corners fit only cyclically shifted."""
    truth = marker_corners(layout, board)
    ids = [int(i) for i in layout.ids]
    board_xy = np.concatenate([truth[i] for i in ids])
    base = _homography_rms(board_xy, np.concatenate([found[i] for i in ids]))
    best = None
    for marker in ids:
        for shift in (1, 2, 3):
            pixels = np.concatenate([np.roll(found[i], -shift, axis=0) if i == marker else found[i] for i in ids])
            rms = _homography_rms(board_xy, pixels)
            if rms < 0.25 * base and (best is None or rms < best[0]):
                best = (rms, marker, shift)
    if best is None:
        return None
    _, marker, shift = best
    turn = {1: "a quarter turn", 2: "half a turn", 3: "a quarter turn"}[shift]
    return (
        f"marker {marker} is turned {turn} on the sheet (its corners fit only rotated); "
        f"glue it back upright, its top edge towards the board's far (+y) side"
    )


def _marker_size_mismatch(layout: MarkerLayout, board: Board, found: dict) -> str:
    """The likely cause of a bad fit without a turned marker: sizes that are not the
    printed ones. The fit fixes only the ratio of the markers' outer to inner corner
    distances from the centre (a common scale is the camera's distance), so the marker
    side that fits best is given for the layout's gap."""
    ids = [int(i) for i in layout.ids]
    pixels = np.concatenate([found[i] for i in ids])
    inner = board.half + layout.gap

    def rms(side):
        trial = MarkerLayout(layout.dictionary, list(layout.ids), float(side), layout.gap)
        truth = marker_corners(trial, board)
        return _homography_rms(np.concatenate([truth[i] for i in ids]), pixels)

    sides = np.linspace(0.2, 3.0, 57) * layout.marker_side
    errors = [rms(s) for s in sides]
    k = int(np.argmin(errors))
    lo, hi = sides[max(k - 1, 0)], sides[min(k + 1, len(sides) - 1)]
    for _ in range(30):  # golden-section refinement of the best marker side
        a, b = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
        lo, hi = (lo, b) if rms(a) < rms(b) else (a, hi)
    side = 0.5 * (lo + hi)
    if abs(side - layout.marker_side) > 0.03 * layout.marker_side and rms(side) < 0.5 * errors[0]:
        return (
            f"the markers fit as {1000 * side:.0f} mm wide with a {1000 * layout.gap:.0f} mm gap "
            f"({1000 * (inner + side):.0f} mm from the centre), not {1000 * layout.marker_side:.0f} mm: "
            f"measure the printed black square and pass --marker-side (and --gap)"
        )
    return (
        "likely a marker glued back turned, a wrong --marker-side or --gap, a sheet printed "
        "at another scale, or a sheet that is not flat"
    )


def robot_side_turn(planes, robot_side: str) -> int:
    """Quarter turns (0-3) between the image edge the sheet's robot edge (-y of B)
    faces and ``robot_side``; 0 for "any"."""
    if robot_side == "any":
        return 0
    centre, towards_robot = planes.project(np.array([[0.0, 0.0], [0.0, -0.05]]))
    d = towards_robot - centre
    angle = np.degrees(np.arctan2(d[1], d[0]))
    return int(np.round(((angle - _SIDE_ANGLE[robot_side]) % 360.0) / 90.0)) % 4


def robot_edge_in_image(planes) -> str:
    """The image edge the sheet's robot edge (-y of B) faces."""
    centre, towards_robot = planes.project(np.array([[0.0, 0.0], [0.0, -0.05]]))
    d = towards_robot - centre
    angle = np.degrees(np.arctan2(d[1], d[0]))
    return min(_SIDE_ANGLE, key=lambda side: abs((angle - _SIDE_ANGLE[side] + 180.0) % 360.0 - 180.0))


def turned_sheet_message(planes, turn: int, robot_side: str) -> str:
    """Why a calibration with the sheet turned is refused, and the ways out."""
    how = "half a turn" if turn == 2 else "a quarter turn"
    return (
        f"the sheet lies turned {how}: its ROBOT SIDE arrow points to the image's {robot_edge_in_image(planes)} "
        f"edge, but the robot is at the image's {robot_side} edge; turn the sheet so the arrow points at the "
        f"robot, or pass --robot-side (where the camera sees the robot) or --turned-sheet correct"
    )
