"""Phone photos of the printed ChArUco sheet, with the exact pixels of its corners (no Drake).

``pile-drake calibrate-camera`` measures a phone's intrinsics from photos of the ChArUco
sheet (:mod:`pile_drake.vision.charuco`); to test it against the phone photos of the board
(:mod:`pile_drake.vision.phone_photo`) the sheet must be photographed by that same phone:
the same pinhole matrix, lens distortion, image size, noise, sharpening and JPEG.
:func:`render_charuco_photo` takes one of :data:`CHARUCO_VIEWS`, varied as OpenCV's
calibration advice asks: the sheet tilted 20 to 50 degrees from the optical axis about
axes in every direction, turned in the image, large and small, and reaching the image's
corners and edges, where the distortion shows most.

The sheet lies flat on the table when it is tilted no more than a phone would be over a
table (:data:`TABLE_TILT_DEG`); tilted more, it is propped up on the table, its lowest
edge touching it, and casts a soft shadow there. The same canvas machinery as the board's
photos draws it: the table and the sheet as textured planes warped by their homographies
in linear light, the lens as a remap, then the phone's processing.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from . import phone_photo_looks as looks
from .charuco import SHEET_MARGIN, CharucoSpec, charuco_board, charuco_sheet
from .phone_photo_canvas import Z_AXIS, Canvas, Lighting, antialias, blur, composite, light_falloff
from .phone_photo_isp import develop, lens_map
from .phone_photo_scene import Light, PhoneCamera

#: The most the phone tilts from looking straight down on the table (deg): a sheet tilted
#: more than this from the optical axis is propped up on the table, not lying on it.
TABLE_TILT_DEG = 30.0
#: The gap (fraction of the image's width) kept between the chessboard and the image's edge
#: it is pushed to: the outer squares' markers must be whole to be found.
EDGE_GAP = 0.02
_STREAMS = ("table", "sheet", "noise")
MM = 1e-3


@dataclass(frozen=True)
class CharucoView:
    """Where the sheet is in one photo: its normal ``tilt_deg`` from the optical axis,
    leaning about the image axis at ``axis_deg`` (from the image's x towards its y; 0: the
    sheet's top away from the phone), turned ``roll_deg`` in the image before the tilt;
    its chessboard ``fill`` of the image (in width or height, whichever is tighter), its
    box pushed to the image's ``edge`` (-1, 0, 1 in x and y: left, centred, right; top,
    centred, bottom)."""

    tilt_deg: float
    axis_deg: float
    roll_deg: float
    fill: float
    edge: tuple[int, int]


#: A calibration set: near-frontal and full-frame, then each corner, each edge, steep views.
CHARUCO_VIEWS = (
    CharucoView(20.0, 30.0, 0.0, 0.98, (0, 0)),
    CharucoView(35.0, 0.0, 5.0, 0.45, (-1, -1)),
    CharucoView(35.0, 90.0, -5.0, 0.45, (1, -1)),
    CharucoView(40.0, 45.0, 5.0, 0.45, (1, 1)),
    CharucoView(40.0, 135.0, -5.0, 0.45, (-1, 1)),
    CharucoView(50.0, 0.0, 30.0, 0.7, (0, 0)),
    CharucoView(50.0, 90.0, -35.0, 0.7, (0, 0)),
    CharucoView(25.0, 200.0, 90.0, 0.6, (0, 1)),
    CharucoView(30.0, 300.0, 180.0, 0.6, (0, -1)),
    CharucoView(45.0, 250.0, 60.0, 0.55, (-1, 0)),
    CharucoView(45.0, 20.0, -60.0, 0.55, (1, 0)),
    CharucoView(30.0, 160.0, 120.0, 0.8, (0, 0)),
)


@dataclass(frozen=True)
class CharucoPhoto:
    """A phone photo of the ChArUco sheet and its truth. ``rgb`` (H, W, 3) uint8, as decoded
    from ``jpeg_bytes`` (None when the phone saved no JPEG); ``camera_matrix`` K and
    ``distortion`` (k1, k2, p1, p2, k3): the phone's, OpenCV's model, pixel centres at
    integers; ``X_CB``: 4 x 4 pose of the ChArUco board's frame (OpenCV's: origin at the
    chessboard's top-left corner, x along the rows, y down the columns, z into the sheet;
    m) in the camera's optical frame; ``corners`` (n, 2): the pixels of the chessboard
    corners inside the image, ``ids`` (n,) theirs (OpenCV's numbering); ``propped``: the
    sheet stood on its edge, not lying on the table."""

    rgb: np.ndarray
    jpeg_bytes: bytes | None
    camera_matrix: np.ndarray
    distortion: np.ndarray
    X_CB: np.ndarray
    corners: np.ndarray
    ids: np.ndarray
    spec: CharucoSpec
    propped: bool

    def project(self, points_board) -> np.ndarray:
        """Pixel coordinates (n, 2) of points (n, 3) of the board's frame (m), through the lens."""
        return _project(points_board, self.X_CB, self.camera_matrix, self.distortion)


def _project(points, X_CF, K, distortion) -> np.ndarray:
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    uv, _ = cv2.projectPoints(pts, cv2.Rodrigues(X_CF[:3, :3])[0], X_CF[:3, 3], K, distortion)
    return uv.reshape(-1, 2)


def render_charuco_photo(camera: PhoneCamera, spec: CharucoSpec, view: int, seed: int = 0) -> CharucoPhoto:
    """The photo of the printed ChArUco sheet ``spec`` (white paper at true size, as
    :func:`~pile_drake.vision.charuco.charuco_sheet` prints it) taken by the phone
    ``camera`` (its intrinsics, lens, noise, sharpening, JPEG; its pose fields, which place
    it over the cutting board, are not used) from ``CHARUCO_VIEWS[view]``; ``seed``: the
    table's, the paper's and the noise's. The same arguments give the same bits."""
    if not isinstance(camera, PhoneCamera):
        raise ValueError(f"camera must be a PhoneCamera, got {type(camera).__name__}")
    if not isinstance(spec, CharucoSpec):
        raise ValueError(f"spec must be a CharucoSpec, got {type(spec).__name__}")
    if isinstance(view, bool) or not isinstance(view, (int, np.integer)) or not 0 <= view < len(CHARUCO_VIEWS):
        raise ValueError(f"view must be an integer in [0, {len(CHARUCO_VIEWS) - 1}], got {view!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    rng = {name: np.random.default_rng([seed, view, k]) for k, name in enumerate(_STREAMS)}
    K, distortion = camera.camera_matrix, np.asarray(camera.distortion, dtype=float)
    X_CB = board_pose(camera, spec, CHARUCO_VIEWS[view])
    X_CT, propped = table_pose(X_CB, spec, CHARUCO_VIEWS[view])
    X_TB = np.linalg.inv(X_CT) @ X_CB
    # the key light from all round over the set of views
    light = Light(key_azimuth_deg=(120.0 + 47.0 * view) % 360.0, key_elevation_deg=55.0)
    lighting = Lighting.towards(light.direction)  # in the table's frame T, z up, as the board's photos' B

    supersample = 2 if np.prod(camera.image_size) <= 3_000_000 else 1  # as the board's photos
    canvas = Canvas.around(K, X_CT, *lens_map(K, distortion, camera.image_size), supersample)
    paper = paper_corners(spec, X_TB)
    image = np.empty((canvas.size[1], canvas.size[0], 3), np.float32)
    _draw_table(image, canvas, lighting, rng["table"])
    if propped:
        _shade_shadow(image, canvas, lighting, paper)
    _draw_sheet(image, canvas, lighting, spec, X_TB, float(canvas.density(paper).max()), rng["sheet"])

    if supersample > 1:
        image = cv2.resize(
            image, (canvas.size[0] // supersample, canvas.size[1] // supersample), interpolation=cv2.INTER_AREA
        )
    image *= light_falloff(canvas, lighting, image.shape[:2])[..., None]
    lens = cv2.remap(image, canvas.map_x, canvas.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    rgb, jpeg = develop(lens, camera, light, rng["noise"])
    uv = _project(charuco_board(spec).getChessboardCorners(), X_CB, K, distortion)
    w, h = camera.image_size
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= w - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= h - 1)
    return CharucoPhoto(rgb, jpeg, K, distortion, X_CB, uv[inside], np.nonzero(inside)[0], spec, propped)


# ----------------------------------------------------------------------------- geometry
def axis_rotation(axis, deg: float) -> np.ndarray:
    """3 x 3 rotation by ``deg`` degrees about the unit ``axis``."""
    return cv2.Rodrigues(np.radians(deg) * np.asarray(axis, dtype=float))[0]


def _tilt_axis(view: CharucoView) -> np.ndarray:
    a = np.radians(view.axis_deg)
    return np.array([np.cos(a), np.sin(a), 0.0])


def board_pose(camera: PhoneCamera, spec: CharucoSpec, view: CharucoView) -> np.ndarray:
    """X_CB (4 x 4) of the ChArUco board in ``view``: turned and tilted as it says, at the
    distance and offset where its chessboard, seen through the lens, fills ``view.fill``
    of the image and its box touches the edges ``view.edge`` asks for (less a gap of
    :data:`EDGE_GAP` of the width)."""
    R = axis_rotation(_tilt_axis(view), view.tilt_deg) @ axis_rotation(Z_AXIS, view.roll_deg)
    width, height = spec.squares_x * spec.square_length, spec.squares_y * spec.square_length
    s = np.linspace(0.0, 1.0, 9)  # along each side: the lens bends the sides
    outline = np.concatenate(
        [np.column_stack([s * width, 0 * s]), np.column_stack([width + 0 * s, s * height])]
        + [np.column_stack([s * width, height + 0 * s]), np.column_stack([0 * s, s * height])]
    )
    centred = np.column_stack([outline - [width / 2, height / 2], np.zeros(len(outline))]) @ R.T
    K, D = camera.camera_matrix, np.asarray(camera.distortion, dtype=float)
    (w, h), gap = camera.image_size, EDGE_GAP * camera.image_size[0]
    f = K[0, 0]
    centre = np.array([0.0, 0.0, f * max(width, height) / (view.fill * w)])

    def box(c):
        uv, _ = cv2.projectPoints(centred + c, np.zeros(3), np.zeros(3), K, D)
        uv = uv.reshape(-1, 2)
        return uv.min(axis=0), uv.max(axis=0)

    # fixed point: the box's size is ~ 1 / distance, its place ~ the centre's lateral offset
    for _ in range(30):
        lo, hi = box(centre)
        centre *= max((hi[0] - lo[0]) / w, (hi[1] - lo[1]) / h) / view.fill
        lo, hi = box(centre)
        shift = np.zeros(2)
        for k, (e, size) in enumerate(zip(view.edge, (w, h))):
            want_lo = {-1: gap, 0: 0.5 * (size - 1) - 0.5 * (hi[k] - lo[k]), 1: size - 1 - gap - (hi[k] - lo[k])}[e]
            shift[k] = want_lo - lo[k]
        centre[:2] += shift / f * centre[2]
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = centre - R @ [width / 2, height / 2, 0.0]
    return X


def table_pose(X_CB: np.ndarray, spec: CharucoSpec, view: CharucoView) -> tuple[np.ndarray, bool]:
    """(X_CT, propped): the table's pose T in the camera (z up, towards the phone; its top
    is z = 0) and whether the sheet stands propped on it. Tilted no more than
    :data:`TABLE_TILT_DEG`, the sheet lies on the table; tilted more, the table is that
    tilt about the same axis and the sheet's lowest paper corner touches it."""
    propped = view.tilt_deg > TABLE_TILT_DEG
    up = axis_rotation(_tilt_axis(view), min(view.tilt_deg, TABLE_TILT_DEG)) @ [0.0, 0.0, -1.0]
    paper = paper_corners(spec, X_CB)
    d = float((paper @ up).min()) - (0.0 if propped else 0.1 * MM)  # a lying sheet: under it
    centre = X_CB[:3, :3] @ [0.5 * spec.squares_x * spec.square_length, 0.5 * spec.squares_y * spec.square_length, 0]
    centre += X_CB[:3, 3]
    x = np.array([1.0, 0.0, 0.0]) - up[0] * up
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(up, x), up])
    X[:3, 3] = centre - (centre @ up - d) * up
    return X, propped


def paper_corners(spec: CharucoSpec, X_FB: np.ndarray) -> np.ndarray:
    """(4, 3) corners of the paper in frame F (m), the board at X_FB."""
    m = SHEET_MARGIN
    w, h = spec.squares_x * spec.square_length + m, spec.squares_y * spec.square_length + m
    corners = np.array([[-m, -m, 0.0], [w, -m, 0.0], [w, h, 0.0], [-m, h, 0.0]])
    return corners @ X_FB[:3, :3].T + X_FB[:3, 3]


# ----------------------------------------------------------------------------- drawing
def _draw_table(image, canvas: Canvas, light: Lighting, rng, name: str = "granite") -> None:
    """The table (a real photo, tiled mirrored, turned and shifted at random) over the
    whole canvas, lit from above; at the photo's resolution and enlarged (nothing is
    measured on it, and its warp is the render's costliest)."""
    tile, metres = looks.table_texture(name)
    tile = tile * light.shade(Z_AXIS)
    a = rng.uniform(0, 2 * np.pi)
    u, v = np.array([np.cos(a), np.sin(a), 0.0]), np.array([np.sin(a), -np.cos(a), 0.0])
    H = canvas.patch_homography(np.array([*rng.uniform(-1, 1, 2), 0.0]), u, v, tile.shape[1] / metres)
    s = canvas.supersample
    if s == 1:
        cv2.warpPerspective(tile, H, canvas.size, image, cv2.INTER_LINEAR, cv2.BORDER_REFLECT)
        return
    # a canvas pixel x sits at (x + 0.5) / s - 0.5 of the shrunk one
    shrink = np.array([[1.0 / s, 0.0, 0.5 / s - 0.5], [0.0, 1.0 / s, 0.5 / s - 0.5], [0.0, 0.0, 1.0]])
    small = cv2.warpPerspective(
        tile, shrink @ H, (canvas.size[0] // s, canvas.size[1] // s), None, cv2.INTER_LINEAR, cv2.BORDER_REFLECT
    )
    cv2.resize(small, canvas.size, image, interpolation=cv2.INTER_LINEAR)


def _shade_shadow(image, canvas: Canvas, light: Lighting, paper_T: np.ndarray) -> None:
    """The propped sheet's shadow on the table: its outline swept along the light to z = 0,
    softened to a penumbra of ~1 cm (drawn coarse, where it falls: it is smooth)."""
    L = light.L
    floor = paper_T - (paper_T[:, 2:3] / L[2]) * L
    outline = np.vstack([paper_T, floor])
    outline[:, 2] = 0.0  # the sheet's own footprint and the swept shadow, on the table
    hull = cv2.convexHull(canvas.pixels(outline).astype(np.float32))[:, 0]
    sigma = 10 * MM * float(canvas.density(floor).mean())  # canvas pixels
    h, w = image.shape[:2]
    x0, y0 = np.clip(np.floor(hull.min(axis=0) - 3 * sigma), 0, [w, h]).astype(int)
    x1, y1 = np.clip(np.ceil(hull.max(axis=0) + 3 * sigma), 0, [w, h]).astype(int)
    if x1 <= x0 or y1 <= y0:
        return
    step = max(sigma / 3.0, 1.0)
    small = np.zeros((int(np.ceil((y1 - y0) / step)), int(np.ceil((x1 - x0) / step))), np.float32)
    coarse = ((hull - [x0, y0]) + 0.5) / step - 0.5
    cv2.fillConvexPoly(small, np.round(coarse * 16).astype(np.int32), 1.0, cv2.LINE_AA, 4)
    shadow = cv2.resize(blur(small, sigma / step), (x1 - x0, y1 - y0), interpolation=cv2.INTER_LINEAR)
    # the shade of the open table, less the key light where the sheet hides it
    lost = (light.key * L[2] / light.shade(Z_AXIS)).astype(np.float32)
    image[y0:y1, x0:x1] *= 1.0 - shadow[..., None] * lost


def _draw_sheet(image, canvas: Canvas, light: Lighting, spec: CharucoSpec, X_TB, density: float, rng) -> None:
    """The printed sheet at the board's pose X_TB, its texture as sharp as the canvas's
    nearest pixels need: squares of whole texels (charuco_sheet's rounding then costs
    nothing), so every corner is where the truth says."""
    # texels per square: ~1.1 per canvas pixel where the sheet is nearest, and >= 50 dpi
    texels = int(np.ceil(max(1.1 * min(density, 20000.0), 2000.0) * spec.square_length))
    sheet, ppm = _printed(spec, texels)
    square = int(round(ppm * spec.square_length))
    m = 0.5 * (sheet.shape[1] - spec.squares_x * square) / ppm  # the white margin, as charuco_sheet rounded it
    R, t = X_TB[:3, :3], X_TB[:3, 3]
    H = canvas.patch_homography(R @ [-m, -m, 0.0] + t, R[:, 0], R[:, 1], ppm)
    albedo = looks.paper_albedo(sheet, rng)
    patch = antialias(np.dstack([albedo, np.ones_like(albedo)]), H)
    composite(image, patch, H, looks.PAPER_TINT * light.shade(-R[:, 2]))


def _printed(spec: CharucoSpec, texels: int) -> tuple[np.ndarray, float]:
    """(sheet, its pixels per metre) of the ChArUco sheet at ``texels`` pixels a square, or
    one or two more: OpenCV's board drawing fails for some sizes (7 x 5 squares of 35 mm:
    60, 130, 200, ... pixels), its rounding of the markers' place."""
    for n in range(texels, texels + 3):
        ppm = n / spec.square_length
        try:
            return charuco_sheet(spec, ppm * 0.0254), ppm
        except cv2.error:
            continue
    raise ValueError(f"OpenCV cannot draw the ChArUco board {spec.describe()} at {texels} pixels a square")
