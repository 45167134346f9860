"""One decision from one photo: the Lyapunov-greedy push for the pile a calibrated camera
sees, for users who move their robot some other way (``pile-drake plan``).

The photo becomes the N x N pile image through the measured board homography
(:mod:`pile_drake.vision.calibration`), the foresight model scores the action grid, and the
chosen push is returned in board coordinates and in the photo's pixels, with the
predicted image and ``V``; :func:`overlay` draws it and the target on the photo.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..control.greedy import greedy_action
from ..foresight.registry import make_model
from ..pile.actions import ActionGridSpec, push_rectangle
from ..pile.params import PileParams
from ..task.lyapunov import LyapunovFunction
from ..task.targets import make_target
from ..vision.calibration import BoardCalibration
from ..vision.overlays import calibration_overlay, pen
from ..vision.pile_perception import PerceivedPhoto, PhotoPerception
from .results import finite_or_none


@dataclass
class PhotoPlan:
    """The chosen push for one photo (SI units in board frame B; pixels in the photo)."""

    action: np.ndarray
    rectangle_board: np.ndarray  # (4, 2) corners of the push rectangle, m
    rectangle_pixels: np.ndarray  # (4, 2) the same in the photo, pixels (u, v)
    image: np.ndarray  # (N, N) pile image seen
    predicted_image: np.ndarray
    value: float  # V of the pile image
    predicted_value: float  # V of the prediction for the chosen push
    perceived: PerceivedPhoto  # how the photo was read: the calibration used, the camera's check, the segmentation

    @property
    def calibration(self) -> BoardCalibration:
        return self.perceived.calibration

    def push_ends(self) -> np.ndarray:
        """(2, 2) board points (m) where the bar's centre starts and ends the push."""
        x, y, theta, length = (float(v) for v in self.action)
        return np.array([[x, y], [x + length * np.cos(theta), y + length * np.sin(theta)]])

    def to_dict(self, model: str, target: str) -> dict:
        x, y, theta, length = (float(v) for v in self.action)
        start, end = self.calibration.project(self.push_ends())
        return {
            "model": model,
            "target": target,
            "resolution": int(self.image.shape[0]),
            "action": {"x": x, "y": y, "theta": theta, "l": length},
            "push_start_pixel": start.tolist(),
            "push_end_pixel": end.tolist(),
            "push_rectangle_board": self.rectangle_board.tolist(),
            "push_rectangle_pixels": self.rectangle_pixels.tolist(),
            "V": finite_or_none(self.value),
            "predicted_V": finite_or_none(self.predicted_value),
            "pile_image": np.round(self.image, 5).tolist(),
            "predicted_image": np.round(self.predicted_image, 5).tolist(),
            **self.perceived.to_dict(),
        }


def plan_from_photo(
    rgb: np.ndarray,
    calibration: BoardCalibration,
    model_name: str = "linear",
    target: str = "square",
    resolution: int = 32,
    bar_width: float | None = None,
    grid: ActionGridSpec = ActionGridSpec(),
    max_motion_mm: float = 5.0,
) -> PhotoPlan:
    """The greedy push for the pile in ``rgb`` (an (H, W, 3) uint8 RGB photo of the
    calibration's size) over ``grid``, with a bar ``bar_width`` wide (default the
    simulated pile's). ValueError, before any scoring, for a model that needs the true
    pile (the oracle), a photo of another size, or a photo in which no carrot is seen."""
    bar_width = PileParams().bar_width if bar_width is None else bar_width
    if model_name == "oracle":
        raise ValueError("the oracle needs the true pile, which a photo does not give; choose a learned model")
    board = calibration.board
    perceived = PhotoPerception(calibration, resolution, max_motion_mm=max_motion_mm).perceive(rgb)
    image, calibration = perceived.image, perceived.calibration
    lyapunov = LyapunovFunction(make_target(target, board), resolution)
    value = lyapunov.value(image)
    if not np.isfinite(value):
        raise ValueError("no carrot is seen in the photo (check the lighting and the carrot colour range)")
    model = make_model(model_name, board=board, resolution=resolution)
    actions = grid.build(board)
    model.prepare(actions, lyapunov)
    choice = greedy_action(model, image, actions, lyapunov)
    rectangle = push_rectangle(choice.action, bar_width)
    return PhotoPlan(
        choice.action,
        rectangle,
        calibration.project(rectangle),
        image,
        model.predict(image, choice.action[None])[0],
        value,
        choice.predicted_value,
        perceived,
    )


def overlay(rgb: np.ndarray, plan: PhotoPlan, target: str) -> np.ndarray:
    """The photo with what was counted as carrot (magenta), the board (green), the
    target's outline (blue), the push rectangle (green) and an arrow along the push, as
    an RGB uint8 image; lines and text scale with the photo."""
    calibration = plan.calibration
    camera = plan.perceived.camera
    out = calibration_overlay(
        rgb,
        perceived=plan.perceived,
        lines=[
            f"V {plan.value:.4f} m -> predicted {plan.predicted_value:.4f} m",
            f"carrot mass {plan.image.sum():.1f} px; {camera.summary()}",
        ],
    )
    p = pen(out)
    mask = make_target(target, calibration.board).fine_mask.astype(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    for contour in contours:
        board_pts = calibration.board.to_board(contour[:, 0, :].astype(float) + 0.5, mask.shape[0])
        pixels = np.round(calibration.project(board_pts)).astype(np.int32)
        cv2.polylines(out, [pixels], True, (30, 90, 230), p.thickness, cv2.LINE_AA)
    cv2.polylines(
        out, [np.round(plan.rectangle_pixels).astype(np.int32)], True, (30, 200, 60), p.thickness, cv2.LINE_AA
    )
    start, end = (tuple(int(round(v)) for v in q) for q in calibration.project(plan.push_ends()))
    cv2.arrowedLine(out, start, end, (30, 200, 60), p.thickness, cv2.LINE_AA, tipLength=0.2)
    return out
