"""Camera-to-board calibration from the image itself, with four ArUco markers (no Drake).

A real camera's pose is not known to the millimetre, and a board that is nudged moves
under a fixed camera. So the board's planes are measured from every photo that shows the
printed markers (:mod:`pile_drake.vision.marker_layout`, :mod:`~pile_drake.vision.marker_sheet`):

- **Three planes.** The markers lie at ``marker_height`` relative to the board's top
  (negative for a sheet under a 2-3 cm board, 0 for markers stuck on the board), the
  carrots' top faces at ``carrot_height``. :class:`~pile_drake.vision.board_camera.PlaneHomographies`
  gives every plane's homography; images are read on the board's top and the carrots'.
- **Intrinsics** (:mod:`pile_drake.vision.camera_fit`). With the camera's intrinsics
  (``pile-drake calibrate-camera``), the markers' corners are undistorted and give the
  board's pose by PnP ("given"). Without, the 16 corners measure the focal length and
  the first radial distortion coefficient with the pose ("estimated"), or, where that
  explains no more than the markers' plane homography does (a distortion-free camera),
  the homography and a focal length from it ("homography", "assumed" when the view is
  too straight to give one). How sure: ``focal_std_px`` and ``board_uncertainty_mm``
  (1 sigma of the board's top points from the corners' own noise).
- **Gates** (:mod:`pile_drake.vision.calibration_checks`): a reprojection error above a
  limit scaled to the image, a marker glued back turned, a sheet laid turned (the robot's
  side of the sheet not where the camera sees the robot) are refused with the number and
  the likely cause, never silently used.

All pixels here are the photo's own (distorted) pixels unless named "ideal".
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..pile.board import Board
from .board_camera import LensDistortion, PlaneHomographies
from .calibration_checks import (
    CalibrationError,
    check_reprojection,
    default_rms_limit,
    robot_side_turn,
    turned_sheet_message,
)
from .camera_fit import fit_board_camera
from .marker_detection import as_gray, find_markers
from .marker_layout import MarkerLayout, marker_corners

CALIBRATION_FORMAT = "pile_drake.board_calibration"
#: where the robot stands in the camera's image, by the image edge nearest to it
ROBOT_SIDES = ("bottom", "top", "left", "right", "any")
INTRINSICS_SOURCES = ("given", "estimated", "homography", "assumed", "none")


@dataclass(frozen=True)
class BoardCalibration:
    """A measured camera of the board: the homographies of its planes, the lens, and how
    well the markers fit.

    ``homography``: 3 x 3 ``[u, v, 1] ~ H [x, y, 1]`` of the board's top (z = 0 of B) in
    ideal pixels (the photo's own where there is no distortion); ``height_column`` the
    step per metre of height (:class:`~pile_drake.vision.board_camera.PlaneHomographies`;
    zeros: one plane known). ``image_size``: (width, height). ``marker_ids``: the markers
    used. ``rms_px``, ``max_px``: reprojection error of their corners (photo pixels).
    ``camera_matrix``, ``distortion``: the lens (how it was found: ``intrinsics_source``,
    how sure: ``focal_std_px``, ``board_uncertainty_mm``); ``marker_height``,
    ``carrot_height``: the markers' and the carrots' top planes relative to the board's
    top (m); ``robot_side``: the image edge nearest to the robot; ``background``: the
    empty board's colour; ``sheet_turn``: quarter turns of a sheet laid turned and
    corrected."""

    homography: np.ndarray
    image_size: tuple[int, int]
    marker_ids: tuple[int, ...]
    rms_px: float
    max_px: float
    board_side: float = 0.5
    layout: MarkerLayout = field(default_factory=MarkerLayout)
    camera_matrix: np.ndarray | None = None
    board_pose: np.ndarray | None = None  # X_CB, where the pose is known (intrinsics given or estimated)
    carrot_height: float = 0.015
    height_column: np.ndarray = field(default_factory=lambda: np.zeros(3))
    distortion: np.ndarray | None = None
    marker_height: float = 0.0
    intrinsics_source: str = "none"
    focal_std_px: float = 0.0
    board_uncertainty_mm: float = 0.0
    robot_side: str = "bottom"
    background: dict | None = None  # the empty board's colour (vision.segmentation.BoardBackground.to_dict)
    sheet_turn: int = 0  # quarter turns the sheet lies turned by, corrected (calibrate(turned_sheet="correct"))

    def __post_init__(self):
        H = np.asarray(self.homography, dtype=float)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-300:
            raise ValueError(
                f"a board calibration's homography must be a finite invertible 3 x 3 matrix, got {H.tolist()}"
            )
        w, h = self.image_size
        if int(w) != w or int(h) != h or w < 1 or h < 1:
            raise ValueError(f"a board calibration's image size must be two positive integers, got {self.image_size!r}")
        if self.intrinsics_source not in INTRINSICS_SOURCES:
            raise ValueError(f"intrinsics_source must be one of {', '.join(INTRINSICS_SOURCES)}")
        if self.robot_side not in ROBOT_SIDES:
            raise ValueError(f"robot_side must be one of {', '.join(ROBOT_SIDES)}, got {self.robot_side!r}")
        for name in ("marker_height", "carrot_height"):
            if not (np.isfinite(getattr(self, name)) and abs(getattr(self, name)) < 1.0):
                raise ValueError(f"{name} must be a finite height (m) under 1 m, got {getattr(self, name)!r}")
        planes = PlaneHomographies(H, self.height_column)
        object.__setattr__(self, "homography", planes.H0)
        object.__setattr__(self, "height_column", planes.w)
        object.__setattr__(self, "image_size", (int(w), int(h)))
        object.__setattr__(self, "marker_ids", tuple(int(i) for i in self.marker_ids))
        if self.distortion is not None and self.camera_matrix is None:
            raise ValueError("a board calibration with lens distortion needs its camera matrix")
        Board(self.board_side)  # checks the side

    @property
    def board(self) -> Board:
        return Board(self.board_side)

    @property
    def planes(self) -> PlaneHomographies:
        return PlaneHomographies(self.homography, self.height_column)

    @property
    def lens(self) -> LensDistortion | None:
        """The lens model, or None where the photo's pixels are ideal ones."""
        if self.distortion is None or not np.any(self.distortion):
            return None
        return LensDistortion(self.camera_matrix, self.distortion)

    @property
    def carrot_plane_homography(self) -> np.ndarray:
        """Ideal-pixel homography of the plane the camera sees the carrots on: their top faces."""
        return self.planes.at(self.carrot_height)

    def project(self, xy, z: float = 0.0) -> np.ndarray:
        """Photo pixels (u, v) of board points (..., 2) on the plane ``z`` (default the
        board's top), lens distortion included."""
        ideal = self.planes.project(xy, z)
        lens = self.lens
        return ideal if lens is None else lens.distort(ideal)

    def to_board(self, uv, z: float = 0.0) -> np.ndarray:
        """Board points (..., 2) on the plane ``z`` seen at photo pixels (..., 2)."""
        lens = self.lens
        ideal = np.asarray(uv, dtype=float) if lens is None else lens.undistort(uv)
        return self.planes.to_board(ideal, z)

    def check_image(self, width: int, height: int) -> None:
        """Raise ValueError unless a photo of ``width`` x ``height`` pixels is of the size
        this calibration was measured in (another size is another camera mode: the
        homography does not carry over)."""
        if (int(width), int(height)) != self.image_size:
            raise ValueError(
                f"the photo is {int(width)}x{int(height)} pixels but the calibration was measured in a "
                f"{self.image_size[0]}x{self.image_size[1]} photo; recalibrate for this camera mode"
            )

    def with_planes(self, planes: PlaneHomographies, **changes) -> BoardCalibration:
        """This calibration with other plane homographies (a camera that moved)."""
        return dataclasses.replace(self, homography=planes.H0, height_column=planes.w, **changes)

    def to_dict(self) -> dict:
        """Plain lists and numbers (JSON / YAML)."""

        def matrix(m):
            return None if m is None else np.asarray(m, dtype=float).tolist()

        return {
            "format": CALIBRATION_FORMAT,
            "homography": self.homography.tolist(),
            "height_column": self.height_column.tolist(),
            "image_size": list(self.image_size),
            "marker_ids": list(self.marker_ids),
            "rms_px": float(self.rms_px),
            "max_px": float(self.max_px),
            "board_side": float(self.board_side),
            "layout": self.layout.to_dict(),
            "camera_matrix": matrix(self.camera_matrix),
            "distortion": matrix(self.distortion),
            "intrinsics_source": self.intrinsics_source,
            "focal_std_px": float(self.focal_std_px),
            "board_uncertainty_mm": float(self.board_uncertainty_mm),
            "board_pose": matrix(self.board_pose),
            "marker_height": float(self.marker_height),
            "carrot_height": float(self.carrot_height),
            "robot_side": self.robot_side,
            "background": self.background,
            "sheet_turn": int(self.sheet_turn),
        }

    def marker_points(self) -> dict[int, np.ndarray]:
        """Where each marker's corners lie on its plane in B (id -> (4, 2)), the sheet's
        corrected turn included."""
        return turned_marker_corners(self.layout, self.board, self.sheet_turn)

    @classmethod
    def from_dict(cls, data: dict) -> BoardCalibration:
        """Inverse of :meth:`to_dict` (older files, with one plane only, load too);
        ValueError naming what is missing or wrong."""
        if not isinstance(data, dict) or data.get("format") != CALIBRATION_FORMAT:
            got = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ValueError(f"not a board calibration (format {got!r}, expected {CALIBRATION_FORMAT!r})")
        required = ("homography", "image_size", "marker_ids", "rms_px", "max_px")
        missing = [n for n in required if n not in data]
        if missing:
            raise ValueError(f"the board calibration lacks {', '.join(missing)}")
        names = {f.name for f in dataclasses.fields(cls)}
        kwargs = {k: v for k, v in data.items() if k in names and v is not None}
        try:
            kwargs["homography"] = np.asarray(data["homography"], dtype=float)
            kwargs["image_size"] = tuple(data["image_size"])
        except (TypeError, ValueError):
            raise ValueError("the board calibration's homography or image_size is not a list of numbers") from None
        if len(kwargs["image_size"]) != 2:
            raise ValueError(f"the board calibration's image_size must be [width, height], got {data['image_size']!r}")
        if "layout" in data:
            kwargs["layout"] = MarkerLayout.from_dict(data["layout"])
        for key, shape in (("camera_matrix", (3, 3)), ("board_pose", (4, 4)), ("height_column", (3,))):
            if data.get(key) is not None:
                kwargs[key] = _matrix(data[key], shape, f"the board calibration's {key}")
        if data.get("distortion") is not None:
            kwargs["distortion"] = _matrix(data["distortion"], None, "the board calibration's distortion")
        if "height_column" not in data and kwargs.get("board_pose") is not None and "camera_matrix" in kwargs:
            # a file of the single-plane format with a pose: its planes follow from it
            planes = PlaneHomographies.from_pose(kwargs["camera_matrix"], kwargs["board_pose"])
            kwargs["homography"], kwargs["height_column"] = planes.H0, planes.w
            kwargs["intrinsics_source"] = "given"
        return cls(**kwargs)


def _matrix(value, shape, what: str) -> np.ndarray:
    try:
        m = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} is not a matrix of numbers") from None
    if (shape is not None and m.shape != shape) or not np.all(np.isfinite(m)):
        raise ValueError(f"{what} must be finite and of shape {shape}, got shape {m.shape}")
    return m


