"""Phone photos of a real cutting board with diced carrots, with their exact truth (no Drake).

The package's own camera (:mod:`pile_drake.arm.camera`) lights the board straight down and
shows a thin, evenly lit board: the vision code was only ever tested on it. A phone photo
differs in every way that matters: an oblique view through a distorting lens, a thick
board whose sides and shadow show, grain in the wood, a key light from one side, wet
highlights and pale cores on the carrots, noise, sharpening and JPEG.
:func:`render_phone_photo` makes such photos of a
:class:`~pile_drake.vision.phone_photo_scene.PhoneScene`, with the truth
(:class:`~pile_drake.vision.phone_photo_scene.PhonePhoto`) the vision code should recover.

How: an undistorted pinhole image, supersampled and with room around it for the lens, in
linear light (:mod:`~pile_drake.vision.phone_photo_canvas`). Every surface is planar, a
texture (:mod:`~pile_drake.vision.phone_photo_looks`) warped by its plane's homography
and composited far to near with its coverage as alpha (painter's order; the pieces by
distance from the phone). Shadows and ambient occlusion are drawn in the board's and the
table's own top views, blurred there, and warped with them. Then the lens (a remap that
agrees with ``cv2.projectPoints`` to ~0.005 px) and the phone's processing
(:mod:`~pile_drake.vision.phone_photo_isp`).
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
from .marker_sheet import marker_sheet, sheet_homography
from .phone_photo_canvas import (
    X_AXIS,
    Y_AXIS,
    Z_AXIS,
    Canvas,
    Lighting,
    TopView,
    antialias,
    blur,
    composite,
    light_falloff,
    multiply,
    polygon_alpha,
    with_alpha,
)
from .phone_photo_isp import develop, lens_map
from .phone_photo_scene import PhonePhoto, PhoneScene, camera_poses, scene_marker_corners

#: independent random streams, so that changing one part of a scene leaves the others
_STREAMS = ("pile", "wood", "table", "sheet", "carrots", "noise", "hands")
MM = 1e-3


def render_phone_photo(scene: PhoneScene) -> PhonePhoto:
    """The phone photo of ``scene`` and its truth; the same scene gives the same bits."""
    rng = {name: np.random.default_rng([scene.seed, k]) for k, name in enumerate(_STREAMS)}
    polygons, heights = carrot_pile(scene, rng["pile"])
    X_CB, X_before = camera_poses(scene)
    cam = scene.camera
    K, distortion = cam.camera_matrix, np.asarray(cam.distortion, dtype=float)
    supersample = 2 if np.prod(cam.image_size) <= 3_000_000 else 1  # a 12 MP photo needs none
    canvas = Canvas.around(K, X_CB, *lens_map(K, distortion, cam.image_size), supersample)
    light = Lighting.towards(scene.light.direction)
    near = np.array([[-scene.board.half, -scene.board.half, 0.0], [scene.board.half, -scene.board.half, 0.0]])
    density = float(canvas.density(near).max())  # canvas pixels per metre, the most on the board
    detail = density / supersample  # the photo's pixels per metre there: textures need ~that
    grain = 1.2 * detail if supersample > 1 else 0.85 * detail  # texels of wood per metre (12 MP: soft)

    image = np.empty((canvas.size[1], canvas.size[0], 3), np.float32)
    sheet, S, drawn = _marker_sheet(scene, density, rng["sheet"])  # the canvas's: edges to measure
    _draw_table(image, canvas, scene, light, rng["table"])
    if scene.markers.placement == "sheet_under":
        _draw_sheet(image, canvas, scene, light, sheet, S)
    _shade_ground(image, canvas, scene, light)
    shading = _BoardShading.of(scene, polygons, heights, light, 0.7 * detail)
    _draw_board(image, canvas, scene, light, shading, grain, sheet, S, rng["wood"])
    _draw_carrots(image, canvas, light, polygons, heights, shading, 1.4 * detail, rng["carrots"])
    corners = scene_marker_corners(scene, drawn)
    for marker_id in scene.markers.hidden_markers:
        _draw_hand(image, canvas, light, corners[marker_id], scene.marker_plane_height, rng["hands"])

    if supersample > 1:
        image = cv2.resize(
            image, (canvas.size[0] // supersample, canvas.size[1] // supersample), interpolation=cv2.INTER_AREA
        )
    image *= light_falloff(canvas, light, image.shape[:2])[..., None]
    # bilinear: a cubic remap rings below zero on dark wood beside white paper (orange fringes)
    lens = cv2.remap(image, canvas.map_x, canvas.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    rgb, jpeg = develop(lens, cam, scene.light, rng["noise"])
    z = scene.marker_plane_height
    return PhonePhoto(
        rgb=rgb,
        jpeg_bytes=jpeg,
        camera_matrix=K,
        distortion=distortion,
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


def physical_half(scene: PhoneScene) -> float:
    """Half side (m) of the wooden board: the working square on a sheet, or a bigger board
    that holds the glued markers with 5 cm of wood beyond them."""
    if scene.markers.placement == "sheet_under":
        return scene.board.half
    return scene.markers.layout.extent(scene.board) + 0.05


# ----------------------------------------------------------------------------- table and sheet
def _draw_table(image, canvas: Canvas, scene: PhoneScene, light: Lighting, rng) -> None:
    """The table (a real photo, tiled mirrored, turned and shifted at random) over the
    whole canvas, in the plane the board stands on."""
    tile, metres = looks.table_texture(scene.table)
    tile = tile * light.shade(Z_AXIS)
    a = rng.uniform(0, 2 * np.pi)
    u, v = np.array([np.cos(a), np.sin(a), 0.0]), np.array([np.sin(a), -np.cos(a), 0.0])
    origin = np.array([*rng.uniform(-1, 1, 2), -scene.board_thickness])
    H = canvas.patch_homography(origin, u, v, tile.shape[1] / metres)
    cv2.warpPerspective(tile, H, canvas.size, image, cv2.INTER_LINEAR, cv2.BORDER_REFLECT)


def _marker_sheet(scene: PhoneScene, density: float, rng):
    """(paper albedo, board-to-sheet homography S, marker corners as drawn: id -> (4, 2)
    in B before the sheet's turn) of the printed sheet as laid: each turned marker turned
    on it, and the sheet turned (a quarter turn of the square image about its centre, the
    board centre, so S stays the map of B onto it)."""
    layout, board = scene.markers.layout, scene.board
    ppm = float(min(1000 * np.ceil(1.1 * density / 1000), 20000))  # whole pixels for the default layout
    sheet = marker_sheet(layout, board, ppm)
    S = sheet_homography(layout, board, ppm)
    drawn = {}
    for marker_id, (sx, sy) in zip(layout.ids, CORNER_SIGNS):
        # the box marker_sheet drew (rounded the same way), in pixel-edge coordinates
        near, far = board.half + layout.gap, board.half + layout.gap + layout.marker_side
        xs, ys = sorted((sx * near, sx * far)), sorted((sy * near, sy * far))
        edges = cv2.perspectiveTransform(np.array([[[xs[0], ys[1]], [xs[1], ys[0]]]]), S)[0] + 0.5
        (c0, r0), (c1, _) = np.round(edges).astype(int)
        side = c1 - c0
        box = np.array([[c0, r0], [c0 + side, r0], [c0 + side, r0 + side], [c0, r0 + side]], float) - 0.5
        drawn[int(marker_id)] = cv2.perspectiveTransform(box.reshape(1, -1, 2), np.linalg.inv(S))[0]
        turn = int(scene.markers.turned_markers.get(int(marker_id), 0))
        if turn:
            block = sheet[r0 : r0 + side, c0 : c0 + side]
            block[:] = np.rot90(block, turn // 90)  # counterclockwise seen from above (row 0 is +y)
    sheet = np.ascontiguousarray(np.rot90(sheet, int(scene.markers.sheet_turn_deg) // 90))
    return looks.paper_albedo(sheet, rng), S, drawn


def _draw_sheet(image, canvas: Canvas, scene: PhoneScene, light: Lighting, sheet, S) -> None:
    H = canvas.plane_homography(-scene.board_thickness) @ np.linalg.inv(S)
    patch = antialias(np.dstack([sheet, np.ones_like(sheet)]), H)
    composite(image, patch, H, looks.PAPER_TINT * light.shade(Z_AXIS))


def _shade_ground(image, canvas: Canvas, scene: PhoneScene, light: Lighting) -> None:
    """The board's shadow and contact darkening on what it stands on (z = -thickness)."""
    t, half = scene.board_thickness, physical_half(scene)
    if t <= 0:
        return
    sweep = light.L[:2] / light.L[2]
    penumbra, contact = 2 * MM + 0.1 * t, 3 * MM + 0.2 * t  # blur (m) of the shadow's edge, of the darkening
    top = TopView(half + 2 * t * np.linalg.norm(sweep) + 0.03, 3.0 / penumbra)  # both end within; smooth
    square = CORNER_SIGNS * half
    foot, shadow = np.zeros((top.n, top.n), np.uint8), np.zeros((top.n, top.n), np.uint8)
    top.fill(foot, [square])
    top.fill(shadow, [cv2.convexHull(np.vstack([square, square - t * sweep]).astype(np.float32))[:, 0]])
    vis = 1.0 - blur(shadow.astype(np.float32) / 255.0, penumbra * top.D)
    ao = 1.0 - 0.5 * blur(foot.astype(np.float32) / 255.0, contact * top.D)
    ratio = (light.ambient * ao[..., None] + light.key * light.L[2] * vis[..., None]) / light.shade(Z_AXIS)
    # only the ring round the board: inside it the board hides the ground, outside it is lit
    H, inner = top.homography(canvas, -t), int(np.clip(top.texels([-half + 0.01, 0.0])[0], 1, top.n // 2))
    for rows in (slice(0, inner), slice(top.n - inner, top.n)):
        multiply(image, ratio[rows], H @ _shift(0, rows.start))
    for cols in (slice(0, inner), slice(top.n - inner, top.n)):
        multiply(image, ratio[inner : top.n - inner, cols], H @ _shift(cols.start, inner))


def _shift(cols: int, rows: int) -> np.ndarray:
    """3 x 3 map from a sub-texture's texels to the texture's, the sub-texture starting there."""
    return np.array([[1.0, 0.0, cols], [0.0, 1.0, rows], [0.0, 0.0, 1.0]])


# ----------------------------------------------------------------------------- board
@dataclass(frozen=True)
class _BoardShading:
    """On the board's top view ``top``: how much each texel sees of the key light
    (``visible``: the pieces' shadows, each prism's footprint swept along the light) and
    of the sky (``open_sky``: darker at the pieces' feet and between them)."""

    visible: np.ndarray
    open_sky: np.ndarray
    top: TopView

    @staticmethod
    def of(scene: PhoneScene, polygons, heights, light: Lighting, density: float) -> _BoardShading:
        top = TopView(physical_half(scene), density)
        foot, shadow = np.zeros((top.n, top.n), np.uint8), np.zeros((top.n, top.n), np.uint8)
        top.fill(foot, polygons)
        sweep = light.L[:2] / light.L[2]
        top.fill(
            shadow,
            [cv2.convexHull(np.vstack([p, p - h * sweep]).astype(np.float32))[:, 0] for p, h in zip(polygons, heights)],
        )
        f = foot.astype(np.float32) / 255.0
        visible = 1.0 - blur(shadow.astype(np.float32) / 255.0, 1.0 * MM * top.D)
        open_sky = (1.0 - 0.5 * blur(f, 3.0 * MM * top.D)) * (1.0 - 0.3 * blur(f, 0.8 * MM * top.D))
        return _BoardShading(visible, open_sky, top)

    def irradiance(self, light: Lighting) -> np.ndarray:
        """(n, n, 3) linear light falling on the board's top."""
        return light.ambient * self.open_sky[..., None] + light.key * light.L[2] * self.visible[..., None]

    def at(self, xy) -> tuple[float, float]:
        """(visible, open_sky) at board point ``xy``."""
        return self.top.sample(self.visible, xy), self.top.sample(self.open_sky, xy)


def _draw_board(image, canvas: Canvas, scene, light: Lighting, shading: _BoardShading, density, sheet, S, rng):
    """The wooden board: its visible sides and round-overs, then its top (the markers
    glued on it, for ``on_board``), lit and shaded by the pieces."""
    t, half = scene.board_thickness, physical_half(scene)
    r = min(3 * MM, t / 3)  # the top edge's round-over, drawn as a chamfer
    strips = looks.WoodStrips.random(scene.wood, half, rng)
    if t > 0:
        _draw_board_sides(image, canvas, scene, light, half, r, strips, density, rng)
    top = TopView(half, density)
    albedo, _ = looks.wood_top(scene.wood, strips, half, top.D, rng)
    if scene.markers.placement == "on_board":
        _glue_stickers(albedo, top, scene, sheet, S)
    albedo *= cv2.resize(shading.irradiance(light).astype(np.float32), (top.n, top.n), interpolation=cv2.INTER_LINEAR)
    inset = np.clip((half - r - np.abs(top.coordinates())) * top.D + 0.5, 0.0, 1.0)
    H = top.homography(canvas, 0.0)
    composite(image, antialias(with_alpha(albedo, inset[:, None] * inset[None, :]), H), H)


def _glue_stickers(albedo, top: TopView, scene: PhoneScene, sheet, S) -> None:
    """Paint the markers, each on its paper square one cell wider, onto the top's albedo."""
    layout, board = scene.markers.layout, scene.board
    cell = layout.marker_side / (int(layout.dictionary.split("_")[1].split("X")[0]) + 2)
    near, far = board.half + layout.gap - cell, board.half + layout.gap + layout.marker_side + cell
    to_texels = top.to_texels() @ np.linalg.inv(S)
    for sx, sy in CORNER_SIGNS:  # the squares are where the markers are, whatever the sheet's turn
        xs, ys = sorted((sx * near, sx * far)), sorted((sy * near, sy * far))
        edges = cv2.perspectiveTransform(np.array([[[xs[0], ys[1]], [xs[1], ys[0]]]]), S)[0] + 0.5
        (c0, r0), (c1, r1) = np.round(edges).astype(int)  # the paper square, cut along sheet pixels
        paper = sheet[r0:r1, c0:c1]
        composite(albedo, np.dstack([paper, np.ones_like(paper)]), to_texels @ _shift(c0, r0), looks.PAPER_TINT)


def _draw_board_sides(image, canvas: Canvas, scene, light: Lighting, half, r, strips, density, rng) -> None:
    """The board's visible sides (below the round-over) and round-overs: darker than the
    top, end grain facing away from a light above."""
    t = scene.board_thickness
    corners = CORNER_SIGNS[[3, 2, 1, 0]] * half  # counterclockwise from (-x, -y)
    camera = canvas.position
    for k in range(4):
        p, q = corners[k], corners[(k + 1) % 4]
        length = float(np.linalg.norm(q - p))
        u2 = (q - p) / length
        u, n = np.array([*u2, 0.0]), np.array([u2[1], -u2[0], 0.0])
        mid = np.array([*(0.5 * (p + q)), -0.5 * t])
        if np.dot(n, camera - mid) > 0:
            cols, rows = int(np.ceil(length * density)) + 2, max(int(np.ceil((t - r) * density)), 1)
            depth = (r + (np.arange(rows) + 0.5) / density).astype(np.float32)
            along = p[0] + u2[0] * (np.arange(cols) - 0.5) / density  # x along the side (constant on the x sides)
            albedo = looks.wood_end_grain(scene.wood, strips, along, depth, rng)
            contact = 1.0 - 0.35 * np.exp(-(t - depth) / (5 * MM))  # the table's shade under the board
            rgb = albedo * (light.ambient * contact[:, None, None] + light.key * max(np.dot(n, light.L), 0.0))
            H = canvas.patch_homography(np.array([*p, -r]), u, -Z_AXIS, density, -1.0 / density, 0.0)
            composite(image, with_alpha(rgb), H)
        bevel = (n + Z_AXIS) / np.sqrt(2)
        if r > 0 and np.dot(bevel, camera - (mid + [0.0, 0.0, 0.5 * (t - r)])) > 0:
            cols, rows = int(np.ceil(length * density)) + 1, max(int(np.ceil(r * np.sqrt(2) * density)), 2)
            trapezoid = np.array([[0, 0], [length, 0], [length - r, r * np.sqrt(2)], [r, r * np.sqrt(2)]])
            alpha = polygon_alpha((rows, cols), trapezoid * density - 0.5)
            along = p[0] + u2[0] * (np.arange(cols) + 0.5) / density
            albedo = 1.3 * looks.wood_end_grain(scene.wood, strips, along, np.full(rows, 0.03, np.float32), rng)
            H = canvas.patch_homography(np.array([*p, -r]), u, (Z_AXIS - n) / np.sqrt(2), density)
            composite(image, with_alpha(albedo * light.shade(bevel), alpha), H)


# ----------------------------------------------------------------------------- carrots
def _draw_carrots(image, canvas: Canvas, light: Lighting, polygons, heights, shading: _BoardShading, density, rng):
    """Each piece an upright prism: its visible sides, then its top; far pieces first."""
    camera = canvas.position
    order = np.argsort([-np.linalg.norm(p.mean(axis=0) - camera[:2]) for p in polygons])
    pieces = looks.carrot_looks(polygons, rng)
    for i in order:
        poly, h, look = polygons[i], float(heights[i]), pieces[i]
        for k in range(len(poly)):
            p, q = poly[k], poly[(k + 1) % len(poly)]
            length = float(np.linalg.norm(q - p))
            u2 = (q - p) / max(length, 1e-9)
            if length > 1e-5 and np.dot([u2[1], -u2[0]], camera[:2] - 0.5 * (p + q)) > 0:
                # what the side sees of the light and sky: the board's just in front of it
                lit = shading.at(0.5 * (p + q) + 2 * MM * np.array([u2[1], -u2[0]]))
                _draw_carrot_side(image, canvas, light, look, p, u2, length, h, lit, density, rng)
        _draw_carrot_top(image, canvas, light, look, poly, h, density, rng)


def _draw_carrot_side(image, canvas: Canvas, light: Lighting, look, p, u2, length, h, lit, density, rng):
    visible, open_sky = lit
    u, n = np.array([*u2, 0.0]), np.array([u2[1], -u2[0], 0.0])
    cols, rows = (
        int(np.ceil(length * density)) + 2,
        max(int(np.ceil(h * density)), 2),
    )  # a texel over each end: no seams
    albedo = looks.carrot_side_albedo(look, (rows, cols), rng, density)
    above_base = (h - (np.arange(rows) + 0.5) / density).astype(np.float32)
    contact = (1.0 - 0.55 * np.exp(-above_base / (1.5 * MM)))[:, None, None]
    key = light.key * max(float(np.dot(n, light.L)), 0.0) * visible
    diffuse = light.ambient * open_sky * contact + key * (0.5 + 0.5 * contact)
    mid = np.array([*(p + 0.5 * length * u2), 0.5 * h])
    glint = looks.wet_glints(n, u, -Z_AXIS, light.half_vector(canvas.position - mid), (rows, cols), rng, density)
    rgb = albedo * diffuse + np.asarray(glint)[..., None] * light.key * visible
    composite(image, with_alpha(rgb), canvas.patch_homography(np.array([*p, h]), u, -Z_AXIS, density, -1.0 / density))


def _draw_carrot_top(image, canvas: Canvas, light: Lighting, look, poly, h, density, rng):
    pad = 2.0 / density
    x0, y1 = poly[:, 0].min() - pad, poly[:, 1].max() + pad
    cols = int(np.ceil((poly[:, 0].max() + pad - x0) * density))
    rows = int(np.ceil((y1 - poly[:, 1].min() + pad) * density))
    xy = np.stack(np.meshgrid(x0 + (np.arange(cols) + 0.5) / density, y1 - (np.arange(rows) + 0.5) / density), axis=-1)
    alpha = polygon_alpha((rows, cols), np.column_stack([poly[:, 0] - x0, y1 - poly[:, 1]]) * density - 0.5)
    albedo = looks.carrot_top_albedo(look, xy, rng, density)
    towards_camera = canvas.position - [*poly.mean(axis=0), h]
    glint = looks.wet_glints(look.tilt, X_AXIS, -Y_AXIS, light.half_vector(towards_camera), (rows, cols), rng, density)
    rgb = albedo * light.shade(Z_AXIS) + np.asarray(glint)[..., None] * light.key
    composite(image, with_alpha(rgb, alpha), canvas.patch_homography(np.array([x0, y1, h]), X_AXIS, -Y_AXIS, density))


# ----------------------------------------------------------------------------- hands
def _draw_hand(image, canvas: Canvas, light: Lighting, corners_xy, z, rng) -> None:
    """A hand and forearm reaching in from the nearest edge of the photo to cover the
    marker at ``corners_xy`` (4, 2) on the plane z: skin, then a grey sleeve, round and lit
    from the key light's side, over a soft shadow cast away from the light."""
    middle = np.array([*corners_xy.mean(axis=0), z])
    quad = canvas.pixels(np.column_stack([corners_xy, np.full(4, z)]))
    centre = quad.mean(axis=0)
    radius = 1.35 * float(np.linalg.norm(quad - centre, axis=1).max())
    w, h = canvas.size
    edges = {(-1.0, 0.0): centre[0], (1.0, 0.0): w - centre[0], (0.0, -1.0): centre[1], (0.0, 1.0): h - centre[1]}
    direction = np.array(min(edges, key=edges.get))
    end = centre + direction * (max(w, h) + radius)
    away = np.diff(canvas.pixels(np.array([middle, middle - [*(0.05 * light.L[:2] / light.L[2]), 0.0]])), axis=0)[0]
    away /= max(np.linalg.norm(away), 1e-9)  # the image direction shadows fall in
    lo = np.maximum(np.floor(np.minimum(centre, end) - 2.5 * radius), 0).astype(int)
    hi = np.minimum(np.ceil(np.maximum(centre, end) + 2.5 * radius), [w, h]).astype(int)
    if np.any(hi <= lo):
        return
    ys, xs = np.mgrid[lo[1] : hi[1], lo[0] : hi[0]].astype(np.float32)
    region = image[lo[1] : hi[1], lo[0] : hi[0]]

    def capsule(cx, cy):  # (distance to the arm's axis, distance along it, signed across)
        rx, ry = xs - cx, ys - cy
        along = np.clip(rx * direction[0] + ry * direction[1], 0.0, None)
        return (
            np.hypot(rx - along * direction[0], ry - along * direction[1]),
            along,
            rx * direction[1] - ry * direction[0],
        )

    dist, _, _ = capsule(*(centre + 0.7 * radius * away))
    region *= (1.0 - 0.45 * np.clip(0.5 + (radius - dist) / (0.8 * radius), 0.0, 1.0))[..., None]  # soft-edged
    dist, along, across = capsule(*centre)
    alpha = np.clip(radius - dist + 0.5, 0.0, 1.0)[..., None]
    sideways = np.clip(across / radius, -1.0, 1.0)
    towards_light = -float(np.dot(away, [direction[1], -direction[0]]))  # the light's side, -1 .. 1
    lambert = np.clip(0.8 * np.sqrt(1.0 - sideways**2) + 0.6 * towards_light * sideways, 0.0, 1.0)[..., None]
    skin = looks.srgb_to_linear(looks.SKIN_SRGB).astype(np.float32)
    sleeve = looks.srgb_to_linear(looks.SLEEVE_SRGB).astype(np.float32)
    cuff = np.clip((along - 2.5 * radius) / (0.1 * radius), 0.0, 1.0)[..., None]
    grain = (
        np.where(cuff > 0, 0.08, 0.04) * looks.smooth_noise(rng, along.shape, 0.08 * radius, 0.08 * radius)[..., None]
    )
    colour = (skin + (sleeve - skin) * cuff) * (1.0 + grain)
    region *= 1.0 - alpha
    region += colour * (light.ambient + light.key * (0.15 + 0.85 * lambert)) * alpha
