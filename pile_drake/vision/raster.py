"""Area-exact rasterisation of carrot polygons into an N x N coverage image.

Each pixel's value is the fraction of its area covered by carrots. Polygons are filled on a
grid ``supersample`` times finer in y, with each fine row's span covered *exactly* in x
(fractional end cells), and the fine rows are averaged back to N x N. The fill is a
vectorised scanline over all pieces at once: OpenCV's ``fillPoly`` counts every cell an
edge touches as inside, which overstates a 20 mm piece's area by a quarter at 8x
supersampling, and clipping each polygon against each pixel in Python is ~20x slower.
Pieces are convex (hulls), so each scanline crosses a piece in one span.
"""

from __future__ import annotations

import numpy as np

from ..pile.board import Board, check_resolution


def rasterize_polygons(polygons: list[np.ndarray], board: Board, resolution: int, supersample: int = 16) -> np.ndarray:
    """Coverage image (N, N) float32 in [0, 1] of convex ``polygons`` (each (k, 2) in B, m)."""
    n = check_resolution(resolution)
    if supersample < 1:
        raise ValueError(f"supersample must be >= 1, got {supersample}")
    rows_fine = n * supersample
    coverage = np.zeros((rows_fine, n + 1))
    if polygons:
        _fill_spans(coverage, polygons, board, n, supersample)
    image = np.clip(coverage[:, :n], 0.0, 1.0).reshape(n, supersample, n).mean(axis=1)
    return image.astype(np.float32)


def _fill_spans(coverage, polygons, board, n, supersample):
    # Continuous coordinates: x in pixel columns [0, n], y in fine rows [0, n * supersample].
    sizes = np.array([len(p) for p in polygons])
    pts = board.to_pixel(np.concatenate(polygons), n)
    pts[:, 1] *= supersample
    poly_id = np.repeat(np.arange(len(polygons)), sizes)
    nxt = np.arange(len(pts)) + 1
    ends = np.cumsum(sizes)
    nxt[ends - 1] = ends - sizes  # close each polygon
    x0, y0 = pts[:, 0], pts[:, 1]
    x1, y1 = pts[nxt, 0], pts[nxt, 1]
    ylo, yhi = np.minimum(y0, y1), np.maximum(y0, y1)
    # Fine rows r whose centre r + 0.5 lies in [ylo, yhi) cross this edge.
    r_first = np.ceil(ylo - 0.5).astype(int)
    r_stop = np.ceil(yhi - 0.5).astype(int)
    count = np.maximum(r_stop - r_first, 0)
    if count.sum() == 0:
        return
    edge = np.repeat(np.arange(len(pts)), count)
    offset = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    row = r_first[edge] + offset
    yc = row + 0.5
    t = (yc - y0[edge]) / (y1[edge] - y0[edge])
    xc = x0[edge] + t * (x1[edge] - x0[edge])
    key = poly_id[edge] * (coverage.shape[0] + 1) + row
    uniq, inv = np.unique(key, return_inverse=True)
    xl = np.full(len(uniq), np.inf)
    xr = np.full(len(uniq), -np.inf)
    np.minimum.at(xl, inv, xc)
    np.maximum.at(xr, inv, xc)
    rows = uniq % (coverage.shape[0] + 1)
    keep = (rows >= 0) & (rows < coverage.shape[0])
    rows, xl, xr = rows[keep], np.clip(xl[keep], 0, n), np.clip(xr[keep], 0, n)
    c0 = np.minimum(np.floor(xl).astype(int), n - 1)
    c1 = np.minimum(np.floor(xr).astype(int), n - 1)
    flat = coverage.reshape(-1)
    width = coverage.shape[1]
    same = c0 == c1
    np.add.at(flat, rows[same] * width + c0[same], xr[same] - xl[same])
    d = ~same
    r, a, b = rows[d], c0[d], c1[d]
    np.add.at(flat, r * width + a, (a + 1) - xl[d])
    np.add.at(flat, r * width + b, xr[d] - b)
    # Full cells a+1 .. b-1: a difference array along the row, integrated below.
    full = np.zeros_like(coverage)
    ff = full.reshape(-1)
    np.add.at(ff, r * width + a + 1, 1.0)
    np.add.at(ff, r * width + b, -1.0)
    coverage += np.cumsum(full, axis=1)


class PileRasterizer:
    """Renders a pile (shapes + poses) to the image convention of :mod:`pile_drake.pile.board`."""

    def __init__(self, shapes, board: Board, resolution: int = 32, supersample: int = 16):
        self.shapes = shapes
        self.board = board
        self.resolution = check_resolution(resolution)
        self.supersample = int(supersample)

    def render(self, carrot_poses: np.ndarray) -> np.ndarray:
        poses = np.asarray(carrot_poses, dtype=float).reshape(-1, 3)
        if len(poses) != len(self.shapes):
            raise ValueError(f"{len(poses)} carrot poses for {len(self.shapes)} carrot shapes")
        return rasterize_polygons(self.shapes.world_polygons(poses), self.board, self.resolution, self.supersample)
