"""A camera's intrinsics from a few photos of a printed ChArUco board (no Drake).

A ChArUco board is a chessboard with an ArUco marker in every white square: the markers
say which chessboard corner is which, so a photo that shows only part of the board (its
edge cut off by the image border, a corner under a hand) still gives named corners to
sub-pixel accuracy. Photos of the flat printed sheet from several directions, the board
filling different parts of the image, give the pinhole matrix and the lens distortion by
``cv2.calibrateCamera`` (:func:`calibrate_intrinsics`).

The board's markers come from another dictionary (``DICT_5X5_100``) than the board
markers' (``DICT_4X4_50``, :mod:`pile_drake.vision.marker_layout`), so neither detector
takes the other's markers for its own. Board coordinates (m) are OpenCV's: the origin at
the board's top-left corner, x along the squares' rows, y down the columns, z into the
sheet. Only the board's shape matters to the intrinsics, not its scale: a sheet printed at
99 % gives the same ``K`` and distortion.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..util.config import Range, Sealed
from .drawing import put_text, put_text_in_box, text_scale
from .intrinsics import CameraIntrinsics
from .marker_layout import DICTIONARIES

#: Fewer corners than this in a view say too little about the camera (OpenCV's own floor
#: for a planar view is 4; 6 leaves the pose over-determined).
MIN_CORNERS = 6
#: The sheet's white margin around the board (m): room for the words, and the quiet zone
#: the outer squares need to be found.
SHEET_MARGIN = 0.015


@dataclass
class CharucoSpec(Sealed):
    """A ChArUco board: ``squares_x`` by ``squares_y`` chessboard squares of side
    ``square_length`` (m), an ArUco marker of side ``marker_length`` (m) from
    ``dictionary`` in each white square. The defaults fit A4 landscape (245 x 175 mm)."""

    squares_x: int = 7
    squares_y: int = 5
    square_length: float = 0.035
    marker_length: float = 0.026
    dictionary: str = "DICT_5X5_100"

    RANGES = {
        "squares_x": Range(3, 100),
        "squares_y": Range(3, 100),
        "square_length": Range(0.0, 1.0, lo_open=True),
        "marker_length": Range(0.0, 1.0, lo_open=True),
    }

    def validate(self) -> None:
        super().validate()
        if self.dictionary not in DICTIONARIES:
            raise ValueError(
                f"CharucoSpec.dictionary must be one of {', '.join(DICTIONARIES)}, got {self.dictionary!r}"
            )
        if not self.marker_length < self.square_length:
            raise ValueError(
                f"CharucoSpec.marker_length ({self.marker_length:g} m) must be less than square_length "
                f"({self.square_length:g} m): each marker sits inside a white square"
            )
        markers, size = (self.squares_x * self.squares_y) // 2, int(self.dictionary.rsplit("_", 1)[1])
        if markers > size:
            raise ValueError(
                f"a {self.squares_x} x {self.squares_y} ChArUco board needs {markers} markers, "
                f"more than {self.dictionary}'s {size}"
            )

    def describe(self) -> str:
        """One line for people: squares, sizes (mm) and dictionary."""
        return (
            f"{self.squares_x} x {self.squares_y} squares of {1000 * self.square_length:g} mm, "
            f"markers {1000 * self.marker_length:g} mm, {self.dictionary}"
        )


@dataclass(frozen=True, eq=False)
class ViewReport:
    """What one photo gave: ``name``; the chessboard corners found (``corners`` (n, 2)
    pixels, ``ids`` (n,)); ``rms_px``, its RMS reprojection error once calibrated (None for
    a view not used); ``reprojected`` (n, 2): where the calibrated camera puts those
    corners; ``problem``: why the view was not used (None when it was)."""

    name: str
    corners: np.ndarray
    ids: np.ndarray
    rms_px: float | None = None
    reprojected: np.ndarray | None = None
    problem: str | None = None

    @property
    def used(self) -> bool:
        return self.problem is None


def charuco_board(spec: CharucoSpec = CharucoSpec()):
    """The OpenCV ``aruco.CharucoBoard`` of ``spec``."""
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
    return cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square_length, spec.marker_length, dictionary)


MAX_SHEET_PX = 20_000  # as a marker sheet's: 400 MB of grey


def charuco_sheet(spec: CharucoSpec = CharucoSpec(), dpi: float = 200.0) -> np.ndarray:
    """The printable sheet at ``dpi`` (pixels per inch), an (H, W) uint8 grey image: the
    board in a white margin of :data:`SHEET_MARGIN` with its squares' size and the
    printing advice written in it. Print it at 100 % (the PDF of
    ``pile-drake markers --charuco`` is the sheet's true size).

    Squares are whole pixels (their side rounded to one at this dpi, an error under
    ``12.7 / dpi`` mm that does not change the intrinsics), so every corner is exact; the
    words give the printed size."""
    if not (np.isfinite(dpi) and 50 <= dpi <= 1200):
        raise ValueError(f"dpi must be in [50, 1200], got {dpi!r}")
    ppm = dpi / 0.0254
    square = int(round(spec.square_length * ppm))
    marker_px, bits = spec.marker_length * ppm, int(spec.dictionary.split("_")[1].split("X")[0])
    if marker_px < 2 * (bits + 2):
        raise ValueError(
            f"a {spec.marker_length * 1000:g} mm ChArUco marker is {marker_px:.1f} px at {dpi:g} dpi: its {bits + 2} "
            f"cells need at least {2 * (bits + 2)} px to be drawn and found; print larger markers or at a higher dpi"
        )
    width, height = spec.squares_x * square, spec.squares_y * square
    if max(width, height) > MAX_SHEET_PX:
        raise ValueError(
            f"the ChArUco board would be {width} x {height} px at {dpi:g} dpi, over {MAX_SHEET_PX} px a side: "
            "print fewer or smaller squares, or at a lower dpi"
        )
    board = charuco_board(spec).generateImage((spec.squares_x * square, spec.squares_y * square), marginSize=0)
    margin = int(round(SHEET_MARGIN * ppm))
    sheet = cv2.copyMakeBorder(board, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255)
    side_mm = 1000 * square / ppm
    # OpenCV rounds the white ring around each marker to whole pixels.
    ring = int(round(0.5 * (spec.square_length - spec.marker_length) / spec.square_length * square))
    marker_mm = 1000 * (square - 2 * ring) / ppm
    top = (
        f"ChArUco {spec.squares_x} x {spec.squares_y}, {spec.dictionary}: squares {side_mm:.2f} mm, "
        f"markers {marker_mm:.2f} mm"
    )
    bottom = "print at 100 % / actual size and check a square with a ruler; photograph it flat from 6 to 10 directions"
    # Both lines at one size, the larger that fits the board's width and a 6 mm line.
    width, height = sheet.shape[1] - 2 * margin, min(0.006, 0.6 * SHEET_MARGIN) * ppm
    scale = min(text_scale(top, width, height), text_scale(bottom, width, height))
    for text, centre_y in ((top, margin / 2), (bottom, sheet.shape[0] - margin / 2)):
        put_text(sheet, text, (sheet.shape[1] / 2, centre_y), scale, 60)
    return sheet


def _gray(image, name: str) -> np.ndarray:
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        kind = type(image).__name__ if not isinstance(image, np.ndarray) else f"{image.dtype} array"
        raise ValueError(f"{name}: expected a uint8 grey or RGB image, got {kind}")
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    if image.ndim == 2:
        return image
    raise ValueError(f"{name}: expected an (H, W) or (H, W, 3) uint8 image, got shape {image.shape}")


def detect_charuco(image: np.ndarray, spec: CharucoSpec = CharucoSpec(), name: str = "image"):
    """The ChArUco corners seen in ``image`` (uint8, grey or RGB): ``(corners (n, 2)
    pixels, ids (n,))``, n = 0 when there are none. The detector interpolates each corner
    from its neighbouring markers and refines it on the chessboard's saddle to sub-pixel
    accuracy (``cornerSubPix``)."""
    gray = _gray(image, name)
    detector = cv2.aruco.CharucoDetector(charuco_board(spec))
    parameters = detector.getCharucoParameters()
    parameters.tryRefineMarkers = True  # recover markers the first pass missed, from the board's layout
    detector.setCharucoParameters(parameters)
    corners, ids, _, _ = detector.detectBoard(gray)
    if ids is None or len(ids) == 0:
        return np.zeros((0, 2)), np.zeros(0, int)
    return corners.reshape(-1, 2).astype(float), ids.ravel().astype(int)


def calibrate_intrinsics(images, spec: CharucoSpec = CharucoSpec(), min_views: int = 3, names=None):
    """The camera's intrinsics from photos of the ChArUco sheet (uint8, grey or RGB, all
    the same size), by ``cv2.calibrateCamera`` on every view with at least
    :data:`MIN_CORNERS` corners not all on one line: the pinhole matrix and 5 distortion
    coefficients (k1, k2, p1, p2, k3). Returns ``(CameraIntrinsics, [ViewReport, ...])``,
    one report per photo in order. ``names`` name the photos in messages (default
    ``view 1``, ``view 2``, ...).

    ValueError (one line) for something that is not an image, photos of different sizes,
    or fewer than ``min_views`` usable views (each unusable one named, with why)."""
    images = list(images)
    names = [f"view {i + 1}" for i in range(len(images))] if names is None else [str(n) for n in names]
    if len(names) != len(images):
        raise ValueError(f"{len(names)} names for {len(images)} photos")
    if min_views < 1:
        raise ValueError(f"min_views must be >= 1, got {min_views}")
    grays = [_gray(image, name) for image, name in zip(images, names)]
    sizes = {(g.shape[1], g.shape[0]) for g in grays}
    if len(sizes) > 1:
        listed = ", ".join(f"{n} {g.shape[1]}x{g.shape[0]}" for n, g in zip(names, grays))
        raise ValueError(f"the photos must all be the same size (one camera, one resolution): {listed}")
    board = charuco_board(spec)
    reports = [_view(board, spec, gray, name) for gray, name in zip(grays, names)]
    used = [r for r in reports if r.used]
    if len(used) < min_views:
        failed = "; ".join(f"{r.name}: {r.problem}" for r in reports if not r.used)
        raise ValueError(
            f"{len(used)} of {len(reports)} photos show the ChArUco board ({spec.describe()}) well enough, "
            f"{min_views} are needed" + (f" ({failed})" if failed else "")
        )
    (size,) = sizes
    objects, pixels = zip(*(board.matchImagePoints(r.corners.astype(np.float32), r.ids) for r in used))
    try:
        rms, K, D, rvecs, tvecs, _, _, per_view = cv2.calibrateCameraExtended(
            list(objects), list(pixels), size, None, None
        )
    except cv2.error as err:  # a degenerate set of views: OpenCV's message is several lines
        reason = " ".join(str(err).split())[-160:]
        raise ValueError(
            f"cv2.calibrateCamera failed on {len(used)} photos ({reason}): photograph the board from more directions"
        ) from None
    intrinsics = CameraIntrinsics(K, D.ravel(), size, float(rms))
    out, k = [], 0
    for r in reports:
        if r.used:
            projected, _ = cv2.projectPoints(objects[k], rvecs[k], tvecs[k], K, D)
            r = ViewReport(r.name, r.corners, r.ids, float(per_view.ravel()[k]), projected.reshape(-1, 2))
            k += 1
        out.append(r)
    return intrinsics, out


def _view(board, spec: CharucoSpec, gray: np.ndarray, name: str) -> ViewReport:
    corners, ids = detect_charuco(gray, spec, name)
    problem = None
    if len(ids) == 0:
        problem = "no ChArUco corners found (is the whole sheet in focus, and is it this board?)"
    elif len(ids) < MIN_CORNERS:
        problem = f"only {len(ids)} corners found, {MIN_CORNERS} needed"
    elif board.checkCharucoCornersCollinear(ids.reshape(-1, 1).astype(np.int32)):
        problem = f"its {len(ids)} corners lie on one line"
    return ViewReport(name, corners, ids, problem=problem)


def draw_view(image: np.ndarray, report: ViewReport) -> np.ndarray:
    """``image`` (RGB uint8; grey is converted) with the view's corners drawn: each found
    corner a green circle with its id, where the calibrated camera puts it a red cross;
    line widths and text scale with the image."""
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2RGB) if image.ndim == 2 else image.copy()
    unit = max(out.shape[:2]) / 400.0  # one unit: 2.5 px on a 1000 px image
    thickness, radius = max(1, int(round(unit))), max(3, int(round(3 * unit)))
    for (u, v), corner_id in zip(report.corners, report.ids):
        centre = (int(round(u)), int(round(v)))
        cv2.circle(out, centre, radius, (0, 200, 0), thickness, cv2.LINE_AA)
        cv2.putText(
            out,
            str(corner_id),
            (centre[0] + radius, centre[1] - radius),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.35 * unit,
            (0, 160, 255),
            thickness,
            cv2.LINE_AA,
        )
    if report.reprojected is not None:
        for u, v in report.reprojected:
            cv2.drawMarker(
                out, (int(round(u)), int(round(v))), (255, 0, 0), cv2.MARKER_CROSS, 2 * radius, thickness, cv2.LINE_AA
            )
    line = f"{report.name}: {len(report.ids)} corners" + (
        f", {report.rms_px:.2f} px RMS" if report.rms_px is not None else f", not used: {report.problem}"
    )
    put_text_in_box(out, line, (radius, radius, out.shape[1] - radius, radius + 12 * unit), (255, 255, 0))
    return out
