"""Checks on the LCM messages that come in from outside: a message that fails one is
rejected with the reason, never handed to Drake's C++ receivers (which abort on a wrong
joint count) and never turned into a command."""

from __future__ import annotations

import math
import time
import zlib

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image, lcmt_image_array, lcmt_scope

_STATUS_ARRAYS = (
    "joint_position_measured",
    "joint_position_commanded",
    "joint_velocity_estimated",
    "joint_torque_measured",
    "joint_torque_commanded",
    "joint_torque_external",
)
_COLOR_FORMATS = {lcmt_image.PIXEL_FORMAT_RGB: 3, lcmt_image.PIXEL_FORMAT_RGBA: 4}
_COMPRESSIONS = (lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED, lcmt_image.COMPRESSION_METHOD_ZLIB)


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


def check_status(msg: lcmt_iiwa_status, num_joints: int) -> str | None:
    """None for a well-formed status of ``num_joints`` joints, else why not."""
    if msg.num_joints != num_joints:
        return f"an iiwa status with {msg.num_joints} joints (the arm has {num_joints})"
    for name in _STATUS_ARRAYS:
        values = getattr(msg, name)
        if len(values) != num_joints:
            return f"an iiwa status whose {name} has {len(values)} entries, not {num_joints}"
    if not _finite(msg.joint_position_measured):
        return "an iiwa status with non-finite measured positions"
    return None


def check_command(msg: lcmt_iiwa_command, num_joints: int) -> str | None:
    """None for a well-formed position command of ``num_joints`` joints, else why not."""
    if msg.num_joints != num_joints or len(msg.joint_position) != num_joints:
        return f"an iiwa command with {msg.num_joints} joints (the arm has {num_joints})"
    if msg.num_torques not in (0, num_joints) or len(msg.joint_torque) != msg.num_torques:
        return f"an iiwa command with {msg.num_torques} torques (0 or {num_joints} expected)"
    if not _finite(msg.joint_position) or not _finite(msg.joint_torque):
        return "an iiwa command with non-finite values"
    return None


def color_image(msg: lcmt_image_array) -> lcmt_image | None:
    """The first 8-bit RGB or RGBA image of the array (the one ``LcmImageArrayToImages``
    decodes as the colour image), or None."""
    for image in msg.images[: max(msg.num_images, 0)]:
        if image.pixel_format in _COLOR_FORMATS and image.channel_type == lcmt_image.CHANNEL_TYPE_UINT8:
            return image
    return None


def check_image_array(msg: lcmt_image_array, width: int, height: int) -> str | None:
    """None for an image array holding an 8-bit colour image of ``width`` x ``height``
    pixels (raw or zlib-compressed), else why not."""
    pixels = _color_pixels(msg, (width, height))
    return pixels if isinstance(pixels, str) else None


def _color_pixels(msg: lcmt_image_array, size=None) -> bytes | str:
    """The colour image's pixel bytes (inflated), or why there are none; ``size`` (width,
    height) is the size it must have."""
    if msg.num_images != len(msg.images) or msg.num_images < 1:
        return f"an image array with {msg.num_images} images declared and {len(msg.images)} present"
    image = color_image(msg)
    if image is None:
        kinds = [(i.pixel_format, i.channel_type) for i in msg.images]
        return f"an image array with no 8-bit RGB or RGBA image (pixel format, channel type: {kinds})"
    if size is not None and (image.width, image.height) != tuple(size):
        return f"a {image.width}x{image.height} camera image; the calibration is for {size[0]}x{size[1]}"
    if image.compression_method not in _COMPRESSIONS:
        return f"a camera image compressed with method {image.compression_method} (raw or zlib expected)"
    if image.size != len(image.data):
        return f"a camera image declaring {image.size} bytes and holding {len(image.data)}"
    need = image.width * _COLOR_FORMATS[image.pixel_format]
    pixels = bytes(image.data)
    if image.compression_method == lcmt_image.COMPRESSION_METHOD_ZLIB:
        try:  # the decoder would abort on a stream that does not inflate to the image
            pixels = zlib.decompress(pixels)
        except zlib.error as err:
            return f"a zlib camera image that does not decompress ({err})"
    if image.row_stride < need or len(pixels) < image.row_stride * image.height:
        return f"a camera image of {len(pixels)} pixel bytes, too few for {image.width}x{image.height} pixels"
    return pixels


def truth_poses(msg: lcmt_scope):
    """The (n, 3) true carrot poses of a truth message, or None if malformed."""
    values = np.asarray(msg.value, dtype=float)
    if msg.size != len(values) or len(values) % 3 or not np.all(np.isfinite(values)):
        return None
    return values.reshape(-1, 3)


def image_fingerprint(msg: lcmt_image_array):
    """What tells a new image array from the last one without reading all of its pixels:
    the header and each image's size and first and last bytes."""
    return (
        msg.header.utime,
        msg.header.seq,
        msg.num_images,
        tuple((i.size, bytes(i.data[:2048]), bytes(i.data[-2048:])) for i in msg.images),
    )


def decode_color_image(msg: lcmt_image_array):
    """The colour image of an image array as an (H, W, 3) uint8 RGB array; ValueError
    saying why if it has none that decodes (the reasons of :func:`check_image_array`)."""
    pixels = _color_pixels(msg)
    if isinstance(pixels, str):
        raise ValueError(f"cannot decode {pixels}")
    image = color_image(msg)
    channels = _COLOR_FORMATS[image.pixel_format]
    rows = np.frombuffer(pixels, np.uint8)[: image.row_stride * image.height].reshape(image.height, image.row_stride)
    return rows[:, : image.width * channels].reshape(image.height, image.width, channels)[..., :3].copy()


def grab_color_image(lcm, channel: str, timeout: float = 5.0):
    """The next valid colour image on ``channel`` of ``lcm`` (a ``DrakeLcm``), as
    :func:`decode_color_image` returns it; TimeoutError if none comes in ``timeout`` s."""
    got = []

    def on_image(data):
        if not got:
            try:
                got.append(decode_color_image(lcmt_image_array.decode(data)))
            except (ValueError, IndexError):
                pass

    lcm.Subscribe(channel, on_image)  # DrakeLcm cannot unsubscribe: the handler goes idle once it has one
    deadline = time.monotonic() + timeout
    while not got and time.monotonic() < deadline:
        lcm.HandleSubscriptions(20)
    if not got:
        raise TimeoutError(f"no colour image on LCM channel {channel!r} within {timeout} s")
    return got[0]
