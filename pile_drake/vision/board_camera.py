"""Where a camera sees each plane of the board: board points at any height to photo pixels,
lens distortion included (no Drake).

A cutting board is 2-3 cm thick and its markers often lie on a sheet under it, so the
markers, the board's top and the carrots' top faces are three parallel planes, ``z = m``,
``z = 0`` and ``z = h`` of board frame B. A pinhole camera sees the plane ``z`` through the
homography ``K [r1 r2 t + z r3]``, which is affine in ``z``:

    H(z) = H0 + z w,     H0 = K [r1 r2 t],   w = K r3

(:class:`PlaneHomographies`). With intrinsics, ``H0`` and ``w`` come from the pose the
markers give by PnP. Without, the markers' plane is measured exactly by its homography,
``H(m)``, and only the height step ``w`` needs the camera: :func:`estimate_focal_length`
recovers the focal length from that homography (square pixels, principal point at the
image centre: true of phones and lab cameras to a few per cent), with how sure it is.

Pixels are the ideal pinhole camera's ("undistorted"); :class:`LensDistortion` maps them
to and from the photo's own pixels with OpenCV's distortion model.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)


@dataclass(frozen=True)
class LensDistortion:
    """OpenCV's lens model: camera matrix ``K`` and distortion coefficients (k1, k2, p1,
    p2[, k3, ...]). ``distort`` maps ideal pinhole pixels to the photo's pixels,
    ``undistort`` back (iterated to 1e-10, far below a pixel)."""

    camera_matrix: np.ndarray
    coefficients: np.ndarray

    def __post_init__(self):
        K = np.asarray(self.camera_matrix, dtype=float)
        d = np.asarray(self.coefficients, dtype=float).ravel()
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ValueError(f"a camera matrix must be a finite 3 x 3 matrix with fx, fy > 0, got {K.tolist()}")
        if d.size not in (4, 5, 8, 12, 14) or not np.all(np.isfinite(d)):
            raise ValueError(f"distortion needs 4, 5, 8, 12 or 14 finite coefficients, got {d.tolist()}")
        object.__setattr__(self, "camera_matrix", K)
        object.__setattr__(self, "coefficients", d)

    @property
    def is_identity(self) -> bool:
        return not np.any(self.coefficients)

    def distort(self, uv) -> np.ndarray:
        """Photo pixels (..., 2) of ideal pinhole pixels (..., 2)."""
        uv = np.asarray(uv, dtype=float)
        if self.is_identity:
            return uv.copy()
        flat = uv.reshape(-1, 2)
        rays = cv2.undistortPoints(flat.reshape(-1, 1, 2), self.camera_matrix, None).reshape(-1, 2)  # K^-1 only
        out, _ = cv2.projectPoints(
            np.column_stack([rays, np.ones(len(rays))]), np.zeros(3), np.zeros(3), self.camera_matrix, self.coefficients
        )
        return out.reshape(uv.shape)

    def undistort(self, uv) -> np.ndarray:
        """Ideal pinhole pixels (..., 2) of photo pixels (..., 2)."""
        uv = np.asarray(uv, dtype=float)
        if self.is_identity:
            return uv.copy()
        out = cv2.undistortPoints(
            uv.reshape(-1, 1, 2),
            self.camera_matrix,
            self.coefficients,
            R=None,
            P=self.camera_matrix,
            criteria=_UNDISTORT_CRITERIA,
        )
        return out.reshape(uv.shape)


def homogeneous_apply(H: np.ndarray, xy) -> np.ndarray:
    """``H`` applied to points (..., 2): the (..., 2) images, divided through."""
    xy = np.asarray(xy, dtype=float)
    p = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1) @ np.asarray(H, dtype=float).T
    return p[..., :2] / p[..., 2:3]


@dataclass(frozen=True)
class PlaneHomographies:
    """``H(z) = H0 + z w``: the ideal-pixel homography of the plane ``z`` of B (m), every
    plane at once. ``H0`` is the board top's (z = 0); ``w`` is the camera's z axis
    (``K r3`` in the scale of ``H0``); ``w = 0`` knows one plane only (the old
    calibrations)."""

    H0: np.ndarray
    w: np.ndarray

    def __post_init__(self):
        H0, w = np.asarray(self.H0, dtype=float), np.asarray(self.w, dtype=float).ravel()
        if H0.shape != (3, 3) or w.shape != (3,) or not (np.all(np.isfinite(H0)) and np.all(np.isfinite(w))):
            raise ValueError("plane homographies need a finite 3 x 3 H0 and a finite 3-vector w")
        # Oriented and scaled once, so that the board centre's depth is +1 in every plane
        # near the board (a fitted homography has either sign).
        s = H0[2, 2]
        if abs(s) < 1e-12:
            raise ValueError("the board's centre is at infinity in this view (the homography's H[2, 2] is 0)")
        object.__setattr__(self, "H0", H0 / s)
        object.__setattr__(self, "w", w / s)

    def at(self, z: float) -> np.ndarray:
        """3 x 3 homography of the plane ``z`` (m) of B."""
        H = self.H0.copy()
        H[:, 2] += float(z) * self.w
        return H

    def project(self, xy, z: float = 0.0) -> np.ndarray:
        """Ideal pixels (..., 2) of board points (..., 2) on the plane ``z``."""
        return homogeneous_apply(self.at(z), xy)

    def to_board(self, uv, z: float = 0.0) -> np.ndarray:
        """Board points (..., 2) on the plane ``z`` seen at ideal pixels (..., 2)."""
        return homogeneous_apply(np.linalg.inv(self.at(z)), uv)

    @classmethod
    def from_pose(cls, K, X_CB) -> PlaneHomographies:
        """The planes of a camera ``K`` seeing B at pose ``X_CB`` (4 x 4, B in the camera's
        optical frame)."""
        K, X = np.asarray(K, dtype=float), np.asarray(X_CB, dtype=float)
        R, t = X[:3, :3], X[:3, 3]
        return cls(K @ np.column_stack([R[:, 0], R[:, 1], t]), K @ R[:, 2])

    @classmethod
    def from_plane(cls, H_m, m: float, K) -> PlaneHomographies:
        """The planes of a measured homography ``H_m`` of the plane ``z = m`` and a camera
        matrix ``K``: ``H_m = s K [r1 r2 t_m]`` fixes ``s`` and ``r3 = r1 x r2``, so the
        measured plane stays exactly as measured and ``K`` only sets the height step."""
        H_m, K = np.asarray(H_m, dtype=float), np.asarray(K, dtype=float)
        M = np.linalg.solve(K, H_m)
        r1, r2 = M[:, 0], M[:, 1]
        scale = np.sqrt(np.linalg.norm(r1) * np.linalg.norm(r2))
        if M[2, 2] < 0:  # the board in front of the camera: t_z > 0
            scale = -scale
        r3 = np.cross(r1 / scale, r2 / scale)
        r3 /= np.linalg.norm(r3)
        w = scale * (K @ r3)
        H0 = H_m.copy()
        H0[:, 2] -= float(m) * w
        return cls(H0, w)


@dataclass(frozen=True)
class FocalEstimate:
    """The focal length (pixels) a plane's homography implies, with its standard
    deviation from the corners' noise (``std_px``; ``inf`` when the view does not
    determine it, e.g. looking straight down)."""

    focal_px: float
    std_px: float

    @property
    def relative_std(self) -> float:
        return self.std_px / self.focal_px if self.focal_px > 0 else np.inf


def focal_from_homography(H, principal_point) -> float:
    """The focal length (pixels) for which the plane homography ``H`` is a rotation's
    first two columns (equal norms, orthogonal; square pixels, no skew, principal point
    given), by least squares over both conditions (Zhang's constraints with one
    unknown). NaN where no positive focal length fits (a view straight down, or no
    perspective at all)."""
    H = np.asarray(H, dtype=float)
    cx, cy = principal_point
    A = np.array([[1.0, 0.0, -cx], [0.0, 1.0, -cy], [0.0, 0.0, 1.0]]) @ H
    a1, a2 = A[:, 0] / np.linalg.norm(A[:, 0]), A[:, 1] / np.linalg.norm(A[:, 0])
    # conditions p w + q = 0 in w = 1 / f^2
    p = np.array([a1[0] * a2[0] + a1[1] * a2[1], a1[0] ** 2 + a1[1] ** 2 - a2[0] ** 2 - a2[1] ** 2])
    q = np.array([a1[2] * a2[2], a1[2] ** 2 - a2[2] ** 2])
    denom = float(p @ p)
    if denom < 1e-300:
        return float("nan")
    w = -float(p @ q) / denom
    return float(1.0 / np.sqrt(w)) if w > 0 else float("nan")


def estimate_focal_length(
    plane_points, pixels, principal_point, noise_px: float, samples: int = 64, seed: int = 0
) -> FocalEstimate:
    """The focal length implied by the homography of ``plane_points`` (n, 2, m) seen at
    ideal ``pixels`` (n, 2), and its spread when the pixels move by ``noise_px``
    (Gaussian, per coordinate): the fit repeated ``samples`` times on perturbed corners.
    A fixed seed: the same corners give the same estimate."""
    plane_points = np.asarray(plane_points, dtype=np.float64)
    pixels = np.asarray(pixels, dtype=np.float64)
    H, _ = cv2.findHomography(plane_points, pixels, 0)
    if H is None:
        return FocalEstimate(float("nan"), float("inf"))
    f = focal_from_homography(H, principal_point)
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(samples):
        Hs, _ = cv2.findHomography(plane_points, pixels + rng.normal(0.0, noise_px, pixels.shape), 0)
        draws.append(np.nan if Hs is None else focal_from_homography(Hs, principal_point))
    draws = np.asarray(draws)
    if not np.isfinite(f) or np.mean(np.isfinite(draws)) < 0.9:
        return FocalEstimate(f, float("inf"))
    return FocalEstimate(f, float(np.std(draws[np.isfinite(draws)])))


def centred_camera_matrix(focal_px: float, width: int, height: int) -> np.ndarray:
    """K with square pixels and the principal point at the image's centre (pixel centres
    at integer coordinates)."""
    return np.array([[focal_px, 0.0, 0.5 * width - 0.5], [0.0, focal_px, 0.5 * height - 0.5], [0.0, 0.0, 1.0]])


def solve_board_pose(object_points, pixels, K) -> np.ndarray:
    """4 x 4 X_CB of coplanar board points (n, 3) seen at ideal ``pixels`` (n, 2) by a
    camera ``K`` (the points on their own plane, z = 0): both of IPPE's planar solutions refined by Levenberg-Marquardt, the one
    that fits better kept (taking IPPE's first alone chose a pose 300 px off for a sheet
    laid a quarter turn). ValueError when the points do not determine it."""
    obj = np.ascontiguousarray(object_points, dtype=np.float64)
    img = np.ascontiguousarray(pixels, dtype=np.float64)
    try:
        count, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, K, None, flags=cv2.SOLVEPNP_IPPE)
    except cv2.error:
        count = 0
    best = None
    for rvec, tvec in zip(rvecs, tvecs) if count else ():
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, None, rvec.copy(), tvec.copy())
        projected, _ = cv2.projectPoints(obj, rvec, tvec, K, None)
        err = float(np.sum((projected.reshape(-1, 2) - img) ** 2))
        if best is None or err < best[0]:
            best = (err, rvec, tvec)
    if best is None:
        raise ValueError("the marker corners do not determine the camera's pose (PnP failed)")
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = cv2.Rodrigues(best[1])[0], np.ravel(best[2])
    return X


@dataclass(frozen=True)
class SelfCalibration:
    """A camera measured from one view of coplanar points: ``camera_matrix`` (focal length
    fitted, square pixels, principal point at the centre), ``distortion`` (k1 fitted,
    the rest 0), the pose ``X_CB`` and the corners' RMS error (px)."""

    camera_matrix: np.ndarray
    distortion: np.ndarray
    X_CB: np.ndarray
    rms_px: float


