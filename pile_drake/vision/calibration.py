"""Camera-to-board calibration from the image itself, with four ArUco markers (no Drake).

A real camera's pose is not known to the millimetre, and a board that is nudged moves
under a fixed camera. So instead of ``K`` and ``X_CB`` (:mod:`pile_drake.vision.photo`),
the board-plane homography is measured from every photo that shows four printed markers:

- **Layout** (:class:`MarkerLayout`): one marker diagonally beyond each corner of the
  board's square, ``gap`` metres out from both edges, so a carrot on the board never
  covers one and the pusher rarely does. Drawn upright (the marker's top edge faces +y of
  board frame B), so the marker's own corner order (top-left, top-right, bottom-right,
  bottom-left) is a fixed order of board points.
- **Sheet** (:func:`marker_sheet`): the board area and the markers at true scale, to print
  and lay under (or cut out and glue beside) the board.
- **Calibration** (:func:`calibrate`): the 16 detected marker corners and their board
  coordinates give the 3 x 3 board-to-pixel homography by least squares
  (``cv2.findHomography``), with its reprojection error, in the convention of
  :func:`pile_drake.vision.photo.board_to_pixel_homography` (pixel centres at integer
  coordinates, ``[u, v, 1] ~ H [x, y, 1]`` for points of the plane z = 0 of B).
- **Pile image** (:func:`pile_image_converter`): the colour-threshold-and-warp of
  :class:`~pile_drake.vision.photo.PileImageFromRgb`, built from that homography.

The markers lie on the board plane, so the homography is exact for z = 0; the carrots'
top faces (~15 mm up) are seen slightly displaced in an oblique view (parallax), which a
homography of the board plane alone cannot correct.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..pile.board import Board
from .marker_detection import as_gray, find_markers
from .marker_layout import CORNER_SIGNS, MarkerLayout, marker_corners
from .photo import CarrotColor, PileImageFromRgb, board_to_pixel_homography

CALIBRATION_FORMAT = "pile_drake.board_calibration"


@dataclass(frozen=True)
class BoardCalibration:
    """A measured board-to-pixel homography of one camera.

    ``homography``: 3 x 3, ``[u, v, 1] ~ H [x, y, 1]`` for points (x, y) of the board plane
    z = 0 of B (pixel centres at integer coordinates). ``image_size``: (width, height) of
    the photo it was measured in. ``marker_ids``: the markers used. ``rms_px``,
    ``max_px``: reprojection error of their corners (pixels).

    With the camera's intrinsics (``camera_matrix``), the calibration also holds the
    board's pose in the camera's optical frame (``board_pose``, 4 x 4 X_CB, from the
    markers by PnP): the pile image is then read on the plane of the carrots' top faces
    (``carrot_height`` above the board) instead of the board's, without parallax."""

    homography: np.ndarray
    image_size: tuple[int, int]
    marker_ids: tuple[int, ...]
    rms_px: float
    max_px: float
    board_side: float = 0.5
    layout: MarkerLayout = field(default_factory=MarkerLayout)
    carrot_color: CarrotColor = CarrotColor()  # the segmentation's colour range for this camera
    camera_matrix: np.ndarray | None = None
    board_pose: np.ndarray | None = None
    carrot_height: float = 0.015

    def __post_init__(self):
        H = np.asarray(self.homography, dtype=float)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-300:
            raise ValueError(
                f"a board calibration's homography must be a finite invertible 3 x 3 matrix, got {H.tolist()}"
            )
        w, h = self.image_size
        if int(w) != w or int(h) != h or w < 1 or h < 1:
            raise ValueError(f"a board calibration's image size must be two positive integers, got {self.image_size!r}")
        object.__setattr__(self, "homography", H / H[2, 2] if abs(H[2, 2]) > 1e-12 else H)
        object.__setattr__(self, "image_size", (int(w), int(h)))
        object.__setattr__(self, "marker_ids", tuple(int(i) for i in self.marker_ids))
        Board(self.board_side)  # checks the side

    @property
    def board(self) -> Board:
        return Board(self.board_side)

    @property
    def carrot_plane_homography(self) -> np.ndarray:
        """Board-to-pixel homography of the plane the camera sees the carrots on: their top
        faces with intrinsics and pose, else (parallax uncorrected) the board's plane."""
        if self.camera_matrix is None or self.board_pose is None:
            return self.homography
        return board_to_pixel_homography(self.camera_matrix, self.board_pose, self.carrot_height)

    def project(self, xy) -> np.ndarray:
        """Pixel coordinates (u, v) of board points (..., 2)."""
        xy = np.asarray(xy, dtype=float)
        p = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1) @ self.homography.T
        return p[..., :2] / p[..., 2:3]

    def check_image(self, width: int, height: int) -> None:
        """Raise ValueError unless a photo of ``width`` x ``height`` pixels is of the size
        this calibration was measured in (another size is another camera mode: the
        homography does not carry over)."""
        if (int(width), int(height)) != self.image_size:
            raise ValueError(
                f"the photo is {int(width)}x{int(height)} pixels but the calibration was measured in a "
                f"{self.image_size[0]}x{self.image_size[1]} photo; recalibrate for this camera mode"
            )

    def to_dict(self) -> dict:
        """Plain lists and numbers (JSON / YAML)."""
        return {
            "format": CALIBRATION_FORMAT,
            "homography": self.homography.tolist(),
            "image_size": list(self.image_size),
            "marker_ids": list(self.marker_ids),
            "rms_px": float(self.rms_px),
            "max_px": float(self.max_px),
            "board_side": float(self.board_side),
            "layout": self.layout.to_dict(),
            "carrot_color": dataclasses.asdict(self.carrot_color),
            "camera_matrix": None if self.camera_matrix is None else np.asarray(self.camera_matrix).tolist(),
            "board_pose": None if self.board_pose is None else np.asarray(self.board_pose).tolist(),
            "carrot_height": float(self.carrot_height),
        }

    @classmethod
    def from_dict(cls, data: dict) -> BoardCalibration:
        """Inverse of :meth:`to_dict`; ValueError naming what is missing or wrong."""
        if not isinstance(data, dict) or data.get("format") != CALIBRATION_FORMAT:
            got = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ValueError(f"not a board calibration (format {got!r}, expected {CALIBRATION_FORMAT!r})")
        names = {f.name for f in dataclasses.fields(cls)}
        missing = sorted(
            n
            for n in names - {"board_side", "layout", "carrot_color", "camera_matrix", "board_pose", "carrot_height"}
            if n not in data
        )
        if missing:
            raise ValueError(f"the board calibration lacks {', '.join(missing)}")
        kwargs = {k: v for k, v in data.items() if k in names}
        try:
            kwargs["homography"] = np.asarray(data["homography"], dtype=float)
            kwargs["image_size"] = tuple(data["image_size"])
        except (TypeError, ValueError):
            raise ValueError("the board calibration's homography or image_size is not a list of numbers") from None
        if len(kwargs["image_size"]) != 2:
            raise ValueError(f"the board calibration's image_size must be [width, height], got {data['image_size']!r}")
        if "layout" in data:
            kwargs["layout"] = MarkerLayout.from_dict(data["layout"])
        if "carrot_color" in data:
            kwargs["carrot_color"] = CarrotColor.from_dict(data["carrot_color"])
        for key, shape in (("camera_matrix", (3, 3)), ("board_pose", (4, 4))):
            if data.get(key) is not None:
                kwargs[key] = _matrix(data[key], shape, f"the board calibration's {key}")
        return cls(**kwargs)


