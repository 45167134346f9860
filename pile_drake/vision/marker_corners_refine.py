"""A marker's corners from its four black-to-white edges, in linear light.

ArUco's corners (and ``cv2.cornerSubPix``) sit where the grey image looks like a corner:
on a sharp phone photo ~0.5 px inside the true one, on a motion-blurred one about half
the blur's length off, since the sRGB curve makes a blurred edge's grey midpoint lie
well inside the black. A blur that is symmetric (a camera's shake, defocus) leaves one
thing of a straight edge in place: where the light, as the sensor counted it, is halfway
between the black border's and the white quiet zone's. So each side is sampled along
its normal at many points, in linear light (the sRGB curve undone); the halfway crossing
of every profile is found, a line fitted through them, and the corners are where
adjacent sides' lines meet.

What is left is the level's own bias: a phone's sharpening, done on sRGB values, lifts
the light at an edge and moves the halfway crossing ~0.1 px into the black; a picture
blurred after its sRGB encoding (a synthetic one) has it ~0.5 px into the white. Either
way black regions look grown (or shrunk) by the same distance on all their edges, which
the marker itself measures: where a white cell touches the black border, the border's
inner edge lies one cell in, as the outer corners' homography predicts, only when the
level is unbiased. The outer sides are moved by what that shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: linear light (0-1) of each 8-bit sRGB value (IEC 61966-2-1)
_SRGB = np.arange(256) / 255.0
SRGB_TO_LINEAR = np.where(_SRGB <= 0.04045, _SRGB / 12.92, ((_SRGB + 0.055) / 1.055) ** 2.4).astype(np.float32)

#: how far (cells) each profile reaches out into the quiet zone and in across the border
_OUT, _IN = 1.5, 1.5
#: where (cells out) the quiet zone's white is read
_WHITE = (1.2, 0.6)


def linear_light(gray: np.ndarray) -> np.ndarray:
    """float32 linear light (0-1) of a uint8 sRGB grey image."""
    return SRGB_TO_LINEAR[gray]


def marker_bits(dictionary, marker_id: int) -> np.ndarray:
    """(n, n) bool, True where the marker's inner cell is white, rows from its top edge,
    in the order ArUco gives its corners (top-left first)."""
    n = dictionary.markerSize
    image = cv2.aruco.generateImageMarker(dictionary, int(marker_id), n + 2, borderBits=1)
    return image[1:-1, 1:-1] > 127


@dataclass(frozen=True)
class MarkerEdges:
    """A marker's four sides as fitted (``lines``: (point, direction) per side, in
    ArUco's order from the top-left corner's side), where its rough corners were
    (``rough``; ``cell``: their cells' mean side, px), and the distances (px) by which
    the border's inner edge lies deeper than those lines' homography puts it, beside
    each white cell's middle (``inner_misfit``); ``ramp`` (px): how far its edges take
    from 90 % to 10 % of the way from white to black."""

    lines: tuple
    rough: np.ndarray
    cell: float
    inner_misfit: np.ndarray
    ramp: float

    def corners(self, black_growth: float = 0.0) -> np.ndarray:
        """(4, 2) corners where the sides meet, each side moved ``black_growth`` px in
        (see :func:`black_growth`); the rough corners if that moves one by more than
        3/4 of a cell (the edges found were not the marker's)."""
        lines = [_moved(line, self.rough, black_growth) for line in self.lines]
        out = np.array([_intersect(lines[k - 1], lines[k]) for k in range(4)])
        if not np.all(np.isfinite(out)) or np.linalg.norm(out - self.rough, axis=1).max() > 0.75 * self.cell:
            return self.rough
        return out


def fit_edges(gray: np.ndarray, corners: np.ndarray, bits: np.ndarray, passes: int = 2) -> MarkerEdges | None:
    """The sides of a marker whose rough corners are ``corners`` (ArUco's order) and
    whose inner cells are ``bits`` (:func:`marker_bits`), fitted to its edges in the
    uint8 sRGB grey ``gray``; each pass samples the profiles about the last pass's sides.
    None where a side's edge cannot be found (it leaves the image, a finger on it)."""
    rough = np.asarray(corners, dtype=float).reshape(4, 2)
    cells = bits.shape[0] + 2
    out = rough
    for _ in range(passes):
        sides = _sides(gray, out, cells)
        if sides is None:
            return None
        lines = tuple((p0 + c[0] * n, d + c[1] * n) for p0, d, n, c, *_ in sides)
        out = np.array([_intersect(lines[k - 1], lines[k]) for k in range(4)])
        if not np.all(np.isfinite(out)):
            return None
    ramp = float(np.median([side[5] for side in sides]))
    return MarkerEdges(lines, rough, _cell(rough, cells), _inner_misfit(sides, out, bits), ramp)


def black_growth(markers) -> float:
    """How far (px) the halfway level has grown black regions into white in a photo, from
    the ``markers``' (:class:`MarkerEdges`) inner edges; 0 where too few white cells
    touch their borders clearly. One for the photo: its sharpening or encoding biases
    every edge alike, and the small markers' few cells measure it poorly alone.

    Black grown by g moves the outer sides out by g and the inner edge in by g: seen
    from the outer side it lies c + 2 g in, where the grown square's homography puts it
    at c + g / 3 (c: the cell there), so g is 3/5 of the misfit. A biased level moves a
    crossing by at most half of what the edge's ramp has beyond the pixel a step takes
    anyway: on a drawing's pixel-sharp edges there is no bias, and the misfit there is
    the drawing's cells rounded to its pixels."""
    markers = list(markers)
    misfit = np.concatenate([m.inner_misfit for m in markers] + [np.zeros(0)])
    if len(misfit) < 4:
        return 0.0
    bound = 0.5 * max(0.0, float(np.median([m.ramp for m in markers])) - 1.0)
    return float(np.clip(0.6 * np.median(misfit), -bound, bound))


def _cell(corners: np.ndarray, cells: int) -> float:
    return float(np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1).mean()) / cells


def _sides(gray: np.ndarray, corners: np.ndarray, cells: int):
    """Per side, (start, direction, inward normal, (c0, c1), inner, ramp) where the line
    through its halfway crossings is start + s direction + (c0 + c1 s) normal, ``inner``
    is (s, t) of where its profiles rise again from the border's black to white (NaN
    where they do not) and ``ramp`` (px) how far its edge takes from 90 % to 10 % of the
    way to black; None where a side has too few crossings."""
    cell = _cell(corners, cells)
    profiles, t, frames = _profiles(gray, corners, cell)
    if profiles is None:
        return None
    black = float(np.percentile(profiles[:, :, t > 0], 5))
    out_zone = (t >= -_WHITE[0] * cell) & (t <= -_WHITE[1] * cell)
    sides = []
    for k, (p0, d, n_in, s) in enumerate(frames):
        white = float(np.median(profiles[k][:, out_zone]))
        if white - black < 0.05:  # no contrast: not a marker's edge
            return None
        level = 0.5 * (white + black)
        cross = _crossings(profiles[k], t, level, 0.0, falling=True)
        ok = np.isfinite(cross)
        if ok.sum() < 6:
            return None
        inner = _crossings(profiles[k], t, level, cell, falling=False)
        ramp = _ramp(profiles[k][ok], t, black, white, cross[ok])
        sides.append((p0, d, n_in, _robust_line(s[ok], cross[ok]), (s, inner), ramp))
    return sides


def _ramp(profiles: np.ndarray, t: np.ndarray, black: float, white: float, cross: np.ndarray) -> float:
    """The median distance (px) the ``profiles`` take from 90 % to 10 % of the way from
    ``white`` to ``black``, about their halfway crossings ``cross``."""
    at = [_crossings(profiles, t, black + f * (white - black), cross, falling=True) for f in (0.1, 0.9)]
    return float(np.nanmedian(at[0] - at[1]))


def _robust_line(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(c0, c1) of t = c0 + c1 s, fitted again without the points more than three robust
    deviations off (a crossing caught on a speck of dirt or a JPEG block)."""
    coeffs = np.polynomial.polynomial.polyfit(s, t, 1)
    resid = t - np.polynomial.polynomial.polyval(s, coeffs)
    keep = np.abs(resid) <= 3 * 1.4826 * np.median(np.abs(resid)) + 1e-6
    if keep.sum() >= 6:
        coeffs = np.polynomial.polynomial.polyfit(s[keep], t[keep], 1)
    return coeffs


def _profiles(gray: np.ndarray, corners: np.ndarray, cell: float):
    """Linear-light profiles across each side: (4, N, M) values at offsets t (M,) along
    the inward normal, at N points along the side, clear of its corners by a cell (where
    the two edges' blurs mix); and each side's frame (start, direction, inward normal,
    distances along it)."""
    centre = corners.mean(axis=0)
    step = min(0.25, cell / 8)
    t = np.arange(-_OUT * cell, _IN * cell + 1e-9, step)
    frames, map_x, map_y = [], [], []
    lengths = np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1)
    n = int(np.clip(lengths.min() - 2 * cell, 4, 64))
    reach = max(_OUT, _IN) * cell
    lo = np.floor(corners.min(axis=0) - reach).astype(int) - 1  # every sample's patch
    hi = np.ceil(corners.max(axis=0) + reach).astype(int) + 2
    h, w = gray.shape
    for k in range(4):
        p0, p1 = corners[k], corners[(k + 1) % 4]
        d = (p1 - p0) / lengths[k]
        n_in = np.array([-d[1], d[0]])
        if np.dot(centre - p0, n_in) < 0:
            n_in = -n_in
        s = np.linspace(cell, lengths[k] - cell, n)
        base = p0 - lo + s[:, None] * d
        map_x.append((base[:, 0:1] + t * n_in[0]).astype(np.float32))
        map_y.append((base[:, 1:2] + t * n_in[1]).astype(np.float32))
        frames.append((p0, d, n_in, s))
    if lo[0] < 0 or lo[1] < 0 or hi[0] > w or hi[1] > h:
        return None, t, frames
    patch = linear_light(gray[lo[1] : hi[1], lo[0] : hi[0]])
    values = cv2.remap(patch, np.concatenate(map_x), np.concatenate(map_y), cv2.INTER_LINEAR)
    return values.reshape(4, n, len(t)), t, frames


def _crossings(profiles: np.ndarray, t: np.ndarray, level: float, near, falling: bool) -> np.ndarray:
    """Per profile (rows), the offset where it falls (or rises) through ``level`` nearest
    t = ``near`` (one for all, or one per row), interpolated; NaN where it does not."""
    above = profiles >= level
    through = (above[:, :-1] & ~above[:, 1:]) if falling else (~above[:, :-1] & above[:, 1:])
    rows, cols = np.nonzero(through)
    out = np.full(len(profiles), np.nan)
    if len(rows) == 0:
        return out
    a, b = profiles[rows, cols], profiles[rows, cols + 1]
    at = t[cols] + (a - level) / (a - b) * (t[cols + 1] - t[cols])
    near = np.broadcast_to(np.asarray(near, float), (len(profiles),))[rows]
    order = np.lexsort((np.abs(at - near), rows))  # per row, nearest first
    first = np.ones(len(order), bool)
    first[1:] = rows[order][1:] != rows[order][:-1]
    out[rows[order][first]] = at[order][first]
    return out


def _inner_misfit(sides, corners: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """Per sample beside a white cell's middle, how much deeper (px) than the
    ``corners``' homography puts it the border's inner edge lies."""
    n = bits.shape[0]
    cells = n + 2
    square = np.array([[0.0, 0.0], [cells, 0.0], [cells, cells], [0.0, cells]])
    H = cv2.getPerspectiveTransform(corners.astype(np.float32), square.astype(np.float32))
    Hinv = np.linalg.inv(H)
    # per side: the marker's axis along it, the one across, where across the border's
    # inner edge lies (cells), and which cells along it are white
    layout = [
        (0, 1, 1.0, bits[0, :]),
        (1, 0, cells - 1.0, bits[:, n - 1]),
        (0, 1, cells - 1.0, bits[n - 1, :]),
        (1, 0, 1.0, bits[:, 0]),
    ]
    differences = []
    for (p0, d, n_in, c, (s, inner), _), (along, across, inner_at, white) in zip(sides, layout):
        if not white.any():
            continue
        base = p0 + s[:, None] * d
        on_side = base + np.polynomial.polynomial.polyval(s, c)[:, None] * n_in
        canon = cv2.perspectiveTransform(on_side.reshape(-1, 1, 2), H).reshape(-1, 2)
        cell_index = np.floor(canon[:, along]).astype(int) - 1
        within = canon[:, along] - np.floor(canon[:, along])
        # the middle half of each white cell: clear of its neighbours' edges
        use = (cell_index >= 0) & (cell_index < n) & (np.abs(within - 0.5) < 0.25) & np.isfinite(inner)
        use[use] = white[cell_index[use]]
        if not use.any():
            continue
        predicted = canon[use].copy()
        predicted[:, across] = inner_at
        at = cv2.perspectiveTransform(predicted.reshape(-1, 1, 2), Hinv).reshape(-1, 2)
        differences.append(inner[use] - (at - base[use]) @ n_in)
    return np.concatenate(differences + [np.zeros(0)])


def _moved(line, corners: np.ndarray, by: float):
    """``line`` (point, direction) moved ``by`` px towards the marker's inside."""
    p, v = line
    normal = np.array([-v[1], v[0]]) / np.linalg.norm(v)
    if np.dot(corners.mean(axis=0) - p, normal) < 0:
        normal = -normal
    return p + by * normal, v


def _intersect(a, b) -> np.ndarray:
    (p, u), (q, v) = a, b
    m = np.column_stack([u, -v])
    if abs(np.linalg.det(m)) < 1e-12:
        return np.full(2, np.nan)
    return p + np.linalg.solve(m, q - p)[0] * u
