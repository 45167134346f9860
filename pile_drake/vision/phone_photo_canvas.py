"""The phone photo's render canvas: an undistorted pinhole image in linear light, and how
a textured planar patch, a top-view texture and the light get onto it.

Every surface of the scene is planar (table, sheet, board faces, carrot prism faces), so
each is drawn as one texture warped by its plane's homography (``cv2.warpPerspective``)
and composited, premultiplied, with its coverage as alpha. Pixel centres sit at integer
coordinates everywhere, in textures and on the canvas, as in OpenCV."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

X_AXIS, Y_AXIS, Z_AXIS = np.eye(3)


@dataclass(frozen=True)
class Canvas:
    """The undistorted render canvas of a camera at pose ``X_CB``: intrinsics ``K``
    (``supersample`` times the photo's), size (w, h), and the lens map (``map_x``,
    ``map_y``) from the photo's pixels into the canvas once shrunk back by ``supersample``."""

    K: np.ndarray
    X_CB: np.ndarray
    size: tuple[int, int]
    supersample: int
    map_x: np.ndarray
    map_y: np.ndarray

    @staticmethod
    def around(K, X_CB, map_x, map_y, supersample: int) -> Canvas:
        """The canvas that holds every point the lens maps into the photo (``map_x``,
        ``map_y`` in pinhole pixels of ``K``), with room to interpolate."""
        ox, oy = int(np.ceil(-map_x.min())) + 3, int(np.ceil(-map_y.min())) + 3
        w, h = int(np.ceil(map_x.max())) + ox + 4, int(np.ceil(map_y.max())) + oy + 4
        s = supersample
        # a shrunk pixel u spans canvas pixels s u .. s u + s - 1, centred at s u + (s - 1) / 2
        Kc = np.diag([s, s, 1.0]) @ (np.asarray(K, float) + [[0, 0, ox], [0, 0, oy], [0, 0, 0]])
        Kc[:2, 2] += 0.5 * (s - 1)
        canvas = Canvas(Kc, X_CB, (s * w, s * h), s, map_x + ox, map_y + oy)
        corners = np.array([[0, 0, 1], [s * w, 0, 1], [s * w, s * h, 1], [0, s * h, 1]], float)
        rays = corners @ np.linalg.inv(Kc).T @ X_CB[:3, :3]  # in B
        if np.any(rays[:, 2] > -0.15 * np.linalg.norm(rays, axis=1)):
            raise ValueError("the phone would see past the table's horizon: tilt it or turn it less")
        return canvas

    @property
    def position(self) -> np.ndarray:
        """The camera's position in B (m)."""
        return -self.X_CB[:3, :3].T @ self.X_CB[:3, 3]

    def density(self, points: np.ndarray) -> np.ndarray:
        """Canvas pixels per metre at points (n, 3) of B, on a surface facing the camera."""
        return self.K[0, 0] / (points @ self.X_CB[2, :3] + self.X_CB[2, 3])

    def patch_homography(self, origin, u, v, density: float, a0: float = 0.0, b0: float = 0.0) -> np.ndarray:
        """3 x 3 map to canvas pixels from the pixels of a texture of the plane ``origin +
        a u + b v`` (points and unit axes in B, m), ``density`` texels per metre, its
        texel (0, 0) centred at (a0, b0) + half a texel."""
        R, t = self.X_CB[:3, :3], self.X_CB[:3, 3]
        plane = self.K @ np.column_stack([R @ u, R @ v, R @ origin + t])
        d = 1.0 / density
        return plane @ np.array([[d, 0.0, a0 + 0.5 * d], [0.0, d, b0 + 0.5 * d], [0.0, 0.0, 1.0]])

    def plane_homography(self, z: float) -> np.ndarray:
        """3 x 3 map from (x, y, 1) of the plane at height z of B to canvas pixels."""
        return self.patch_homography(np.array([0.0, 0.0, z]), X_AXIS, Y_AXIS, 1.0, -0.5, -0.5)

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """Canvas pixels (n, 2) of points (n, 3) of B."""
        p = (np.asarray(points, float) @ self.X_CB[:3, :3].T + self.X_CB[:3, 3]) @ self.K.T
        return p[:, :2] / p[:, 2:3]


