"""Finding the layout's ArUco markers in a photo (OpenCV's detector, refined to sub-pixel corners)."""

from __future__ import annotations

import cv2
import numpy as np

from .marker_layout import MarkerLayout


def as_gray(image) -> np.ndarray:
    arr = np.asarray(image) if image is not None else None
    if (
        arr is None
        or not isinstance(arr, np.ndarray)
        or arr.dtype != np.uint8
        or arr.ndim not in (2, 3)
        or (arr.ndim == 3 and arr.shape[2] not in (1, 3, 4))
    ):
        what = "None" if arr is None else f"shape {arr.shape} dtype {arr.dtype}"
        raise ValueError(f"expected a uint8 grey (H, W) or colour (H, W, 3|4) image, got {what}")
    if min(arr.shape[:2]) < 16:
        raise ValueError(f"the image is {arr.shape[1]}x{arr.shape[0]} pixels: too small to show markers")
    if arr.ndim == 2:
        return arr
    if arr.shape[2] == 1:
        return arr[..., 0]
    # Luminance, as a camera's grey: in dim light the plain channel mean left the far
    # markers of a rendered oblique frame undetected (the pale blue surround outweighed them).
    return cv2.cvtColor(np.ascontiguousarray(arr[..., :3]), cv2.COLOR_RGB2GRAY)


#: the longest side (px) markers are first looked for at: ArUco's cost grows with the
#: pixels, and a photo reduced by area averaging loses its blur along with its size
DETECTION_SIDE = 1600


def detector_parameters(tolerant: bool = False):
    """OpenCV's ArUco detector with sub-pixel corners (without, ~0.5 px of corner noise,
    ~1 mm on the board in an 800 x 600 view). ``tolerant``, for markers the default
    misses in a blurred photo: more and larger adaptive-threshold windows (motion blur
    widens edges), a looser polygon fit and border (blurred corners round off). Only a
    second try: on sharp photos its larger windows can pick a marker's outer contour."""
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    if not tolerant:
        return params
    params.adaptiveThreshWinSizeMin = 3
    params.adaptiveThreshWinSizeMax = 43
    params.adaptiveThreshWinSizeStep = 8
    params.polygonalApproxAccuracyRate = 0.05
    params.maxErroneousBitsInBorderRate = 0.5
    params.perspectiveRemoveIgnoredMarginPerCell = 0.2
    return params


def _detect(gray, layout: MarkerLayout, wanted: set) -> dict[int, np.ndarray]:
    found = _detect_with(gray, layout, wanted, detector_parameters())
    if set(found) != wanted:
        found.update(_detect_with(gray, layout, wanted - set(found), detector_parameters(tolerant=True)))
    return found


def _detect_with(gray, layout: MarkerLayout, wanted: set, params) -> dict[int, np.ndarray]:
    if not wanted:
        return {}
    detector = cv2.aruco.ArucoDetector(layout.aruco_dictionary(), params)
    corners, ids, _ = detector.detectMarkers(gray)
    found: dict[int, np.ndarray] = {}
    if ids is None:
        return found
    for c, i in zip(corners, np.asarray(ids).ravel()):
        i = int(i)
        if i not in wanted:
            continue
        if i in found:
            raise ValueError(
                f"marker {i} is seen twice in the image; only one of each of the ids {list(layout.ids)} may be in view"
            )
        found[i] = np.asarray(c, dtype=float).reshape(4, 2)
    return found


def _scales(width: int, height: int) -> list[float]:
    first = min(1.0, DETECTION_SIDE / max(width, height))
    scales = [first, 0.5 * first]
    if first < 1.0:
        scales.append(1.0)
    return scales


def find_markers(image, layout: MarkerLayout = MarkerLayout()) -> dict[int, np.ndarray]:
    """Detect the layout's markers in a uint8 grey, RGB or BGR image: id -> (4, 2) pixel
    corners (u, v; pixel centres at integers) in ArUco's order. Markers of the dictionary
    that are not the layout's are ignored; one of the layout's seen twice is an error.

    Looked for at up to three scales (the photo reduced to :data:`DETECTION_SIDE`, half of
    that for blurred photos, and the full photo for small markers) until all are found;
    corners found in a reduced photo are refined in the full one."""
    gray = as_gray(image)
    height, width = gray.shape
    wanted = set(int(i) for i in layout.ids)
    found: dict[int, np.ndarray] = {}
    for scale in _scales(width, height):
        if scale == 1.0:
            seen = _detect(gray, layout, wanted - set(found))
        else:
            size = (max(16, round(width * scale)), max(16, round(height * scale)))
            small = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
            sx, sy = size[0] / width, size[1] / height
            seen = _detect(small, layout, wanted - set(found))
            if seen and scale < 1.0:
                seen = _refine(gray, seen, sx, sy)
        found.update(seen)
        if set(found) == wanted:
            break
    return found


def _refine(gray, seen: dict, sx: float, sy: float) -> dict[int, np.ndarray]:
    """Corners found in a photo reduced by (sx, sy), moved to the full photo and refined
    there (a window of about one reduced pixel's footprint, at least 3 px)."""
    window = max(3, int(round(1.5 / min(sx, sy))))
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 0.01)
    out = {}
    for i, c in seen.items():
        full = np.column_stack([(c[:, 0] + 0.5) / sx - 0.5, (c[:, 1] + 0.5) / sy - 0.5]).astype(np.float32)
        side = float(np.min(np.linalg.norm(full - np.roll(full, 1, axis=0), axis=1)))
        w = max(2, min(window, int(side / 6)))  # the window must stay inside the marker's black border
        refined = cv2.cornerSubPix(gray, full.reshape(-1, 1, 2).copy(), (w, w), (-1, -1), criteria)
        out[i] = refined.reshape(4, 2).astype(float)
    return out