def self_calibrate(board_xy, pixels, plane_height: float, image_size, focal_guess: float, radial: bool = True):
    """The focal length, the first radial distortion coefficient and the pose from points
    ``board_xy`` (n, 2) on the plane ``z = plane_height`` of B seen at photo ``pixels``
    (n, 2), by ``cv2.calibrateCamera`` on this one view with everything else held (the
    principal point at the centre, square pixels, no tangential or higher terms): 8
    unknowns from 2 n numbers. A phone's barrel distortion (k1 ~ -0.1) costs 2-4 mm on
    the board if left out, more than the aim; the markers alone measure it to a few
    per cent. None when OpenCV's fit fails."""
    width, height = (int(v) for v in image_size)
    obj = np.column_stack([board_xy, np.zeros(len(board_xy))]).astype(np.float32)
    img = np.asarray(pixels, np.float32)
    K0 = centred_camera_matrix(focal_guess, width, height)
    flags = (
        cv2.CALIB_USE_INTRINSIC_GUESS
        | cv2.CALIB_FIX_PRINCIPAL_POINT
        | cv2.CALIB_FIX_ASPECT_RATIO
        | cv2.CALIB_ZERO_TANGENT_DIST
        | cv2.CALIB_FIX_K2
        | cv2.CALIB_FIX_K3
    )
    if not radial:
        flags |= cv2.CALIB_FIX_K1
    try:
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera([obj], [img], (width, height), K0, np.zeros(5), flags=flags)
    except cv2.error:
        return None
    K, dist = np.asarray(K, float), np.asarray(dist, float).ravel()[:5]
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist)) and K[0, 0] > 0):
        return None
    R = cv2.Rodrigues(rvecs[0])[0]
    X = np.eye(4)
    # the fit's plane is z = 0: B's point (x, y, plane_height) is the fit's (x, y, 0)
    X[:3, :3], X[:3, 3] = R, np.ravel(tvecs[0]) - plane_height * R[:, 2]
    return SelfCalibration(K, dist, X, float(rms))
