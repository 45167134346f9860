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


def find_markers(image, layout: MarkerLayout = MarkerLayout()) -> dict[int, np.ndarray]:
    """Detect the layout's markers in a uint8 grey, RGB or BGR image: id -> (4, 2) pixel
    corners (u, v; pixel centres at integers) in ArUco's order. Markers of the dictionary
    that are not the layout's are ignored; one of the layout's seen twice is an error."""
    gray = as_gray(image)
    params = cv2.aruco.DetectorParameters()
    # Sub-pixel corners: the default (no refinement) leaves ~0.5 px of corner noise, which
    # is ~1 mm on the board in a 800 x 600 view.
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(layout.aruco_dictionary(), params)
    corners, ids, _ = detector.detectMarkers(gray)
    wanted = set(int(i) for i in layout.ids)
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