def turned_marker_corners(layout: MarkerLayout, board: Board, turn: int) -> dict[int, np.ndarray]:
    """The layout's marker corners (id -> (4, 2) in B) on a sheet laid ``turn`` quarter
    turns counter-clockwise: every printed point p lies at R p."""
    c, s = np.cos(turn * np.pi / 2), np.sin(turn * np.pi / 2)
    R = np.array([[c, -s], [s, c]])
    return {i: pts @ R.T for i, pts in marker_corners(layout, board).items()}


def intrinsics_arrays(intrinsics, width: int, height: int):
    """(K, distortion or None) of ``intrinsics``: a 3 x 3 camera matrix, or an object with
    ``camera_matrix`` and ``distortion`` (:class:`pile_drake.vision.intrinsics.CameraIntrinsics`,
    scaled to the photo's size by its ``for_image``)."""
    if intrinsics is None:
        return None, None
    if hasattr(intrinsics, "camera_matrix"):
        if hasattr(intrinsics, "for_image"):
            intrinsics = intrinsics.for_image(width, height)
        K = _matrix(intrinsics.camera_matrix, (3, 3), "the camera matrix")
        d = getattr(intrinsics, "distortion", None)
        d = None if d is None else _matrix(d, None, "the distortion coefficients").ravel()
    else:
        K, d = _matrix(intrinsics, (3, 3), "the camera matrix"), None
    LensDistortion(K, np.zeros(5) if d is None else d)  # checks both
    return K, d


