"""Phone photos of a real cutting board with diced carrots, with their exact truth (no Drake).

The package's own camera (:mod:`pile_drake.arm.camera`) lights the board straight down and
shows a thin, evenly lit board: the vision code was only ever tested on it. A phone photo
differs in every way that matters: an oblique view through a distorting lens, a thick
board whose sides and shadow show, grain in the wood, a key light from one side, wet
highlights and pale cores on the carrots, noise, sharpening and JPEG. This renderer makes
such photos of a :class:`~pile_drake.vision.phone_photo_scene.PhoneScene`, with the truth
(:class:`~pile_drake.vision.phone_photo_scene.PhonePhoto`) the vision code should recover.

How: an undistorted pinhole image, supersampled and with room around it for the lens, in
linear light. Planar surfaces (table, sheet, board top, every face of every board side
and carrot prism) are textures warped by their plane's homography (``cv2.warpPerspective``)
and composited far to near with their coverage as alpha (painter's order; the pieces by
distance from the phone). Shadows and ambient occlusion are drawn in the board's and the
table's own top-view texture space, blurred there, and warped with them. Then the lens
(:func:`~pile_drake.vision.phone_photo_isp.lens_map`, a remap that agrees with
``cv2.projectPoints`` to ~1e-3 px) and the phone's processing
(:func:`~pile_drake.vision.phone_photo_isp.develop`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..pile.params import PileParams
from ..pile.pymunk_engine import PilePhysics
from ..pile.shapes import CarrotShapes
from . import phone_photo_looks as looks
from .marker_layout import CORNER_SIGNS
from .marker_sheet import _sheet_half, marker_sheet, sheet_homography
from .phone_photo_isp import develop, lens_map
from .phone_photo_scene import PhonePhoto, PhoneScene, camera_poses, scene_marker_corners

#: independent random streams, so that changing one part of a scene leaves the others
_STREAMS = ("pile", "wood", "table", "sheet", "carrots", "noise", "hands")
MM = 1e-3
X_AXIS, Y_AXIS, Z = np.eye(3)


def render_phone_photo(scene: PhoneScene) -> PhonePhoto:
    """The phone photo of ``scene`` and its truth; the same scene gives the same bits."""
    rng = {name: np.random.default_rng([scene.seed, k]) for k, name in enumerate(_STREAMS)}
    polygons, heights = carrot_pile(scene, rng["pile"])
    X_CB, X_before = camera_poses(scene)
    cam = scene.camera
    K, dist = cam.camera_matrix, np.asarray(cam.distortion, dtype=float)
    map_x, map_y = lens_map(K, dist, cam.image_size)
    supersample = 2 if np.prod(cam.image_size) <= 3_000_000 else 1
    view = _View.around(K, X_CB, map_x, map_y, supersample)
    light = _Lighting.of(scene)
    half = _physical_half(scene)
    near = np.array([[-scene.board.half, -scene.board.half, 0.0], [scene.board.half, -scene.board.half, 0.0]])
    density = float(view.density(near).max())  # canvas pixels per metre, largest on the board

    sheet, S, drawn = _marker_sheet(scene, density, rng["sheet"])
    canvas = np.empty((view.size[1], view.size[0], 3), np.float32)
    _draw_table(canvas, view, scene, light, rng["table"])
    if scene.markers.placement == "sheet_under":
        _draw_sheet(canvas, view, scene, light, sheet, S)
    _shade_ground(canvas, view, scene, light, half, 0.5 * density)
    vis, ao, D_shade = _board_shading(scene, polygons, heights, light, half, 0.5 * density)
    _draw_board(canvas, view, scene, light, half, density, (vis, ao, D_shade), sheet, S, rng["wood"])
    _draw_carrots(canvas, view, light, polygons, heights, (vis, ao, D_shade, half), 1.2 * density, rng["carrots"])
    corners = scene_marker_corners(scene, drawn)
    for marker_id in scene.markers.hidden_markers:
        _draw_hand(canvas, view, light, corners[marker_id], scene.marker_plane_height, rng["hands"])

    if supersample > 1:
        canvas = cv2.resize(
            canvas, (view.size[0] // supersample, view.size[1] // supersample), interpolation=cv2.INTER_AREA
        )
    canvas *= _light_falloff(view, light, canvas.shape[:2])[..., None]
    lens = cv2.remap(canvas, view.map_x, view.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    rgb, jpeg = develop(lens, cam, scene.light, rng["noise"])
    z = scene.marker_plane_height
    return PhonePhoto(
        rgb=rgb,
        jpeg_bytes=jpeg,
        camera_matrix=K,
        distortion=dist,
        X_CB=X_CB,
        X_CB_before_move=X_before,
        marker_plane_height=z,
        marker_corners={i: np.column_stack([c, np.full(4, z)]) for i, c in corners.items()},
        carrot_polygons=polygons,
        carrot_heights=heights,
        board_side=scene.board_side,
        scene=scene,
    )


def carrot_pile(scene: PhoneScene, rng: np.random.Generator) -> tuple[list[np.ndarray], np.ndarray]:
    """(footprints (k, 2) in B, heights (m)) of a pile from the simulator: spawned in the
    scene's square and settled, as data collection does."""
    pile = scene.carrots
    if pile.n_carrots == 0:
        return [], np.zeros(0)
    params = PileParams(count=pile.n_carrots, board_side=scene.board_side)
    physics = PilePhysics(params, CarrotShapes.random(params, rng))
    state = physics.settle(physics.spawn(rng, pile.center, pile.spread))
    polygons = physics.shapes.world_polygons(physics.carrot_poses(state))
    return polygons, pile.carrot_height * rng.uniform(0.85, 1.15, len(polygons))


