"""Pictures for Meshcat panels: PNG textures, text, outlines (no Drake here; the colour
maps are :mod:`~pile_drake.visualization.colormaps`).

Each image panel is one textured rectangle (an in-memory OBJ whose texture is a PNG of the
image, each pixel upscaled to 8 x 8 so the browser keeps edges sharp). A 32 x 32 panel is
then a few kilobytes, where a coloured triangle mesh with four vertices per pixel is
~120 kB; it keeps live updates light and a recorded 30-push page small.
"""

from __future__ import annotations

import cv2
import numpy as np


def text_mask(text: str, height_px: int = 18) -> np.ndarray:
    """(H, W) bool bitmap of ``text`` rendered with OpenCV's Hershey font."""
    scale = height_px / 30.0
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    canvas = np.zeros((h + base + 2, w + 2), np.uint8)
    cv2.putText(canvas, text, (1, h + 1), cv2.FONT_HERSHEY_SIMPLEX, scale, 255, 1, cv2.LINE_8)
    return canvas > 127


def rectangle_outline(corners: np.ndarray, z: float = 0.0) -> np.ndarray:
    """3 x 5 closed polyline through the 4 corners (4, 2)."""
    c = np.asarray(corners, dtype=float)
    pts = np.vstack([c, c[:1]])
    return np.asfortranarray(np.column_stack([pts, np.full(5, z)]).T)


def png_bytes(colors: np.ndarray, upscale: int = 8) -> bytes:
    """PNG of an (R, C, 3) float RGB grid, each cell ``upscale`` pixels wide so that the
    browser's texture filtering keeps pixel edges sharp."""
    rgb = np.clip(np.asarray(colors, dtype=float) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    big = np.repeat(np.repeat(rgb, upscale, axis=0), upscale, axis=1)
    ok, buf = cv2.imencode(".png", big[..., ::-1])
    if not ok:  # pragma: no cover - OpenCV always encodes a uint8 image
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


def text_png(text: str, height_px: int = 32, rgb=(0.1, 0.1, 0.1)) -> tuple[bytes, float]:
    """PNG of dark ``text`` on white, and its width / height ratio."""
    mask = text_mask(text, height_px)
    colors = np.where(mask[..., None], np.asarray(rgb, float), 1.0)
    return png_bytes(colors, 1), mask.shape[1] / mask.shape[0]


def textured_quad_obj(width: float, height: float) -> tuple[str, str]:
    """Wavefront OBJ and MTL text of a ``width`` x ``height`` rectangle centred on the
    origin in the z = 0 plane, its texture ``panel.png`` upright seen from +z."""
    w, h = 0.5 * width, 0.5 * height
    obj = (
        "mtllib panel.mtl\n"
        f"v {-w} {-h} 0\nv {w} {-h} 0\nv {w} {h} 0\nv {-w} {h} 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl panel\n"
        "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
    )
    mtl = "newmtl panel\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd panel.png\n"
    return obj, mtl
