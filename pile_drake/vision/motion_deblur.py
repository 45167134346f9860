"""A shaken photo's motion blur, measured on a marker that was found, and undone.

A phone moved while the shutter was open smears every point along a short line: the
photo is the sharp one convolved with a line kernel (its length in pixels and its angle).
A marker that was found, with its id and corners, tells the kernel: the marker drawn
sharp through its corners' homography and blurred by the right kernel matches the photo
best (in linear light, where the blur happened). A Wiener filter with that kernel then
gives back cells that the blur had mixed beyond ArUco's reading.
"""

from __future__ import annotations

import cv2
import numpy as np

from .marker_corners_refine import linear_light

#: the longest blur (px, at the scale it is measured at) looked for
MAX_BLUR = 14.0
#: Wiener's noise-to-signal ratio: low enough to restore the cells' contrast, high
#: enough not to amplify the sensor's noise and JPEG's blocks into false edges
NOISE_TO_SIGNAL = 0.005

#: 8-bit sRGB of linear light in 4096 steps (the restored photo goes back to ArUco's grey)
_L = np.arange(4096) / 4095.0
_LINEAR_TO_SRGB = np.round(255 * np.where(_L <= 0.0031308, 12.92 * _L, 1.055 * _L ** (1 / 2.4) - 0.055))
_LINEAR_TO_SRGB = _LINEAR_TO_SRGB.astype(np.uint8)


