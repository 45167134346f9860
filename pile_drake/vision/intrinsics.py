"""A camera's intrinsics: the pinhole matrix ``K`` and OpenCV's lens distortion, the image
size they were measured at, and the files they are kept in (no Drake).

Pixels are in OpenCV's convention (pixel centres at integer coordinates). A phone camera
is calibrated once at full resolution (:mod:`pile_drake.vision.charuco`) and its photos
are often downscaled: :meth:`CameraIntrinsics.for_image` gives the same camera at another
size of the same aspect. Distortion is removed point by point
(:meth:`CameraIntrinsics.undistort_points`): the board's markers and corners are measured
in the photo as taken, then moved to where the ideal pinhole camera of the same ``K``
would have seen them.

Files (:func:`load_intrinsics`, :meth:`CameraIntrinsics.save`): OpenCV's FileStorage
(YAML, XML, JSON, as OpenCV's calibration sample writes them), plain YAML or JSON
(``camera_matrix: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` with ``dist_coeffs``,
``distortion_coefficients`` or ``distortion``: a list; or no distortion at all), and ROS's
``camera_info`` YAML (``camera_matrix: {rows, cols, data}``). Every format is parsed by
``cv2.FileStorage``, which reads plain YAML and JSON maps as well as its own.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..util.files import atomic_path, atomic_write_json

#: How many coefficients OpenCV's distortion model takes: (k1, k2, p1, p2[, k3[, k4, k5,
#: k6[, s1, s2, s3, s4[, tx, ty]]]]).
DISTORTION_LENGTHS = (4, 5, 8, 12, 14)
#: The suffixes :meth:`CameraIntrinsics.save` writes.
SUFFIXES = (".yaml", ".yml", ".xml", ".json")
# Iterative undistortion until the point moves less than this (OpenCV's criterion), or
# this many iterations: the default (5 iterations, no test) leaves pixels of error in the
# corners of a wide-angle photo.
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)


@dataclass(frozen=True, eq=False)
class CameraIntrinsics:
    """One camera's pinhole matrix and lens distortion.

    ``camera_matrix``: 3 x 3 ``K`` (pixels), ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``,
    ``fx, fy > 0`` (no skew: OpenCV's model has none). ``distortion``: OpenCV's coefficients, 4, 5, 8, 12 or 14 of them (all
    zero for an ideal pinhole camera). ``image_size``: (width, height) in pixels of the
    images they were measured at, None when unknown. ``rms_px``: the calibration's RMS
    reprojection error (pixels), None when unknown."""

    camera_matrix: np.ndarray
    distortion: np.ndarray
    image_size: tuple[int, int] | None
    rms_px: float | None = None

    def __post_init__(self):
        K = _finite_array(self.camera_matrix, "the camera matrix")
        if K.shape != (3, 3):
            raise ValueError(f"the camera matrix must be 3 x 3, got shape {K.shape}")
        if not (K[0, 0] > 0 and K[1, 1] > 0):
            raise ValueError(f"the camera matrix's focal lengths fx, fy must be positive, got {K[0, 0]:g}, {K[1, 1]:g}")
        # OpenCV's camera model has no skew: its projections ignore K[0, 1].
        if not (np.all(K[[0, 1, 2, 2], [1, 0, 0, 1]] == 0) and K[2, 2] == 1):
            raise ValueError(f"the camera matrix must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got {K.tolist()}")
        D = _finite_array(self.distortion, "the distortion coefficients").ravel()
        if D.size not in DISTORTION_LENGTHS:
            raise ValueError(
                f"the distortion must have {', '.join(map(str, DISTORTION_LENGTHS))} coefficients, got {D.size}"
            )
        size = self.image_size
        if size is not None:
            if len(size) != 2 or not all(float(s).is_integer() and s > 0 for s in size):
                raise ValueError(f"image_size must be (width, height) in whole pixels, got {size!r}")
            size = (int(size[0]), int(size[1]))
        rms = self.rms_px
        if rms is not None:
            if not (np.isfinite(rms) and rms >= 0):
                raise ValueError(f"rms_px must be a finite number >= 0, got {rms!r}")
            rms = float(rms)
        K.flags.writeable = D.flags.writeable = False  # frozen means the arrays too
        for name, value in (("camera_matrix", K), ("distortion", D), ("image_size", size), ("rms_px", rms)):
            object.__setattr__(self, name, value)

    def __eq__(self, other) -> bool:
        if not isinstance(other, CameraIntrinsics):
            return NotImplemented
        return (
            np.array_equal(self.camera_matrix, other.camera_matrix)
            and np.array_equal(self.distortion, other.distortion)
            and (self.image_size, self.rms_px) == (other.image_size, other.rms_px)
        )

    def __hash__(self) -> int:
        return hash((self.camera_matrix.tobytes(), self.distortion.tobytes(), self.image_size, self.rms_px))

    @property
    def has_distortion(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return bool(np.any(self.distortion != 0))

    def for_image(self, width: int, height: int) -> CameraIntrinsics:
        """The same camera for images of ``width`` x ``height`` pixels: a resized photo of
        the size calibrated at (same aspect ratio, to a pixel of rounding). ``K`` scales
        about pixel centres (pixel ``u`` of the original covers ``[u - 0.5, u + 0.5]``, so
        ``u' = s (u + 0.5) - 0.5``); the distortion, a function of normalised rays, stays.
        Itself when the size is the same or unknown; ValueError for another aspect."""
        if self.image_size is None or self.image_size == (width, height):
            return self
        w, h = self.image_size
        if abs(height - h * width / w) > 1 or abs(width - w * height / h) > 1:
            raise ValueError(
                f"the intrinsics were calibrated at {w}x{h}, which a {width}x{height} image is not a "
                f"resized copy of (another aspect ratio: a crop?); calibrate at {width}x{height}"
            )
        sx, sy = width / w, height / h
        scale = np.array([[sx, 0.0, 0.5 * sx - 0.5], [0.0, sy, 0.5 * sy - 0.5], [0.0, 0.0, 1.0]])
        K = scale @ self.camera_matrix
        rms = None if self.rms_px is None else self.rms_px * np.sqrt(sx * sy)
        return CameraIntrinsics(K, self.distortion.copy(), (int(width), int(height)), rms)

    def undistort_points(self, uv) -> np.ndarray:
        """(n, 2) pixels of the photo as taken -> (n, 2) pixels where the ideal pinhole
        camera with the same ``K`` (no distortion) sees the same rays."""
        uv = _points(uv)
        if not self.has_distortion or len(uv) == 0:
            return uv
        src = uv.reshape(-1, 1, 2)
        K, D = self.camera_matrix, self.distortion
        if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4
            out = cv2.undistortPointsIter(src, K, D, None, K, _UNDISTORT_CRITERIA)
        else:  # OpenCV 5 folded the criteria into undistortPoints
            out = cv2.undistortPoints(src, K, D, None, K, criteria=_UNDISTORT_CRITERIA)
        return out.reshape(-1, 2)

    def distort_points(self, uv_ideal) -> np.ndarray:
        """The inverse of :meth:`undistort_points`: (n, 2) pixels of the ideal pinhole
        camera -> (n, 2) pixels of the photo as taken."""
        uv = _points(uv_ideal)
        if not self.has_distortion or len(uv) == 0:
            return uv
        (fx, _, cx), (_, fy, cy) = self.camera_matrix[:2]
        rays = np.column_stack([(uv[:, 0] - cx) / fx, (uv[:, 1] - cy) / fy, np.ones(len(uv))])
        zero = np.zeros(3)
        out, _ = cv2.projectPoints(rays, zero, zero, self.camera_matrix, self.distortion)
        return out.reshape(-1, 2)

    def to_dict(self) -> dict:
        """Plain lists and numbers under OpenCV's sample's keys (what the JSON file holds)."""
        out = {"camera_matrix": self.camera_matrix.tolist(), "distortion_coefficients": self.distortion.tolist()}
        if self.image_size is not None:
            out["image_width"], out["image_height"] = self.image_size
        if self.rms_px is not None:
            out["avg_reprojection_error"] = self.rms_px
        return out

    @classmethod
    def from_dict(cls, data: dict) -> CameraIntrinsics:
        """From any layout :func:`load_intrinsics` reads, parsed into plain values;
        ValueError naming what is missing or wrong."""
        return _from_document(data, "intrinsics")

    def save(self, path) -> Path:
        """Write to ``path`` atomically: ``.yaml``/``.yml``/``.xml`` as OpenCV's FileStorage
        (``camera_matrix`` and ``distortion_coefficients`` as ``opencv-matrix``,
        ``image_width``, ``image_height``, ``avg_reprojection_error``), ``.json`` as
        :meth:`to_dict`."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in SUFFIXES:
            raise ValueError(f"intrinsics file {str(path)!r} must end in {', '.join(SUFFIXES)}")
        if suffix == ".json":
            return atomic_write_json(path, self.to_dict(), allow_nan=False)
        with atomic_path(path, suffix=suffix) as tmp:
            storage = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
            storage.write("camera_matrix", self.camera_matrix)
            storage.write("distortion_coefficients", self.distortion.reshape(-1, 1))
            if self.image_size is not None:
                storage.write("image_width", self.image_size[0])
                storage.write("image_height", self.image_size[1])
            if self.rms_px is not None:
                storage.write("avg_reprojection_error", self.rms_px)
            storage.release()
        return path


def load_intrinsics(path, what: str = "--intrinsics") -> CameraIntrinsics:
    """The intrinsics in the file at ``path`` (any layout of this module's docstring); a
    file without distortion coefficients is an ideal pinhole camera. FileNotFoundError or a
    one-line ValueError naming ``what`` and the file."""
    path = Path(path)
    where = f"{what} {str(path)!r}"
    if not path.is_file():
        raise FileNotFoundError(f"{where} does not exist")
    if path.stat().st_size == 0:
        raise ValueError(f"{where} is empty")
    try:
        storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        opened = storage.isOpened()
        doc = _plain(storage.root()) if opened else None
    except Exception as err:  # cv2.error, or the SystemError its binding wraps it in
        cause = err.__cause__ or err
        reason = " ".join(str(cause).split())
        reason = reason.split("error: ", 1)[-1][:160]
        raise ValueError(f"{where} is not YAML, JSON or OpenCV XML ({reason})") from None
    if not opened:
        raise ValueError(f"{where} is not YAML, JSON or OpenCV XML")
    return _from_document(doc, where)


def _from_document(doc, where: str) -> CameraIntrinsics:
    """Intrinsics from a parsed document (plain dicts, lists, numbers, strings)."""
    if not isinstance(doc, dict) or "camera_matrix" not in doc:
        raise ValueError(f"{where} has no camera_matrix (a 3 x 3 list, or rows, cols, data)")
    K = _matrix(doc["camera_matrix"], where, "camera_matrix")
    if K.size != 9:
        raise ValueError(f"{where}: camera_matrix must be 3 x 3, got {K.size} values")
    keys = [k for k in ("distortion_coefficients", "dist_coeffs", "distortion", "D") if k in doc]
    D = _matrix(doc[keys[0]], where, keys[0]).ravel() if keys else np.zeros(5)
    if D.size == 0:  # ROS writes an empty list for a camera without a distortion model
        D = np.zeros(5)
    width, height = doc.get("image_width"), doc.get("image_height")
    size = None if width is None or height is None else (width, height)
    rms = doc.get("avg_reprojection_error", doc.get("rms_px"))
    try:
        return CameraIntrinsics(K.reshape(3, 3), D, size, rms)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{where}: {err}") from None


def _matrix(value, where: str, key: str) -> np.ndarray:
    # A nested list, a flat list, or a {rows, cols, data} map (OpenCV's opencv-matrix, ROS).
    if isinstance(value, dict):
        if "data" not in value:
            raise ValueError(f"{where}: {key} is a map without data")
        rows, cols = value.get("rows"), value.get("cols")
        data = np.asarray(_numbers(value["data"], where, key), float).ravel()
        if rows is not None and cols is not None and rows * cols != data.size:
            raise ValueError(f"{where}: {key} says {rows} x {cols} but holds {data.size} values")
        return data.reshape(rows, cols) if rows is not None and cols is not None else data
    return np.asarray(_numbers(value, where, key), float)


def _numbers(value, where: str, key: str):
    try:
        out = np.asarray(value, float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: {key} must hold numbers only, got {json.dumps(value)[:80]}") from None
    if not np.isfinite(out).all():
        raise ValueError(f"{where}: {key} must be finite, got {json.dumps(out.tolist())[:80]}")
    return out


def _plain(node):
    """A cv2.FileNode as plain Python values (dicts, lists, int, float, str)."""
    if node.isMap():
        return {key: _plain(node.getNode(key)) for key in node.keys()}
    if node.isSeq():
        return [_plain(node.at(i)) for i in range(node.size())]
    if node.isInt():
        return int(node.real())
    if node.isReal():
        return float(node.real())
    if node.isString():
        return node.string()
    return None


def _finite_array(value, what: str) -> np.ndarray:
    try:
        out = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be numbers, got {value!r}") from None
    if not np.isfinite(out).all():
        raise ValueError(f"{what} must be finite, got {out.tolist()}")
    return out


def _points(uv) -> np.ndarray:
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise ValueError(f"points must be an (n, 2) array of pixels, got shape {uv.shape}")
    return uv.copy()