def _physical_half(scene: PhoneScene) -> float:
    """Half side (m) of the wooden board: the working square, or one that holds the markers."""
    if scene.markers.placement == "sheet_under":
        return scene.board.half
    return _sheet_half(scene.markers.layout, scene.board) + 0.03


# ----------------------------------------------------------------------------- camera
@dataclass(frozen=True)
class _View:
    """The undistorted render canvas: intrinsics ``K`` (supersampled), pose, size (w, h),
    and the lens map from the photo's pixels into the canvas before supersampling."""

    K: np.ndarray
    X_CB: np.ndarray
    size: tuple[int, int]
    map_x: np.ndarray
    map_y: np.ndarray

    @staticmethod
    def around(K, X_CB, map_x, map_y, supersample: int) -> _View:
        # the canvas holds every point the lens maps into the photo, with room to interpolate
        ox = int(np.ceil(-map_x.min())) + 3
        oy = int(np.ceil(-map_y.min())) + 3
        w = int(np.ceil(map_x.max())) + ox + 4
        h = int(np.ceil(map_y.max())) + oy + 4
        s = supersample
        # canvas pixel u_d spans fine pixels s u_d .. s u_d + s - 1, centred at s u_d + (s - 1) / 2
        Kr = np.array([[s * K[0, 0], 0.0, s * (K[0, 2] + ox) + 0.5 * (s - 1)], [0.0, s * K[1, 1], 0.0], [0, 0, 1.0]])
        Kr[1, 2] = s * (K[1, 2] + oy) + 0.5 * (s - 1)
        view = _View(Kr, X_CB, (s * w, s * h), map_x + ox, map_y + oy)
        corners = np.array([[0, 0, 1], [s * w, 0, 1], [s * w, s * h, 1], [0, s * h, 1]], float)
        rays = corners @ np.linalg.inv(Kr).T @ X_CB[:3, :3]  # in B
        if np.any(rays[:, 2] > -0.15 * np.linalg.norm(rays, axis=1)):
            raise ValueError("the phone would see past the table's horizon: tilt it or turn it less")
        return view

    @property
    def position(self) -> np.ndarray:
        """The camera's position in B (m)."""
        return -self.X_CB[:3, :3].T @ self.X_CB[:3, 3]

    def density(self, points: np.ndarray) -> np.ndarray:
        """Canvas pixels per metre at points (n, 3) of B, facing the camera."""
        depth = points @ self.X_CB[2, :3] + self.X_CB[2, 3]
        return self.K[0, 0] / depth

    def patch_homography(self, origin, u, v, density: float, a0: float = 0.0, b0: float = 0.0) -> np.ndarray:
        """3 x 3 map from the pixels of a patch (``density`` per metre, centres at integers)
        of the plane ``origin + a u + b v`` (m), its pixel (0, 0) at (a0, b0), to canvas pixels."""
        R, t = self.X_CB[:3, :3], self.X_CB[:3, 3]
        plane = self.K @ np.column_stack([R @ u, R @ v, R @ origin + t])
        d = 1.0 / density
        return plane @ np.array([[d, 0.0, a0 + 0.5 * d], [0.0, d, b0 + 0.5 * d], [0.0, 0.0, 1.0]])

    def pixels(self, points: np.ndarray) -> np.ndarray:
        p = (np.asarray(points, float) @ self.X_CB[:3, :3].T + self.X_CB[:3, 3]) @ self.K.T
        return p[:, :2] / p[:, 2:3]