def line_kernel(length_px: float, angle_rad: float) -> np.ndarray:
    """A normalised line kernel ``length_px`` long at ``angle_rad`` (image x towards image
    y), centred on its middle pixel, each point of the line shared bilinearly."""
    half = 0.5 * length_px
    size = 2 * int(np.ceil(half)) + 3
    c = size // 2
    t = np.linspace(-half, half, max(int(8 * length_px), 2))
    x, y = c + t * np.cos(angle_rad), c + t * np.sin(angle_rad)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    k = np.zeros((size, size))
    for dx, dy, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)), (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
        np.add.at(k, (y0 + dy, x0 + dx), w)
    return (k / k.sum()).astype(np.float32)


def measure_blur(gray: np.ndarray, markers: dict, dictionary) -> tuple[float, float]:
    """(length px, angle rad) of the line kernel that best turns the found ``markers``
    (id -> (4, 2) corners in the uint8 grey ``gray``), drawn sharp, into what the photo
    shows; (0, 0) where none can be drawn. Searched on the two largest markers (they show
    the blur over the most pixels): lengths every 2 px and angles every 15 degrees, then
    finer about the best, twice."""
    views = sorted(
        (v for v in (_MarkerView.of(gray, c, i, dictionary) for i, c in markers.items()) if v is not None),
        key=lambda v: -v.mask.sum(),
    )[:2]
    if not views:
        return 0.0, 0.0

    def misfit(length_angle):
        length, angle = length_angle
        kernel = line_kernel(length, angle) if length >= 0.5 else None
        return sum(v.misfit(kernel) for v in views)

    step_l, step_a = 2.0, np.radians(15.0)
    candidates = [(0.0, 0.0)] + [
        (L, a) for L in np.arange(step_l, MAX_BLUR + 0.1, step_l) for a in np.arange(0, np.pi, step_a)
    ]
    best = min(candidates, key=misfit)
    for _ in range(2):
        step_l, step_a = step_l / 2, step_a / 2
        candidates = [
            (best[0] + i * step_l, best[1] + j * step_a)
            for i in (-1, 0, 1)
            for j in (-1, 0, 1)
            if best[0] + i * step_l >= 0
        ]
        best = min(candidates, key=misfit)
    return float(best[0]), float(best[1] % np.pi)


class _MarkerView:
    """A found marker's patch of the photo (linear light) and the marker drawn sharp on it
    (0 black, 1 white): the misfit of a kernel is what the best black and white levels
    leave of the blurred drawing's difference from the photo, within a cell's margin of
    the marker (the quiet zone beyond is the sheet's, not known)."""

    def __init__(self, photo: np.ndarray, drawn: np.ndarray, mask: np.ndarray):
        self.photo, self.drawn, self.mask = photo, drawn, mask

    @classmethod
    def of(cls, gray, corners, marker_id, dictionary):
        cells = dictionary.markerSize + 2
        corners = np.asarray(corners, float).reshape(4, 2)
        cell = float(np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1).mean()) / cells
        reach = cell + 0.5 * MAX_BLUR + 2
        lo = np.floor(corners.min(axis=0) - reach).astype(int)
        hi = np.ceil(corners.max(axis=0) + reach).astype(int)
        h, w = gray.shape
        if lo.min() < 0 or hi[0] > w or hi[1] > h:
            return None
        # drawn finer than the canvas it is warped onto (twice the photo's): a coarser
        # drawing's bilinear ramps would blur it before the kernel does
        ppc = min(4 * int(np.ceil(cell)), 128)
        bits = cv2.aruco.generateImageMarker(dictionary, int(marker_id), cells * ppc, borderBits=1)
        sheet = cv2.copyMakeBorder(bits, 2 * ppc, 2 * ppc, 2 * ppc, 2 * ppc, cv2.BORDER_CONSTANT, value=255)
        a, b = 2 * ppc - 0.5, (2 + cells) * ppc - 0.5
        src = np.float32([[a, a], [b, a], [b, b], [a, b]])
        size = (int(hi[0] - lo[0]), int(hi[1] - lo[1]))
        # drawn at twice the photo's scale and averaged down: a pixel takes in what covers it
        H = cv2.getPerspectiveTransform(src, (2 * (corners - lo) + 0.5).astype(np.float32))
        fine = cv2.warpPerspective(sheet.astype(np.float32) / 255, H, (2 * size[0], 2 * size[1]), borderValue=1.0)
        drawn = cv2.resize(fine, size, interpolation=cv2.INTER_AREA)
        grown = (corners - corners.mean(axis=0)) * (1 + 1.0 / cells) + corners.mean(axis=0)  # half a cell out
        mask = np.zeros(size[::-1], np.uint8)
        cv2.fillConvexPoly(mask, np.round(grown - lo).astype(np.int32), 1)
        photo = linear_light(gray[lo[1] : hi[1], lo[0] : hi[0]])
        return cls(photo[mask > 0].astype(float), drawn, mask > 0)

    def misfit(self, kernel) -> float:
        model = self.drawn if kernel is None else cv2.filter2D(self.drawn, -1, kernel, borderType=cv2.BORDER_REPLICATE)
        m = model[self.mask].astype(float)
        m -= m.mean()
        y = self.photo - self.photo.mean()
        mm = float(m @ m)
        return float(y @ y) - (float(m @ y) ** 2 / mm if mm > 0 else 0.0)  # least squares' residual


def wiener_deblur(gray: np.ndarray, length_px: float, angle_rad: float) -> np.ndarray:
    """The uint8 sRGB grey ``gray`` with a line blur undone by a Wiener filter in linear light."""
    lin = linear_light(gray)
    kernel = line_kernel(length_px, angle_rad)
    pad = kernel.shape[0]
    h, w = lin.shape
    size = (cv2.getOptimalDFTSize(h + 2 * pad), cv2.getOptimalDFTSize(w + 2 * pad))
    # mirrored margins: the filter sees no step where the image wraps round
    padded = cv2.copyMakeBorder(lin, pad, size[0] - h - pad, pad, size[1] - w - pad, cv2.BORDER_REFLECT)
    k = np.zeros(size, np.float32)
    k[: kernel.shape[0], : kernel.shape[1]] = kernel
    k = np.roll(k, (-(kernel.shape[0] // 2), -(kernel.shape[1] // 2)), axis=(0, 1))
    K = np.fft.rfft2(k)
    restored = np.fft.irfft2(np.fft.rfft2(padded) * np.conj(K) / (np.abs(K) ** 2 + NOISE_TO_SIGNAL), s=size)
    restored = np.clip(restored[pad : pad + h, pad : pad + w], 0.0, 1.0)
    return _LINEAR_TO_SRGB[np.round(restored * 4095).astype(np.int32)]
