"""What a phone photo of the cutting board shows, and the exact truth of one (no Drake).

The scene (:class:`PhoneScene`) is a real cutting board, of pale or dark wood, with the
marker layout (:class:`~pile_drake.vision.marker_layout.MarkerLayout`) either printed on a
sheet under it or glued on a bigger board, diced carrots from the pile simulator on it, a
key light from one side and a phone held obliquely on the robot's side. The photo's truth
(:class:`PhonePhoto`) is what the renderer (:mod:`pile_drake.vision.phone_photo`) knows:
the camera's intrinsics, lens distortion and pose, where every marker corner and every
carrot lies in board frame B. Pure geometry here; how things look is in
:mod:`pile_drake.vision.phone_photo_looks`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..pile.board import Board
from ..util.config import SEED, Range, Validated
from .marker_layout import MarkerLayout, marker_corners
from .raster import rasterize_polygons

WOODS = ("pale", "dark")
PLACEMENTS = ("sheet_under", "on_board")
WHITE_BALANCES = ("neutral", "warm", "cold")
TABLES = ("granite", "terrazzo")
QUARTER_TURNS = (0, 90, 180, 270)


class _Frozen(Validated):
    """A frozen Validated dataclass whose list fields are stored as tuples (so a scene
    cannot be changed through them)."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, list):
                object.__setattr__(self, f.name, tuple(value))
        self.validate()

    def _check_length(self, name: str, n: int) -> None:
        if len(getattr(self, name)) != n:
            raise ValueError(f"{type(self).__name__}.{name} must have {n} entries, got {list(getattr(self, name))!r}")

    def _check_choice(self, name: str, choices: tuple) -> None:
        if getattr(self, name) not in choices:
            raise ValueError(
                f"{type(self).__name__}.{name} must be one of {', '.join(map(str, choices))}, got {getattr(self, name)!r}"
            )


@dataclass(frozen=True)
class MarkerSetup(_Frozen):
    """How the four markers lie. ``placement``: ``"sheet_under"`` (the printed sheet on the
    table, the board on it: the markers lie ``board_thickness`` below the board's top) or
    ``"on_board"`` (the markers glued on a bigger board's top, at z = 0). ``sheet_turn_deg``:
    the sheet laid turned about the board centre (counterclockwise seen from above; the
    markers move with it). ``turned_markers``: id -> degrees, a marker glued back turned
    about its own centre. ``hidden_markers``: ids covered by a hand."""

    layout: MarkerLayout = field(default_factory=MarkerLayout)
    placement: str = "sheet_under"
    sheet_turn_deg: int = 0
    turned_markers: dict = field(default_factory=dict)
    hidden_markers: list[int] = ()

    def validate(self) -> None:
        super().validate()
        self._check_choice("placement", PLACEMENTS)
        self._check_choice("sheet_turn_deg", QUARTER_TURNS)
        ids = set(self.layout.ids)
        if not isinstance(self.turned_markers, dict) or any(
            i not in ids or d not in QUARTER_TURNS for i, d in self.turned_markers.items()
        ):
            raise ValueError(
                f"MarkerSetup.turned_markers must map marker ids of {sorted(ids)} to 0, 90, 180 or 270 degrees, "
                f"got {self.turned_markers!r}"
            )
        if any(i not in ids for i in self.hidden_markers):
            raise ValueError(
                f"MarkerSetup.hidden_markers must be ids of {sorted(ids)}, got {list(self.hidden_markers)!r}"
            )


@dataclass(frozen=True)
class CarrotPile(_Frozen):
    """The pile: ``n_carrots`` pieces (0: an empty board) spawned by the simulator in a
    square of half side ``spread`` (m) around ``center`` (x, y in B, m) and settled; each
    an upright prism of height ``carrot_height`` (m), varied by up to 15% per piece."""

    n_carrots: int = 90
    center: list[float] = (0.0, 0.0)
    spread: float = 0.12
    carrot_height: float = 0.015

    RANGES = {
        "n_carrots": Range(0, 1000),
        "spread": Range(0.0, 5.0, lo_open=True),
        "carrot_height": Range(0.002, 0.05),
    }

    def validate(self) -> None:
        super().validate()
        self._check_length("center", 2)


@dataclass(frozen=True)
class Light(_Frozen):
    """The light: a key light from (azimuth about +z from +x, elevation above the board)
    degrees, plus sky; ``exposure`` scales the linear light the sensor records (clipping at
    white), ``white_balance`` the phone's colour balance; ``dim`` is low light, which the
    phone meets with gain, so more noise."""

    exposure: float = 1.0
    white_balance: str = "neutral"
    dim: bool = False
    key_azimuth_deg: float = 120.0
    key_elevation_deg: float = 55.0

    RANGES = {
        "exposure": Range(0.05, 8.0),
        "key_azimuth_deg": Range(-360.0, 360.0),
        "key_elevation_deg": Range(5.0, 90.0),
    }

    def validate(self) -> None:
        super().validate()
        self._check_choice("white_balance", WHITE_BALANCES)

    @property
    def direction(self) -> np.ndarray:
        """Unit vector in B towards the key light."""
        a, e = np.radians(self.key_azimuth_deg), np.radians(self.key_elevation_deg)
        return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