def _plane(view: _View, z: float) -> np.ndarray:
    """3 x 3 map from (x, y, 1) of the plane at height z of B to canvas pixels."""
    return view.patch_homography(np.array([0.0, 0.0, z]), X_AXIS, Y_AXIS, 1.0, -0.5, -0.5)


@dataclass(frozen=True)
class _Lighting:
    """A key light (direction ``L`` towards it, linear RGB ``key``) and sky (``ambient``)."""

    L: np.ndarray
    key: np.ndarray
    ambient: np.ndarray

    @staticmethod
    def of(scene: PhoneScene) -> _Lighting:
        key = 0.66 * np.array([1.0, 0.965, 0.9], np.float32)  # a window's sun, warmer than the sky
        return _Lighting(scene.light.direction, key, 0.36 * np.array([0.93, 1.0, 1.08], np.float32))

    def shade(self, normal, visible=1.0, occlusion=1.0) -> np.ndarray:
        """Irradiance (linear RGB) on a surface of unit ``normal``."""
        lit = max(float(np.dot(normal, self.L)), 0.0)
        return self.ambient * occlusion + self.key * lit * visible

    def half_vector(self, towards_camera: np.ndarray) -> np.ndarray:
        h = self.L + towards_camera / np.linalg.norm(towards_camera)
        return h / np.linalg.norm(h)


def _light_falloff(view: _View, light: _Lighting, shape) -> np.ndarray:
    """(h, w) brightness of the key light over the scene: ~10% brighter towards the lamp
    across the board (light falls off with distance from it), on the board plane."""
    h, w = shape
    s = view.size[0] // w
    step = 16
    u, v = np.meshgrid(np.arange(0, w + step, step, dtype=float), np.arange(0, h + step, step, dtype=float))
    H = _plane(view, 0.0)
    fine = np.stack([s * u + 0.5 * (s - 1), s * v + 0.5 * (s - 1)], axis=-1).reshape(-1, 1, 2)
    xy = cv2.perspectiveTransform(fine, np.linalg.inv(H)).reshape(u.shape + (2,))
    towards = light.L[:2] / max(np.linalg.norm(light.L[:2]), 1e-9)
    g = (1.0 + 0.2 * np.clip(xy @ towards, -1.0, 1.0)).astype(np.float32)
    return cv2.resize(g, (u.shape[1] * step, u.shape[0] * step), interpolation=cv2.INTER_LINEAR)[:h, :w]


# ----------------------------------------------------------------------------- compositing
def _roi(canvas, H, shape, margin: int = 2):
    h, w = shape
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]]).reshape(-1, 1, 2)
    q = cv2.perspectiveTransform(corners, H).reshape(-1, 2)
    x0, y0 = np.maximum(np.floor(q.min(axis=0)).astype(int) - margin, 0)
    x1 = min(int(np.ceil(q[:, 0].max())) + margin, canvas.shape[1])
    y1 = min(int(np.ceil(q[:, 1].max())) + margin, canvas.shape[0])
    if x1 <= x0 or y1 <= y0:
        return None
    T = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]]) @ H
    return (slice(y0, y1), slice(x0, x1)), T, (x1 - x0, y1 - y0)


