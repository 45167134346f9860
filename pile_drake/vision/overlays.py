"""What the perception saw, drawn on the photo to check by eye (no Drake).

Lines and text scale with the image (:func:`pen`), so an overlay of a 4032 x 3024 photo
reads like one of 640 x 480. Everything board-side is projected through the calibration,
lens included, so a misplaced line is a misplaced calibration.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .marker_layout import CORNER_SIGNS

BOARD_COLOUR = (40, 220, 40)
CARROT_COLOUR = (230, 20, 230)
MARKER_COLOUR = (255, 200, 0)


@dataclass(frozen=True)
class Pen:
    """Line thickness (px) and font scale for an image of a given size."""

    thickness: int
    font_scale: float

    def text(self, image, text: str, origin, colour=(20, 20, 20)) -> None:
        """``text`` at ``origin`` with a white halo, readable on any background."""
        org = tuple(int(round(v)) for v in origin)
        font = cv2.FONT_HERSHEY_SIMPLEX
        cv2.putText(image, text, org, font, self.font_scale, (255, 255, 255), 3 * self.thickness, cv2.LINE_AA)
        cv2.putText(image, text, org, font, self.font_scale, colour, self.thickness, cv2.LINE_AA)

    @property
    def line_height(self) -> int:
        return int(round(32 * self.font_scale))


def pen(image) -> Pen:
    """The pen of an image: 2 px lines and 0.6 text at 800 px, in proportion above."""
    size = max(np.asarray(image).shape[:2])
    return Pen(max(1, int(round(size / 400))), max(0.4, size / 1333))


def board_outline(calibration, z: float = 0.0, points_per_edge: int = 16) -> np.ndarray:
    """(k, 2) photo pixels of the board's outline on the plane ``z``, densely sampled so
    that lens distortion bends it as it bends the board's real edges."""
    corners = CORNER_SIGNS * calibration.board.half
    t = np.linspace(0.0, 1.0, points_per_edge, endpoint=False)[:, None]
    edges = [a + t * (b - a) for a, b in zip(corners, np.roll(corners, -1, axis=0))]
    return calibration.project(np.concatenate(edges), z)


def draw_markers(out: np.ndarray, found: dict, p: Pen) -> None:
    """The detected markers' outlines and ids."""
    for marker_id, corners in found.items():
        pts = np.round(np.asarray(corners)).astype(np.int32)
        cv2.polylines(out, [pts], True, MARKER_COLOUR, p.thickness, cv2.LINE_AA)
        p.text(out, str(marker_id), pts.mean(axis=0), MARKER_COLOUR)


def draw_footprint(out: np.ndarray, calibration, footprint: np.ndarray, z: float) -> None:
    """The samples counted as carrot (a (fine, fine) mask on the plane ``z``) tinted
    magenta on the photo."""
    fine = footprint.shape[0]
    contours, _ = cv2.findContours(footprint.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    polys = []
    for contour in contours:
        board_pts = calibration.board.to_board(contour[:, 0, :].astype(float) + 0.5, fine)
        polys.append(np.round(calibration.project(board_pts, z)).astype(np.int32))
    if polys:
        tint = out.copy()
        cv2.fillPoly(tint, polys, CARROT_COLOUR, cv2.LINE_AA)
        cv2.addWeighted(tint, 0.55, out, 0.45, 0.0, dst=out)


def calibration_overlay(rgb, calibration=None, found: dict | None = None, perceived=None, lines=()) -> np.ndarray:
    """The photo with what the calibration sees: the board's outline (green) where the
    calibration puts its top, the markers found (with ids), the carrot footprint counted
    (magenta, from ``perceived``, a :class:`~pile_drake.vision.pile_perception.PerceivedPhoto`)
    and ``lines`` of text. With ``calibration`` None (a failed calibration), the markers
    found alone. RGB uint8, the photo's size."""
    out = np.ascontiguousarray(np.asarray(rgb)[..., :3]).copy()
    p = pen(out)
    if perceived is not None:
        draw_footprint(out, perceived.calibration, perceived.footprint, perceived.calibration.carrot_height)
        calibration = perceived.calibration
    if calibration is not None:
        outline = np.round(board_outline(calibration)).astype(np.int32)
        cv2.polylines(out, [outline], True, BOARD_COLOUR, p.thickness, cv2.LINE_AA)
        robot_edge = calibration.project(np.array([[0.0, -calibration.board.half * 0.85]]))[0]
        p.text(out, "robot side", robot_edge, BOARD_COLOUR)
    draw_markers(out, found or {}, p)
    for k, line in enumerate(lines):
        p.text(out, line, (p.line_height // 2, p.line_height * (k + 1)))
    return out