def _matrix(value, shape, what: str) -> np.ndarray:
    try:
        m = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} is not a matrix of numbers") from None
    if m.shape != shape or not np.all(np.isfinite(m)):
        raise ValueError(f"{what} must be a finite {shape[0]} x {shape[1]} matrix, got shape {m.shape}")
    return m


def segmentation_overlay(rgb: np.ndarray, calibration: BoardCalibration) -> np.ndarray:
    """The photo with what the calibration sees drawn on it, to check both by eye: the
    board's outline (green) where the homography puts it, and every pixel the colour range
    counts as carrot tinted magenta. RGB uint8, the photo's size."""
    from .photo import carrot_mask

    out = np.ascontiguousarray(np.asarray(rgb)[..., :3]).copy()
    mask = carrot_mask(out, calibration.carrot_color) > 0
    out[mask] = (0.4 * out[mask] + 0.6 * np.array([230, 20, 230])).astype(np.uint8)
    corners = calibration.project(CORNER_SIGNS * calibration.board.half)
    cv2.polylines(out, [np.round(corners).astype(np.int32)], True, (40, 220, 40), 2, cv2.LINE_AA)
    return out


def calibrate(
    image,
    layout: MarkerLayout = MarkerLayout(),
    board: Board = Board(),
    color: CarrotColor = CarrotColor(),
    camera_matrix=None,
    carrot_height: float = 0.015,
) -> BoardCalibration:
    """Measure the board-to-pixel homography from one photo showing the four markers.

    All 16 corners are fitted at once by least squares (``cv2.findHomography``, no
    outlier rejection: with only four markers a wrongly detected one should fail loudly
    through the reported error, not be silently dropped). Raises ValueError with one line
    if the image is not a uint8 image, if a marker is not found (naming the missing ids),
    or if the fit is degenerate."""
    gray = as_gray(image)
    found = find_markers(gray, layout)
    missing = [i for i in layout.ids if i not in found]
    if missing:
        raise ValueError(
            f"found {len(found)} of the 4 board markers; missing id{'s' if len(missing) > 1 else ''} "
            f"{', '.join(map(str, missing))} (a marker may be hidden, out of frame or too small in the image)"
        )
    truth = marker_corners(layout, board)
    ids = [int(i) for i in layout.ids]
    board_pts = np.concatenate([truth[i] for i in ids])
    pixel_pts = np.concatenate([found[i] for i in ids])
    board_pose = None
    if camera_matrix is not None:
        # With intrinsics, the 6-dof pose (PnP) instead of the 8-dof homography: fewer
        # unknowns from the same corners, and the carrots' plane follows from it.
        K = _matrix(camera_matrix, (3, 3), "the camera matrix")
        object_pts = np.column_stack([board_pts, np.zeros(len(board_pts))])
        ok, rvec, tvec = cv2.solvePnP(object_pts, pixel_pts, K, None, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            raise ValueError("the marker corners do not determine the camera's pose (PnP failed)")
        ok, rvec, tvec = cv2.solvePnP(object_pts, pixel_pts, K, None, rvec, tvec, True, cv2.SOLVEPNP_ITERATIVE)
        board_pose = np.eye(4)
        board_pose[:3, :3], board_pose[:3, 3] = cv2.Rodrigues(rvec)[0], np.ravel(tvec)
        H = board_to_pixel_homography(K, board_pose, 0.0)
    else:
        H, _ = cv2.findHomography(board_pts, pixel_pts, 0)
    if H is None or not np.all(np.isfinite(H)):
        raise ValueError("the marker corners do not determine a board homography (are the markers in a line?)")
    projected = cv2.perspectiveTransform(board_pts.reshape(-1, 1, 2), H).reshape(-1, 2)
    err = np.linalg.norm(projected - pixel_pts, axis=1)
    # The board's corners must be in front of the camera (positive depth w), else the
    # markers were matched to the wrong corners (e.g. the sheet is upside down in a mirror).
    w = (np.column_stack([CORNER_SIGNS * board.half, np.ones(4)]) @ H.T)[:, 2]
    if not (np.all(w > 0) or np.all(w < 0)):
        raise ValueError(
            "the fitted board homography puts part of the board behind the camera; "
            "check that the markers are the layout's, at the board's corners"
        )
    height, width = gray.shape[:2]
    return BoardCalibration(
        H,
        (width, height),
        tuple(ids),
        float(np.sqrt(np.mean(err**2))),
        float(err.max()),
        board.side,
        layout,
        color,
        None if board_pose is None else K,
        board_pose,
        carrot_height,
    )


class _CalibratedPileImage:
    """:class:`PileImageFromRgb` of a measured calibration, refusing photos of another size."""

    def __init__(self, calibration: BoardCalibration, converter: PileImageFromRgb):
        self.calibration = calibration
        self.converter = converter

    def __getattr__(self, name):  # resolution, board, project, sees_whole_board, ...
        return getattr(self.converter, name)

    def __call__(self, rgb: np.ndarray) -> np.ndarray:
        rgb = np.asarray(rgb)
        if rgb.ndim == 3:
            self.calibration.check_image(rgb.shape[1], rgb.shape[0])
        return self.converter(rgb)


def pile_image_converter(
    calibration: BoardCalibration,
    resolution: int = 32,
    board: Board | None = None,
    color: CarrotColor | None = None,
    supersample: int = 8,
):
    """A :class:`~pile_drake.vision.photo.PileImageFromRgb`-like converter, built from a
    measured calibration: called on an (H, W, 3|4) uint8 RGB photo of the calibration's
    size, it returns the (N, N) float32 pile image (fraction of each pixel's area seen as
    carrot). A photo of another size is a ValueError naming both sizes. ``board``
    defaults to the calibration's."""
    board = calibration.board if board is None else board
    color = calibration.carrot_color if color is None else color
    if not (isinstance(supersample, (int, np.integer)) and 1 <= supersample <= 64):
        raise ValueError(f"supersample must be an integer in [1, 64], got {supersample!r}")
    converter = PileImageFromRgb.from_homography(
        calibration.carrot_plane_homography, board, resolution, int(supersample), color
    )
    return _CalibratedPileImage(calibration, converter)