@dataclass(frozen=True)
class Lighting:
    """A key light (unit direction ``L`` towards it, linear RGB ``key``) and the sky's
    light from all around (``ambient``)."""

    L: np.ndarray
    key: np.ndarray
    ambient: np.ndarray

    @staticmethod
    def towards(direction: np.ndarray) -> Lighting:
        key = 0.66 * np.array([1.0, 0.965, 0.9], np.float32)  # a window's sun, warmer than the sky
        return Lighting(np.asarray(direction, float), key, 0.36 * np.array([0.93, 1.0, 1.08], np.float32))

    def shade(self, normal, visible=1.0, occlusion=1.0) -> np.ndarray:
        """Irradiance (linear RGB) on a surface of unit ``normal``, ``visible`` to the key
        light and ``occlusion`` of the sky left open."""
        return self.ambient * occlusion + self.key * max(float(np.dot(normal, self.L)), 0.0) * visible

    def half_vector(self, towards_camera: np.ndarray) -> np.ndarray:
        """The unit vector half way between the light and the camera (Blinn's highlight)."""
        h = self.L + towards_camera / np.linalg.norm(towards_camera)
        return h / np.linalg.norm(h)


def roi(canvas: np.ndarray, H: np.ndarray, shape, margin: int = 2):
    """(canvas slices, H moved to them, their (w, h)) of the canvas region a patch of
    ``shape`` covers through ``H``, or None if it covers none."""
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