def _composite(canvas, patch: np.ndarray, H: np.ndarray, tint=None) -> None:
    """Paint a premultiplied patch (h, w, 4: RGB, alpha; or h, w, 2: grey times ``tint``,
    alpha) over the canvas through the patch-to-canvas homography ``H``."""
    roi = _roi(canvas, H, patch.shape[:2])
    if roi is None:
        return
    where, T, size = roi
    warped = cv2.warpPerspective(patch, T, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    region = canvas[where]
    region *= 1.0 - warped[..., -1:]
    region += warped[..., :-1] if tint is None else warped[..., :1] * tint


def _with_alpha(rgb: np.ndarray, alpha: np.ndarray | None = None) -> np.ndarray:
    out = np.empty(rgb.shape[:2] + (4,), np.float32)
    if alpha is None:
        out[..., :3], out[..., 3] = rgb, 1.0
    else:
        out[..., :3], out[..., 3] = rgb * alpha[..., None], alpha
    return out


def _polygon_alpha(shape, polygon_px: np.ndarray) -> np.ndarray:
    """(h, w) coverage of a convex polygon given in patch pixels (centres at integers)."""
    mask = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(mask, np.round(polygon_px * 16).astype(np.int32), 255, cv2.LINE_AA, 4)
    return mask.astype(np.float32) / 255.0


class _TopView:
    """A square texture of half side ``half`` (m) around B's origin, row 0 at +y."""

    def __init__(self, half: float, density: float):
        self.n = max(int(np.ceil(2 * half * density)), 8)
        self.half, self.D = half, self.n / (2 * half)

    def px(self, xy) -> np.ndarray:
        xy = np.asarray(xy, float)
        return np.stack([(xy[..., 0] + self.half) * self.D - 0.5, (self.half - xy[..., 1]) * self.D - 0.5], axis=-1)

    def fill(self, image, polygons) -> None:
        for poly in polygons:
            cv2.fillConvexPoly(image, np.round(self.px(poly) * 16).astype(np.int32), 255, cv2.LINE_AA, 4)

    def sample(self, image, xy) -> float:
        c = min(max(int(round((xy[0] + self.half) * self.D - 0.5)), 0), self.n - 1)
        r = min(max(int(round((self.half - xy[1]) * self.D - 0.5)), 0), self.n - 1)
        return float(image[r, c])

    def homography(self, view: _View, z: float) -> np.ndarray:
        return view.patch_homography(np.array([-self.half, self.half, z]), X_AXIS, -Y_AXIS, self.D)


def _antialias(texture: np.ndarray, H: np.ndarray, levels: int = 4) -> np.ndarray:
    """The texture (rows along B's -y) blurred, row by row, as much as the canvas shrinks
    it there through ``H``: a warp samples a texture only at canvas pixels, and where the
    oblique view foreshortens it several texels to a pixel, edges would land up to half a
    pixel off and fine grain would alias."""
    h, w = texture.shape[:2]
    r = np.linspace(0.0, h - 1.0, 33)
    c = np.full_like(r, 0.5 * (w - 1))
    pts = np.concatenate([np.column_stack([c, r]), np.column_stack([c + 1, r]), np.column_stack([c, r + 1])])
    q = cv2.perspectiveTransform(pts.reshape(1, -1, 2), H).reshape(3, -1, 2)
    shrink = 1.0 / np.stack([np.linalg.norm(q[1] - q[0], axis=1), np.linalg.norm(q[2] - q[0], axis=1)])
    sigma = 0.5 * np.sqrt(np.clip(shrink**2 - 1.0, 0.0, None))  # (2, rows): across and along the rows
    top = sigma.max(axis=1)
    if top.max() < 0.25:
        return texture
    level = np.interp(np.arange(h), r, levels * np.max(sigma / np.maximum(top, 1e-9)[:, None], axis=0))
    lo = np.minimum(level.astype(int), levels - 1)
    weight = (level - lo).astype(np.float32).reshape((h,) + (1,) * (texture.ndim - 1))
    blurred = [texture] + [
        cv2.GaussianBlur(texture, (0, 0), sigmaX=max(k / levels * top[0], 0.01), sigmaY=max(k / levels * top[1], 0.01))
        for k in range(1, levels + 1)
    ]
    out = np.empty_like(texture)
    for k in range(levels):
        rows = lo == k
        out[rows] = blurred[k][rows] * (1.0 - weight[rows]) + blurred[k + 1][rows] * weight[rows]
    return out


def _blur(mask: np.ndarray, sigma_px: float) -> np.ndarray:
    return cv2.GaussianBlur(mask, (0, 0), max(sigma_px, 0.3))


# ----------------------------------------------------------------------------- table and sheet
def _draw_table(canvas, view: _View, scene: PhoneScene, light: _Lighting, rng) -> None:
    tile, metres = looks.table_texture(scene.table)
    tile = tile * light.shade(Z)
    a = rng.uniform(0, 2 * np.pi)
    u, v = np.array([np.cos(a), np.sin(a), 0.0]), np.array([np.sin(a), -np.cos(a), 0.0])
    origin = np.array([*rng.uniform(-1, 1, 2), -scene.board_thickness])
    H = view.patch_homography(origin, u, v, tile.shape[1] / metres)
    cv2.warpPerspective(tile, H, view.size, canvas, cv2.INTER_LINEAR, cv2.BORDER_REFLECT)


def _marker_sheet(scene: PhoneScene, density: float, rng):
    """(paper albedo, board-to-sheet homography S, marker corners as drawn (id -> (4, 2) in
    B, before the sheet's turn)) of the printed sheet as laid: each turned marker turned on
    it, and the sheet turned (a quarter turn of the square image about its centre, the
    board centre, so S stays the map of B to it)."""
    layout, board = scene.markers.layout, scene.board
    ppm = float(min(1000 * np.ceil(1.1 * density / 1000), 20000))  # whole pixels for the default layout
    sheet = marker_sheet(layout, board, ppm)
    S = sheet_homography(layout, board, ppm)
    S_inv = np.linalg.inv(S)
    drawn = {}
    for marker_id, sign in zip(layout.ids, CORNER_SIGNS):
        # the box marker_sheet drew (same rounding), in pixel-edge coordinates
        near, far = board.half + layout.gap, board.half + layout.gap + layout.marker_side
        xs, ys = sorted((sign[0] * near, sign[0] * far)), sorted((sign[1] * near, sign[1] * far))
        tl_br = cv2.perspectiveTransform(np.array([[[xs[0], ys[1]], [xs[1], ys[0]]]]), S)[0] + 0.5
        (c0, r0), (c1, _) = np.round(tl_br).astype(int)
        side = c1 - c0
        box = np.array([[c0, r0], [c0 + side, r0], [c0 + side, r0 + side], [c0, r0 + side]], float) - 0.5
        drawn[int(marker_id)] = cv2.perspectiveTransform(box.reshape(1, -1, 2), S_inv)[0]
        turn = scene.markers.turned_markers.get(int(marker_id), 0)
        if turn:
            block = sheet[r0 : r0 + side, c0 : c0 + side]
            block[:] = np.rot90(block, turn // 90)  # counterclockwise as seen from above (row 0 is +y)
    sheet = np.ascontiguousarray(np.rot90(sheet, scene.markers.sheet_turn_deg // 90))
    return looks.paper_albedo(sheet, rng), S, drawn


def _draw_sheet(canvas, view: _View, scene: PhoneScene, light: _Lighting, sheet, S) -> None:
    H = _plane(view, -scene.board_thickness) @ np.linalg.inv(S)
    _composite(canvas, _antialias(np.dstack([sheet, np.ones_like(sheet)]), H), H, looks.PAPER_TINT * light.shade(Z))


def _shade_ground(canvas, view: _View, scene: PhoneScene, light: _Lighting, half: float, density: float) -> None:
    """The board's shadow and contact darkening on what it stands on (z = -thickness)."""
    t = scene.board_thickness
    if t <= 0:
        return
    reach = 2 * t * np.linalg.norm(light.L[:2]) / light.L[2] + 0.03  # shadow and contact darkening end here
    top = _TopView(half + reach, density)
    square = CORNER_SIGNS * half
    foot, shadow = np.zeros((top.n, top.n), np.uint8), np.zeros((top.n, top.n), np.uint8)
    top.fill(foot, [square])
    top.fill(
        shadow, [cv2.convexHull(np.vstack([square, square - t * light.L[:2] / light.L[2]]).astype(np.float32))[:, 0]]
    )
    vis = 1.0 - _blur(shadow.astype(np.float32) / 255.0, (2 * MM + 0.1 * t) * top.D)
    ao = 1.0 - 0.5 * _blur(foot.astype(np.float32) / 255.0, (3 * MM + 0.2 * t) * top.D)
    ratio = (light.ambient * ao[..., None] + light.key * light.L[2] * vis[..., None]) / light.shade(Z)
    roi = _roi(canvas, top.homography(view, -t), ratio.shape[:2])
    if roi is not None:
        where, T, size = roi
        canvas[where] *= cv2.warpPerspective(
            ratio.astype(np.float32),
            T,
            size,
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=(1.0, 1.0, 1.0),
        )


# ----------------------------------------------------------------------------- board
def _board_shading(scene: PhoneScene, polygons, heights, light: _Lighting, half: float, density: float):
    """(key-light visibility, ambient occlusion, their top view) on the board's top: the
    pieces' shadows (each prism's footprint swept along the light) and contact darkening."""
    top = _TopView(half, density)
    foot, shadow = np.zeros((top.n, top.n), np.uint8), np.zeros((top.n, top.n), np.uint8)
    top.fill(foot, polygons)
    sweep = light.L[:2] / light.L[2]
    top.fill(
        shadow,
        [cv2.convexHull(np.vstack([p, p - h * sweep]).astype(np.float32))[:, 0] for p, h in zip(polygons, heights)],
    )
    f = foot.astype(np.float32) / 255.0
    vis = 1.0 - _blur(shadow.astype(np.float32) / 255.0, 1.0 * MM * top.D)
    ao = (1.0 - 0.5 * _blur(f, 3.0 * MM * top.D)) * (1.0 - 0.3 * _blur(f, 0.8 * MM * top.D))
    return vis, ao, top


def _draw_board(canvas, view, scene: PhoneScene, light: _Lighting, half, density, shading, sheet, S, rng) -> None:
    vis, ao, shade_view = shading
    t = scene.board_thickness
    r = min(3 * MM, t / 3)  # the top edge's round-over, as a chamfer
    strips = looks.wood_strips(half, rng)
    if t > 0:
        _draw_board_sides(canvas, view, scene, light, half, r, strips, density, rng)
    top = _TopView(half, density)
    albedo, _ = looks.wood_top(scene.wood, half, top.D, strips, rng)
    if scene.markers.placement == "on_board":
        _glue_stickers(albedo, top, scene, sheet, S)
    shade = light.ambient * ao[..., None] + light.key * light.L[2] * vis[..., None]
    albedo *= cv2.resize(shade.astype(np.float32), (top.n, top.n), interpolation=cv2.INTER_LINEAR)
    c = (-top.half + (np.arange(top.n) + 0.5) / top.D).astype(np.float32)
    edge = np.clip((half - r - np.abs(c)) * top.D + 0.5, 0.0, 1.0)
    H = top.homography(view, 0.0)
    _composite(canvas, _antialias(_with_alpha(albedo, edge[:, None] * edge[None, :]), H), H)


def _glue_stickers(albedo, top: _TopView, scene: PhoneScene, sheet, S) -> None:
    """Paint the markers, each on its square of paper one cell wider, onto the top's albedo."""
    layout = scene.markers.layout
    cell = layout.marker_side / (int(layout.dictionary.split("_")[1].split("X")[0]) + 2)
    paper = np.zeros(sheet.shape, np.float32)
    for poly in _sticker_squares(scene, S, cell):
        cv2.fillConvexPoly(paper, np.round(poly * 16).astype(np.int32), 1.0, cv2.LINE_8, 4)
    board_px = np.array([[top.D, 0, top.half * top.D - 0.5], [0, -top.D, top.half * top.D - 0.5], [0, 0, 1.0]])
    H = board_px @ np.linalg.inv(S)
    warped = cv2.warpPerspective(np.dstack([sheet * paper, paper]), H, (top.n, top.n), flags=cv2.INTER_LINEAR)
    alpha = warped[..., 1:2]
    albedo *= 1.0 - alpha
    albedo += warped[..., :1] * looks.PAPER_TINT


def _sticker_squares(scene: PhoneScene, S, cell: float):
    """Each marker's paper square (marker and one white cell around it) in sheet pixels."""
    board, layout = scene.board, scene.markers.layout
    near, far = board.half + layout.gap - cell, board.half + layout.gap + layout.marker_side + cell
    for sx, sy in CORNER_SIGNS:
        xs, ys = sorted((sx * near, sx * far)), sorted((sy * near, sy * far))
        square = np.array([[xs[0], ys[0]], [xs[1], ys[0]], [xs[1], ys[1]], [xs[0], ys[1]]])
        yield cv2.perspectiveTransform(square.reshape(1, -1, 2), S)[0]


def _draw_board_sides(canvas, view, scene, light: _Lighting, half, r, strips, density, rng) -> None:
    """The visible sides (below the round-over) and round-overs of the board, darker than
    the top: end grain, and facing away from a light above."""
    t = scene.board_thickness
    corners = CORNER_SIGNS[[3, 2, 1, 0]] * half  # counterclockwise from (-x, -y)
    camera = view.position
    for k in range(4):
        p, q = corners[k], corners[(k + 1) % 4]
        length = float(np.linalg.norm(q - p))
        u2 = (q - p) / length
        u, n = np.array([*u2, 0.0]), np.array([u2[1], -u2[0], 0.0])
        mid = np.array([*(0.5 * (p + q)), -0.5 * t])
        if np.dot(n, camera - mid) > 0:
            cols, rows = int(np.ceil(length * density)) + 2, max(int(np.ceil((t - r) * density)), 1)
            a = (np.arange(cols) - 0.5) / density
            depth = (r + (np.arange(rows) + 0.5) / density).astype(np.float32)
            albedo = looks.wood_end_grain(scene.wood, strips, p[0] + u2[0] * a, depth, rng)
            contact = 1.0 - 0.35 * np.exp(-(t - depth) / (5 * MM))
            rgb = albedo * (light.ambient * contact[:, None, None] + light.key * max(np.dot(n, light.L), 0.0))
            H = view.patch_homography(np.array([*p, -r]), u, -Z, density, -1.0 / density, 0.0)
            _composite(canvas, _with_alpha(rgb), H)
        nc = (n + Z) / np.sqrt(2)
        if r > 0 and np.dot(nc, camera - mid) > 0:
            v = (Z - n) / np.sqrt(2)
            cols, rows = int(np.ceil(length * density)) + 1, max(int(np.ceil(r * np.sqrt(2) * density)), 2)
            trapezoid = np.array([[0, 0], [length, 0], [length - r, r * np.sqrt(2)], [r, r * np.sqrt(2)]])
            alpha = _polygon_alpha((rows, cols), trapezoid * density - 0.5)
            a = (np.arange(cols) + 0.5) / density
            albedo = 1.3 * looks.wood_end_grain(
                scene.wood, strips, p[0] + u2[0] * a, np.full(rows, 0.03, np.float32), rng
            )
            _composite(
                canvas,
                _with_alpha(albedo * light.shade(nc), alpha),
                view.patch_homography(np.array([*p, -r]), u, v, density),
            )


# ----------------------------------------------------------------------------- carrots
def _draw_carrots(canvas, view: _View, light: _Lighting, polygons, heights, shading, density, rng) -> None:
    """Each piece an upright prism: its visible sides, then its top; far pieces first."""
    vis, ao, top_view, _ = shading
    camera = view.position
    order = np.argsort([-np.linalg.norm(p.mean(axis=0) - camera[:2]) for p in polygons])
    pieces = looks.carrot_looks(polygons, rng)
    for i in order:
        poly, h, look = polygons[i], float(heights[i]), pieces[i]
        for k in range(len(poly)):
            p, q = poly[k], poly[(k + 1) % len(poly)]
            length = float(np.linalg.norm(q - p))
            if length < 1e-5:
                continue
            u2 = (q - p) / length
            n2 = np.array([u2[1], -u2[0]])
            if np.dot(n2, camera[:2] - 0.5 * (p + q)) > 0:
                outside = 0.5 * (p + q) + 2 * MM * n2
                _draw_carrot_side(
                    canvas,
                    view,
                    light,
                    look,
                    p,
                    u2,
                    length,
                    h,
                    top_view.sample(vis, outside),
                    top_view.sample(ao, outside),
                    density,
                    rng,
                )
        _draw_carrot_top(canvas, view, light, look, poly, h, density, rng)


def _draw_carrot_side(canvas, view, light: _Lighting, look, p, u2, length, h, visible, occlusion, density, rng):
    u, n = np.array([*u2, 0.0]), np.array([u2[1], -u2[0], 0.0])
    cols, rows = (
        int(np.ceil(length * density)) + 2,
        max(int(np.ceil(h * density)), 2),
    )  # a texel over each end: no seams
    albedo = looks.carrot_side_albedo(look, (rows, cols), rng, density)
    above_base = (h - (np.arange(rows) + 0.5) / density).astype(np.float32)
    contact = (1.0 - 0.55 * np.exp(-above_base / (1.5 * MM)))[:, None, None]
    diffuse = light.ambient * occlusion * contact + light.key * max(np.dot(n, light.L), 0.0) * visible * (
        0.5 + 0.5 * contact
    )
    mid = np.array([*(p + 0.5 * length * u2), 0.5 * h])
    glint = looks.wet_glints(n, u, -Z, light.half_vector(view.position - mid), (rows, cols), rng, density)
    glint = np.asarray(glint)[..., None] * light.key * visible
    H = view.patch_homography(np.array([*p, h]), u, -Z, density, -1.0 / density, 0.0)
    _composite(canvas, _with_alpha(albedo * diffuse + glint), H)


def _draw_carrot_top(canvas, view, light: _Lighting, look, poly, h, density, rng):
    pad = 2.0 / density
    x0, y1 = poly[:, 0].min() - pad, poly[:, 1].max() + pad
    cols = int(np.ceil((poly[:, 0].max() + pad - x0) * density))
    rows = int(np.ceil((y1 - poly[:, 1].min() + pad) * density))
    x = x0 + (np.arange(cols) + 0.5) / density
    y = y1 - (np.arange(rows) + 0.5) / density
    xy = np.stack(np.meshgrid(x, y), axis=-1)
    alpha = _polygon_alpha((rows, cols), np.column_stack([(poly[:, 0] - x0), (y1 - poly[:, 1])]) * density - 0.5)
    albedo = looks.carrot_top_albedo(look, xy, rng, density)
    centre = np.array([*poly.mean(axis=0), h])
    glint = looks.wet_glints(
        look.tilt, X_AXIS, -Y_AXIS, light.half_vector(view.position - centre), (rows, cols), rng, density
    )
    glint = np.asarray(glint)[..., None] * light.key
    H = view.patch_homography(np.array([x0, y1, h]), X_AXIS, -Y_AXIS, density)
    _composite(canvas, _with_alpha(albedo * light.shade(Z) + glint, alpha), H)


# ----------------------------------------------------------------------------- hands
def _draw_hand(canvas, view: _View, light: _Lighting, corners_xy, z, rng) -> None:
    """A hand and forearm reaching in from the nearest edge of the photo to cover the
    marker at ``corners_xy`` (4, 2) on the plane z: skin, then a grey sleeve, round and lit
    from the key light's side, over a soft shadow cast away from the light."""
    middle = np.array([*corners_xy.mean(axis=0), z])
    quad = view.pixels(np.column_stack([corners_xy, np.full(4, z)]))
    centre = quad.mean(axis=0)
    radius = 1.35 * float(np.linalg.norm(quad - centre, axis=1).max())
    w, h = view.size
    edges = {(-1.0, 0.0): centre[0], (1.0, 0.0): w - centre[0], (0.0, -1.0): centre[1], (0.0, 1.0): h - centre[1]}
    direction = np.array(min(edges, key=edges.get))
    end = centre + direction * (max(w, h) + radius)
    away = np.diff(view.pixels(np.array([middle, middle - [*(0.05 * light.L[:2] / light.L[2]), 0.0]])), axis=0)[0]
    away /= max(np.linalg.norm(away), 1e-9)  # the image direction shadows fall in
    lo = np.maximum(np.floor(np.minimum(centre, end) - 2.5 * radius), 0).astype(int)
    hi = np.minimum(np.ceil(np.maximum(centre, end) + 2.5 * radius), [w, h]).astype(int)
    if np.any(hi <= lo):
        return
    ys, xs = np.mgrid[lo[1] : hi[1], lo[0] : hi[0]].astype(np.float32)
    region = canvas[lo[1] : hi[1], lo[0] : hi[0]]

    def capsule(cx, cy):  # (distance to the arm's axis, distance along it, signed across)
        rx, ry = xs - cx, ys - cy
        along = np.clip(rx * direction[0] + ry * direction[1], 0.0, None)
        return (
            np.hypot(rx - along * direction[0], ry - along * direction[1]),
            along,
            rx * direction[1] - ry * direction[0],
        )

    dist, _, _ = capsule(*(centre + 0.7 * radius * away))
    region *= (1.0 - 0.45 * _blur(np.clip(radius - dist, 0.0, 1.0), 0.4 * radius))[..., None]
    dist, along, across = capsule(*centre)
    alpha = np.clip(radius - dist + 0.5, 0.0, 1.0)[..., None]
    sideways = np.clip(across / radius, -1.0, 1.0)
    towards_light = -float(np.dot(away, [direction[1], -direction[0]]))  # the light's side, -1 .. 1
    lambert = np.clip(0.8 * np.sqrt(1.0 - sideways**2) + 0.6 * towards_light * sideways, 0.0, 1.0)[..., None]
    skin = looks.srgb_to_linear(looks.SKIN_SRGB).astype(np.float32)
    sleeve = looks.srgb_to_linear(looks.SLEEVE_SRGB).astype(np.float32)
    cuff = np.clip((along - 2.5 * radius) / (0.1 * radius), 0.0, 1.0)[..., None]
    texture = (
        1.0
        + np.where(cuff > 0, 0.08, 0.04) * looks.smooth_noise(rng, along.shape, 0.08 * radius, 0.08 * radius)[..., None]
    )
    colour = (skin + (sleeve - skin) * cuff) * texture
    region *= 1.0 - alpha
    region += colour * (light.ambient + light.key * (0.15 + 0.85 * lambert)) * alpha