def calibrate(
    image,
    layout: MarkerLayout = MarkerLayout(),
    board: Board = Board(),
    camera_matrix=None,
    carrot_height: float = 0.015,
    marker_height: float = 0.0,
    intrinsics=None,
    robot_side: str = "bottom",
    max_rms_px: float | None = None,
    turned_sheet: str = "refuse",
) -> BoardCalibration:
    """Measure the board's planes from one photo showing the four markers.

    ``marker_height``: the markers' plane relative to the board's top (m; negative when
    the sheet lies under the board). ``intrinsics`` (or, older, ``camera_matrix``): the
    camera's K and lens distortion; without, the focal length is estimated from the
    markers. ``robot_side``: the image edge nearest to the robot ("any" skips the check);
    ``turned_sheet``: "refuse" a sheet laid turned, or "correct" its frame.
    ``max_rms_px``: the reprojection error refused (default scaled to the image,
    :func:`~pile_drake.vision.calibration_checks.default_rms_limit`).

    All 16 corners are fitted at once (no outlier rejection: with only four markers a
    wrongly detected one should fail loudly, not be silently dropped). Raises
    :class:`CalibrationError` (a ValueError) with one line naming what is wrong."""
    if robot_side not in ROBOT_SIDES:
        raise ValueError(f"robot_side must be one of {', '.join(ROBOT_SIDES)}, got {robot_side!r}")
    if turned_sheet not in ("refuse", "correct"):
        raise ValueError(f"turned_sheet must be 'refuse' or 'correct', got {turned_sheet!r}")
    gray = as_gray(image)
    height, width = gray.shape[:2]
    K, distortion = intrinsics_arrays(intrinsics if intrinsics is not None else camera_matrix, width, height)
    found = find_markers(gray, layout)
    missing = [i for i in layout.ids if i not in found]
    if missing:
        raise CalibrationError(
            f"found {len(found)} of the 4 board markers; missing id{'s' if len(missing) > 1 else ''} "
            f"{', '.join(map(str, missing))} (a marker may be hidden, out of frame, blurred or too small in the image)",
            found,
        )
    truth = marker_corners(layout, board)
    ids = [int(i) for i in layout.ids]
    board_xy = np.concatenate([truth[i] for i in ids])
    pixels = np.concatenate([found[i] for i in ids])
    limit = default_rms_limit(width, height) if max_rms_px is None else float(max_rms_px)

    def fit(xy):
        return fit_board_camera(xy, pixels, marker_height, (width, height), limit, K, distortion, carrot_height)

    camera = fit(board_xy)
    check_reprojection(camera.fit, layout, board, found, limit, marker_height)
    turn = robot_side_turn(camera.fit.planes, robot_side)
    if turn and turned_sheet == "refuse":
        raise CalibrationError(turned_sheet_message(camera.fit.planes, turn, robot_side), found)
    sheet_turn = 0
    if turn:
        for k in (1, 2, 3):
            turned = turned_marker_corners(layout, board, k)
            turned_xy = np.concatenate([turned[i] for i in ids])
            candidate = fit(turned_xy)
            if robot_side_turn(candidate.fit.planes, robot_side) == 0:
                camera, sheet_turn = candidate, k
                break
    result = camera.fit
    return BoardCalibration(
        result.planes.H0,
        (width, height),
        tuple(ids),
        result.rms_px,
        result.max_px,
        board_side=board.side,
        layout=layout,
        camera_matrix=camera.camera_matrix,
        board_pose=result.board_pose,
        carrot_height=carrot_height,
        height_column=result.planes.w,
        distortion=camera.distortion,
        marker_height=marker_height,
        intrinsics_source=camera.source,
        focal_std_px=camera.focal_std_px,
        board_uncertainty_mm=camera.uncertainty_mm,
        robot_side=robot_side,
        sheet_turn=sheet_turn,
    )
