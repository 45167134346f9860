"""Finding the layout's ArUco markers in a photo (OpenCV's detector, refined to sub-pixel corners)."""

from __future__ import annotations

import cv2
import numpy as np

from .marker_corners_refine import MarkerEdges, black_growth, fit_edges, marker_bits
from .marker_layout import MarkerLayout
from .motion_deblur import measure_blur, wiener_deblur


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
#: the shortest blur (px) worth undoing: below it ArUco reads the cells as they are
MIN_BLUR = 2.0


def detector_parameters(tolerant: bool = False):
    """OpenCV's ArUco detector with sub-pixel corners (the start the edges are fitted
    from, and what is kept where they cannot be). ``tolerant``, for markers the default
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


def find_markers(image, layout: MarkerLayout = MarkerLayout()) -> dict[int, np.ndarray]:
    """Detect the layout's markers in a uint8 grey, RGB or BGR image: id -> (4, 2) pixel
    corners (u, v; pixel centres at integers) in ArUco's order. Markers of the dictionary
    that are not the layout's are ignored; one of the layout's seen twice is an error.

    Looked for in the photo reduced to :data:`DETECTION_SIDE`, then in half of that (a
    blur halves with it). Where some are still missing and others were found, the photo
    may be shaken: the blur is measured on the found ones and undone, and the missing
    ones are looked for again (:mod:`~pile_drake.vision.motion_deblur`). Then, for small
    markers, in the full photo. Every marker's corners are then where its edges cross,
    in the full photo (:mod:`~pile_drake.vision.marker_corners_refine`)."""
    gray = as_gray(image)
    height, width = gray.shape
    wanted = set(int(i) for i in layout.ids)
    dictionary = layout.aruco_dictionary()
    bits = {i: marker_bits(dictionary, i) for i in wanted}
    found: dict[int, np.ndarray] = {}  # corners, not yet moved by the photo's black growth
    edges: dict[int, MarkerEdges] = {}

    def add(seen: dict, to_full) -> None:
        for i, c in seen.items():
            rough = to_full(c)
            fitted = fit_edges(gray, rough, bits[i])
            found[i] = rough if fitted is None else fitted.corners()
            if fitted is not None:
                edges[i] = fitted

    def missing() -> set:
        return wanted - set(found)

    first = min(1.0, DETECTION_SIDE / max(width, height))
    view, to_full = _view(gray, first)
    add(_detect(view, layout, missing()), to_full)
    if missing():
        half, half_to_full = _view(gray, 0.5 * first)
        add(_detect(half, layout, missing()), half_to_full)
    if missing() and found:
        in_view = {i: to_full(c, back=True) for i, c in found.items()}
        add(_detect_unblurred(view, layout, missing(), in_view), to_full)
    if missing() and first < 1.0:
        add(_detect(gray, layout, missing()), lambda c: np.asarray(c, float))
    growth = black_growth(edges.values())
    return {i: edges[i].corners(growth) if i in edges else c for i, c in found.items()}


def _view(gray, scale: float):
    """(the photo reduced by ``scale``, the map of its pixels to the full photo's or,
    with ``back=True``, the other way)."""
    height, width = gray.shape
    if scale == 1.0:
        return gray, lambda c, back=False: np.asarray(c, float)
    size = (max(16, round(width * scale)), max(16, round(height * scale)))
    small = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
    s = np.array([size[0] / width, size[1] / height])

    def to_full(c, back=False):
        return (np.asarray(c, float) + 0.5) * (s if back else 1 / s) - 0.5

    return small, to_full


def _detect_unblurred(view, layout: MarkerLayout, missing: set, found: dict) -> dict[int, np.ndarray]:
    """The ``missing`` markers in ``view`` with its motion blur, as the ``found`` ones
    (corners in ``view``) show it, undone; none where the found ones show no blur."""
    if not missing:
        return {}
    length, angle = measure_blur(view, found, layout.aruco_dictionary())
    seen: dict[int, np.ndarray] = {}
    if length < MIN_BLUR:
        return seen
    # the length is measured in half pixels; a kernel too short leaves the cells mixed,
    # one a little too long only rings: longer ones are tried next
    for longer in (0.0, 0.5, 1.0):
        seen.update(_detect(wiener_deblur(view, length + longer, angle), layout, missing - set(seen)))
        if set(seen) == missing:
            break
    return seen