@dataclass(frozen=True)
class PhoneCamera(_Frozen):
    """A phone held on the robot's side (-y of B), ``tilt_deg`` from straight down, aimed at
    the board centre, landscape, so that the image's up is +y of B; as far away as makes the
    markers' square fill ``fill`` of the frame. ``focal_35mm``: the lens in 35 mm terms (fx
    = focal_35mm / 36 * width). ``distortion``: OpenCV's (k1, k2, p1, p2, k3). ``moved_deg``:
    (yaw, pitch) the phone turned about its own y and x axes after calibration.
    ``vignetting``: the corners' light lost (fraction); ``noise``: sensor noise scale (0:
    none); ``sharpen``: the phone's unsharp-mask amount; ``motion_blur_px`` at
    ``motion_blur_deg``; ``jpeg_quality`` (None: lossless)."""

    image_size: list[int] = (1280, 960)
    tilt_deg: float = 40.0
    focal_35mm: float = 26.0
    fill: float = 0.75
    distortion: list[float] = (-0.1, 0.02, 0.0, 0.0, 0.0)
    moved_deg: list[float] = (0.0, 0.0)
    vignetting: float = 0.25
    noise: float = 1.0
    sharpen: float = 0.6
    motion_blur_px: float = 0.0
    motion_blur_deg: float = 0.0
    jpeg_quality: int | None = 90

    RANGES = {
        "image_size": Range(64, 10000),
        "tilt_deg": Range(0.0, 55.0),
        "focal_35mm": Range(12.0, 200.0),
        "fill": Range(0.2, 1.0),
        "distortion": Range(-1.0, 1.0),
        "moved_deg": Range(-20.0, 20.0),
        "vignetting": Range(0.0, 0.9),
        "noise": Range(0.0, 20.0),
        "sharpen": Range(0.0, 5.0),
        "motion_blur_px": Range(0.0, 200.0),
        "motion_blur_deg": Range(-360.0, 360.0),
    }

    def validate(self) -> None:
        super().validate()
        self._check_length("image_size", 2)
        self._check_length("distortion", 5)
        self._check_length("moved_deg", 2)
        q = self.jpeg_quality
        if q is not None and (isinstance(q, bool) or not isinstance(q, (int, np.integer)) or not 1 <= q <= 100):
            raise ValueError(f"PhoneCamera.jpeg_quality must be an integer in [1, 100] or None, got {q!r}")

    @property
    def camera_matrix(self) -> np.ndarray:
        """K, square pixels, principal point at the image centre (pixel centres at integers)."""
        w, h = self.image_size
        f = self.focal_35mm / 36.0 * w
        return np.array([[f, 0.0, 0.5 * w - 0.5], [0.0, f, 0.5 * h - 0.5], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class PhoneScene(_Frozen):
    """Everything a phone photo of the board shows; the same scene gives the same photo bit
    for bit. ``board_side`` (m): the working square of B; ``board_thickness`` (m; 0 is a
    sheet); ``wood``: ``"pale"`` or ``"dark"`` (walnut); ``table``: the photo texture around
    the board; ``seed``: the pile's, the textures' and the noise's."""

    board_side: float = 0.5
    board_thickness: float = 0.03
    wood: str = "pale"
    table: str = "granite"
    markers: MarkerSetup = field(default_factory=MarkerSetup)
    carrots: CarrotPile = field(default_factory=CarrotPile)
    light: Light = field(default_factory=Light)
    camera: PhoneCamera = field(default_factory=PhoneCamera)
    seed: int = 0

    RANGES = {"board_side": Range(0.1, 2.0), "board_thickness": Range(0.0, 0.1), "seed": SEED}

    def validate(self) -> None:
        super().validate()
        self._check_choice("wood", WOODS)
        self._check_choice("table", TABLES)
        for name, kind in (
            ("markers", MarkerSetup),
            ("carrots", CarrotPile),
            ("light", Light),
            ("camera", PhoneCamera),
        ):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"PhoneScene.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")

    @property
    def board(self) -> Board:
        return Board(self.board_side)

    @property
    def marker_plane_height(self) -> float:
        """z (m) of the markers in B: under the board for a sheet, on the top otherwise."""
        return -self.board_thickness if self.markers.placement == "sheet_under" else 0.0


def rotation_z(deg: float) -> np.ndarray:
    """2 x 2 counterclockwise rotation by ``deg`` degrees."""
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s], [s, c]])


