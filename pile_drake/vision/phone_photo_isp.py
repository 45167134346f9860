"""The phone's side of a photo: from the light its lens forms to the JPEG it saves.

In order, as in a phone: the lens' distortion (a remap of the undistorted pinhole image,
exact to OpenCV's model, see :func:`lens_map`), vignetting, exposure and white balance in
linear light, motion blur, sensor noise (shot and read noise, correlated a little by
demosaicing), the sRGB curve with clipping, the phone's unsharp mask, JPEG."""

from __future__ import annotations

import cv2
import numpy as np

from .phone_photo_looks import linear_to_srgb8
from .phone_photo_scene import Light, PhoneCamera

#: linear RGB gains of a white balance that is off: a warm (tungsten-like) or cold cast
WHITE_BALANCE_GAINS = {
    "neutral": (1.0, 1.0, 1.0),
    "warm": (1.14, 1.0, 0.76),
    "cold": (0.84, 1.0, 1.2),
}
_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)


def lens_map(camera_matrix, distortion, image_size, step: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """For every pixel (u, v) of the distorted photo, where it lies in the undistorted
    pinhole image of the same ``camera_matrix``: (map_x, map_y), each (H, W) float32, so
    that ``cv2.remap(undistorted, map_x, map_y)`` is the photo and a point that
    ``cv2.projectPoints`` puts at (u, v) was drawn at the map's value there.

    The inverse of the distortion is ``cv2.undistortPoints`` with tight criteria, on a
    grid every ``step`` pixels (default: 8 up to 2000 pixels wide, 16 at 4032: the map
    curves less per pixel there), interpolated bilinearly to every pixel: smooth, it costs
    ~0.005 px and is 60 times faster than inverting every pixel. (OpenCV's bicubic
    resize does not reproduce even a linear ramp: 0.6 px off.)"""
    w, h = (int(v) for v in image_size)
    step = max(8, w // 250) if step is None else int(step)
    K = np.asarray(camera_matrix, dtype=float)
    nw, nh = -(-w // step) + 4, -(-h // step) + 4
    # grid node i sits at the centre of block i of `step` pixels, two blocks outside the
    # image on each side: cv2.resize by `step` then lands every node on its pixel
    u = (np.arange(nw) - 2 + 0.5) * step - 0.5
    v = (np.arange(nh) - 2 + 0.5) * step - 0.5
    uu, vv = np.meshgrid(u, v)
    pts = np.stack([uu.ravel(), vv.ravel()], axis=-1).reshape(-1, 1, 2)
    und = cv2.undistortPoints(pts, K, np.asarray(distortion, float), None, None, None, _CRITERIA).reshape(nh, nw, 2)
    maps = []
    for c, (f, p) in enumerate(((K[0, 0], K[0, 2]), (K[1, 1], K[1, 2]))):  # K has no skew
        node = (und[..., c] * f + p).astype(np.float32)
        full = cv2.resize(node, (nw * step, nh * step), interpolation=cv2.INTER_LINEAR)
        maps.append(np.ascontiguousarray(full[2 * step : 2 * step + h, 2 * step : 2 * step + w]))
    return maps[0], maps[1]


def develop(linear: np.ndarray, camera: PhoneCamera, light: Light, rng: np.random.Generator):
    """(rgb uint8 (H, W, 3), JPEG bytes or None) of the (H, W, 3) float32 linear image the
    lens forms on the sensor (already distorted)."""
    img = linear * _vignetting(camera)[..., None]
    gains = np.asarray(WHITE_BALANCE_GAINS[light.white_balance], np.float32)
    img *= light.exposure * gains * (0.8 if light.dim else 1.0)
    if camera.motion_blur_px > 0:
        img = cv2.filter2D(img, -1, motion_kernel(camera.motion_blur_px, camera.motion_blur_deg))
    if camera.noise > 0:
        img = _add_sensor_noise(img, camera.noise * (3.0 if light.dim else 1.0), rng)
    rgb = linear_to_srgb8(img)
    if camera.sharpen > 0:
        # phones sharpen the luminance-heavy detail a little: halos at edges, crisper noise
        blurred = cv2.GaussianBlur(rgb, (0, 0), 1.2)
        rgb = cv2.addWeighted(rgb, 1.0 + camera.sharpen, blurred, -camera.sharpen, 0.0)
    if camera.jpeg_quality is None:
        return rgb, None
    ok, buf = cv2.imencode(
        ".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, camera.jpeg_quality]
    )
    if not ok:
        raise ValueError("OpenCV could not encode the photo as JPEG")
    data = buf.tobytes()
    return decode_jpeg(data), data


def decode_jpeg(data: bytes) -> np.ndarray:
    """(H, W, 3) uint8 RGB of JPEG bytes."""
    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError("the bytes are not a JPEG image OpenCV can decode")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _vignetting(camera: PhoneCamera) -> np.ndarray:
    # smooth: computed every 16 px and interpolated (the power law on 12 MP takes ~1 s)
    w, h = camera.image_size
    K, step = camera.camera_matrix, 16
    x = (np.arange(0, w + 2 * step, step) - K[0, 2]) / (0.5 * w)
    y = (np.arange(0, h + 2 * step, step) - K[1, 2]) / (0.5 * w)
    r2 = (x[None, :] ** 2 + y[:, None] ** 2) / (1.0 + (h / w) ** 2)  # 1 at the corners
    coarse = (1.0 - camera.vignetting * r2**1.25).astype(np.float32)
    # node i at pixel i * step: a resize by `step` puts it at i * step + (step - 1) / 2
    M = np.array([[1.0 / step, 0.0, 0.0], [0.0, 1.0 / step, 0.0]])
    return cv2.warpAffine(
        coarse, M, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE
    )


def motion_kernel(length_px: float, angle_deg: float) -> np.ndarray:
    """A normalised line kernel ``length_px`` long at ``angle_deg`` (image x towards
    image y), centred so that blur moves nothing."""
    half = 0.5 * length_px
    size = 2 * int(np.ceil(half)) + 3
    k = np.zeros((size, size), np.float32)
    c = size // 2
    a = np.radians(angle_deg)
    for t in np.linspace(-half, half, max(int(8 * length_px), 2)):
        x, y = c + t * np.cos(a), c + t * np.sin(a)
        x0, y0 = int(np.floor(x)), int(np.floor(y))
        fx, fy = x - x0, y - y0
        k[y0, x0] += (1 - fx) * (1 - fy)
        k[y0, x0 + 1] += fx * (1 - fy)
        k[y0 + 1, x0] += (1 - fx) * fy
        k[y0 + 1, x0 + 1] += fx * fy
    return k / k.sum()


def _add_sensor_noise(img: np.ndarray, scale: float, rng: np.random.Generator) -> np.ndarray:
    # Poisson-Gaussian: variance a x + b in linear light; demosaicing and the phone's
    # denoiser correlate it over ~1 px (the blur's loss of spread is given back).
    # (in place: a 12 MP photo's temporaries otherwise cost seconds)
    a, b = 1.5e-4 * scale**2, (2e-3 * scale) ** 2
    sigma = np.maximum(img, 0.0)
    sigma *= a
    sigma += b
    np.sqrt(sigma, out=sigma)
    noise = rng.standard_normal(img.shape, dtype=np.float32)  # each colour's own
    noise *= 0.6
    noise += 0.8 * rng.standard_normal(img.shape[:2], dtype=np.float32)[..., None]  # shared by the three
    noise = cv2.GaussianBlur(noise, (0, 0), 0.7)
    noise *= sigma * np.float32(2.0 * np.sqrt(np.pi) * 0.7)
    img += noise
    return img