def composite(canvas: np.ndarray, patch: np.ndarray, H: np.ndarray, tint=None) -> None:
    """Paint a premultiplied patch (h, w, 4: RGB, alpha; or h, w, 2: grey times ``tint``,
    alpha) over the canvas through the patch-to-canvas homography ``H``."""
    where = roi(canvas, H, patch.shape[:2])
    if where is None:
        return
    region, T, size = where
    warped = cv2.warpPerspective(patch, T, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    target = canvas[region]
    target *= 1.0 - warped[..., -1:]
    target += warped[..., :-1] if tint is None else warped[..., :1] * tint


def multiply(canvas: np.ndarray, factor: np.ndarray, H: np.ndarray) -> None:
    """Multiply the canvas by an (h, w, 3) ``factor`` texture seen through ``H`` (1 outside it)."""
    where = roi(canvas, H, factor.shape[:2])
    if where is not None:
        region, T, size = where
        canvas[region] *= cv2.warpPerspective(
            factor.astype(np.float32), T, size, flags=cv2.INTER_LINEAR, borderValue=(1.0, 1.0, 1.0)
        )


def with_alpha(rgb: np.ndarray, alpha: np.ndarray | None = None) -> np.ndarray:
    """The premultiplied (h, w, 4) patch of colour ``rgb`` (h, w, 3) and coverage ``alpha``."""
    out = np.empty(rgb.shape[:2] + (4,), np.float32)
    if alpha is None:
        out[..., :3], out[..., 3] = rgb, 1.0
    else:
        out[..., :3], out[..., 3] = rgb * alpha[..., None], alpha
    return out


def polygon_alpha(shape, polygon_px: np.ndarray) -> np.ndarray:
    """(h, w) float32 coverage of a convex polygon given in texels (centres at integers)."""
    mask = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(mask, np.round(polygon_px * 16).astype(np.int32), 255, cv2.LINE_AA, 4)
    return mask.astype(np.float32) / 255.0


def blur(mask: np.ndarray, sigma_px: float) -> np.ndarray:
    return cv2.GaussianBlur(mask, (0, 0), max(sigma_px, 0.3))


class TopView:
    """A square top-view texture of half side ``half`` (m) around B's origin, row 0 at +y,
    ``n`` texels a side (``D`` per metre, about the density asked for)."""

    def __init__(self, half: float, density: float):
        self.n = max(int(np.ceil(2 * half * density)), 8)
        self.half, self.D = half, self.n / (2 * half)

    def texels(self, xy) -> np.ndarray:
        """Texel coordinates (col, row) of board points (..., 2)."""
        xy = np.asarray(xy, float)
        return np.stack([(xy[..., 0] + self.half) * self.D - 0.5, (self.half - xy[..., 1]) * self.D - 0.5], axis=-1)

    def coordinates(self) -> np.ndarray:
        """x (m) of every column's centre, float32 (row i's y is column i's x negated)."""
        return (-self.half + (np.arange(self.n) + 0.5) / self.D).astype(np.float32)

    def fill(self, image: np.ndarray, polygons) -> None:
        """Fill convex board polygons (k, 2) into a uint8 top-view ``image`` (255, antialiased)."""
        for poly in polygons:
            cv2.fillConvexPoly(image, np.round(self.texels(poly) * 16).astype(np.int32), 255, cv2.LINE_AA, 4)

    def sample(self, image: np.ndarray, xy) -> float:
        """The texel nearest to board point ``xy`` (2,), clamped to the texture."""
        c = min(max(int(round((xy[0] + self.half) * self.D - 0.5)), 0), self.n - 1)
        r = min(max(int(round((self.half - xy[1]) * self.D - 0.5)), 0), self.n - 1)
        return float(image[r, c])

    def homography(self, canvas: Canvas, z: float) -> np.ndarray:
        """Texel to canvas pixel map of this texture laid at height z."""
        return canvas.patch_homography(np.array([-self.half, self.half, z]), X_AXIS, -Y_AXIS, self.D)

    def to_texels(self) -> np.ndarray:
        """3 x 3 map from (x, y, 1) of B to texels."""
        D, e = self.D, self.half * self.D - 0.5
        return np.array([[D, 0.0, e], [0.0, -D, e], [0.0, 0.0, 1.0]])


def antialias(texture: np.ndarray, H: np.ndarray, levels: int = 4) -> np.ndarray:
    """The texture (rows along B's -y) blurred, row by row, as much as the canvas shrinks
    it there through ``H``: a warp samples a texture only at canvas pixels, and where the
    oblique view foreshortens it several texels to a pixel, edges would land up to half a
    pixel off and fine grain would alias. Rows are blended between ``levels`` blurs."""
    h, w = texture.shape[:2]
    r = np.linspace(0.0, h - 1.0, 33)
    c = np.full_like(r, 0.5 * (w - 1))
    pts = np.concatenate([np.column_stack([c, r]), np.column_stack([c + 1, r]), np.column_stack([c, r + 1])])
    q = cv2.perspectiveTransform(pts.reshape(1, -1, 2), H).reshape(3, -1, 2)
    shrink = 1.0 / np.stack([np.linalg.norm(q[1] - q[0], axis=1), np.linalg.norm(q[2] - q[0], axis=1)])
    sigma = 0.5 * np.sqrt(np.clip(shrink**2 - 1.0, 0.0, None))  # (2, rows): along and across the rows
    top = sigma.max(axis=1)
    if top.max() < 0.25:
        return texture
    level = np.interp(np.arange(h), r, levels * np.max(sigma / np.maximum(top, 1e-9)[:, None], axis=0))
    lo = np.minimum(level.astype(int), levels - 1)
    weight = (level - lo).astype(np.float32).reshape((h,) + (1,) * (texture.ndim - 1))
    out = texture.copy()
    for k in range(levels):
        rows = np.nonzero(lo == k)[0]
        if len(rows) == 0:
            continue
        sx, sy = (k + 1) / levels * top[0], (k + 1) / levels * top[1]
        # blur only the band these rows need (3 sigma beyond them)
        a, b = max(rows[0] - int(3 * sy) - 2, 0), min(rows[-1] + int(3 * sy) + 3, h)
        above = cv2.GaussianBlur(texture[a:b], (0, 0), sigmaX=max(sx, 0.01), sigmaY=max(sy, 0.01))
        below = texture[a:b]  # level k - 1
        if k > 0:
            below = cv2.GaussianBlur(
                below, (0, 0), sigmaX=max(k / levels * top[0], 0.01), sigmaY=max(k / levels * top[1], 0.01)
            )
        w = weight[rows]
        out[rows] = below[rows - a] * (1.0 - w) + above[rows - a] * w
    return out


def light_falloff(canvas: Canvas, light: Lighting, shape) -> np.ndarray:
    """(h, w) brightness of the key light over a canvas shrunk to ``shape``: brighter
    towards the lamp (light falls off with distance from it), ~9% either way across the
    board and up to 20% far out, read on the board's plane."""
    h, w = shape
    s, step = canvas.supersample, 16
    u, v = np.meshgrid(np.arange(0, w + step, step, dtype=float), np.arange(0, h + step, step, dtype=float))
    fine = np.stack([s * u + 0.5 * (s - 1), s * v + 0.5 * (s - 1)], axis=-1).reshape(-1, 1, 2)
    xy = cv2.perspectiveTransform(fine, np.linalg.inv(canvas.plane_homography(0.0))).reshape(u.shape + (2,))
    towards = light.L[:2] / max(np.linalg.norm(light.L[:2]), 1e-9)
    g = (1.0 + 0.2 * np.tanh(2.0 * (xy @ towards))).astype(np.float32)
    return cv2.resize(g, (u.shape[1] * step, u.shape[0] * step), interpolation=cv2.INTER_LINEAR)[:h, :w]