def scene_marker_corners(scene: PhoneScene, layout_corners: dict[int, np.ndarray] | None = None) -> dict:
    """Where each marker's corners lie in B, id -> (4, 2) m in ArUco's corner order (the
    marker as printed: top-left, top-right, bottom-right, bottom-left), after the sheet's
    turn and each marker's own. ``layout_corners`` (as drawn, default the layout's exact
    ones) lets the renderer pass corners rounded to its texture's pixels."""
    setup = scene.markers
    corners = marker_corners(setup.layout, scene.board) if layout_corners is None else layout_corners
    sheet = rotation_z(setup.sheet_turn_deg)
    out = {}
    for marker_id, pts in corners.items():
        pts = pts @ sheet.T
        centre = pts.mean(axis=0)
        out[marker_id] = centre + (pts - centre) @ rotation_z(setup.turned_markers.get(marker_id, 0)).T
    return out


def camera_poses(scene: PhoneScene) -> tuple[np.ndarray, np.ndarray]:
    """(X_CB, X_CB before the phone moved): 4 x 4 poses of B in the camera's optical frame
    (x right, y down, z forward). The distance is the one at which the markers' square (at
    the marker plane) fills ``camera.fill`` of the frame, in width or height, whichever is
    tighter, without distortion."""
    cam = scene.camera
    tilt = np.radians(cam.tilt_deg)
    forward = np.array([0.0, np.sin(tilt), -np.cos(tilt)])
    R_BC = np.column_stack([[1.0, 0.0, 0.0], np.cross(forward, [1.0, 0.0, 0.0]), forward])
    e = scene.markers.layout.extent(scene.board)
    square = np.array([[-e, -e], [e, -e], [e, e], [-e, e]])
    square = np.column_stack([square, np.full(4, scene.marker_plane_height)])
    K, (w, h) = cam.camera_matrix, cam.image_size

    def fill_at(distance):
        X = _pose(R_BC, -distance * forward)
        p = (square @ X[:3, :3].T + X[:3, 3]) @ K.T
        uv = p[:, :2] / p[:, 2:3]
        return max(np.ptp(uv[:, 0]) / w, np.ptp(uv[:, 1]) / h)

    lo, hi = 0.05, 50.0
    for _ in range(60):  # fill falls with distance
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if fill_at(mid) > cam.fill else (lo, mid)
    position = -hi * forward
    yaw, pitch = np.radians(cam.moved_deg)
    turn = cv2.Rodrigues(np.array([0.0, yaw, 0.0]))[0] @ cv2.Rodrigues(np.array([pitch, 0.0, 0.0]))[0]
    return _pose(R_BC @ turn, position), _pose(R_BC, position)


def _pose(R_BC: np.ndarray, p_BC: np.ndarray) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = R_BC.T
    X[:3, 3] = -R_BC.T @ p_BC
    return X


@dataclass(frozen=True)
class PhonePhoto:
    """A rendered phone photo and its exact truth.

    ``rgb``: (H, W, 3) uint8 RGB, as decoded from ``jpeg_bytes`` when the phone saved a
    JPEG (else ``jpeg_bytes`` is None). ``camera_matrix`` K and ``distortion`` (k1, k2, p1,
    p2, k3): OpenCV's camera model, pixel centres at integers. ``X_CB``: 4 x 4 pose of B in
    the camera's optical frame when the photo was taken; ``X_CB_before_move``: before the
    phone moved (the pose a calibration made earlier would hold). ``marker_plane_height``
    (m): z of the markers in B. ``marker_corners``: id -> (4, 3) corners in B (m), ArUco's
    order. ``carrot_polygons``: each piece's footprint (k, 2) in B (m); ``carrot_heights``
    (m)."""

    rgb: np.ndarray
    jpeg_bytes: bytes | None
    camera_matrix: np.ndarray
    distortion: np.ndarray
    X_CB: np.ndarray
    X_CB_before_move: np.ndarray
    marker_plane_height: float
    marker_corners: dict
    carrot_polygons: list
    carrot_heights: np.ndarray
    board_side: float
    scene: PhoneScene

    def project(self, points_B) -> np.ndarray:
        """Pixel coordinates (n, 2) of points (n, 3) of B (m), through the lens' distortion."""
        pts = np.asarray(points_B, dtype=float).reshape(-1, 3)
        rvec = cv2.Rodrigues(self.X_CB[:3, :3])[0]
        uv, _ = cv2.projectPoints(pts, rvec, self.X_CB[:3, 3], self.camera_matrix, self.distortion)
        return uv.reshape(-1, 2)

    def board_top_pixels(self, xy) -> np.ndarray:
        """Pixel coordinates (n, 2) of points (n, 2) of the board's top (z = 0, m)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return self.project(np.column_stack([xy, np.zeros(len(xy))]))

    def pile_image(self, resolution: int = 32) -> np.ndarray:
        """The true (N, N) pile image: the fraction of each pixel covered by a footprint
        (rasterised 64 rows to a pixel, to ~1e-4 of the area)."""
        return rasterize_polygons(self.carrot_polygons, Board(self.board_side), resolution, supersample=64)
