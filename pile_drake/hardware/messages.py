"""Checks on the LCM messages that come in from outside: a message that fails one is
rejected with the reason, never handed to Drake's C++ receivers (which abort on a wrong
joint count) and never turned into a command.

The checks are those of :mod:`pile_drake.hardware.message_decoding`, which also decodes
the raw bytes of a subscription safely; here they take decoded messages and return the
reason (None for a good message), as :class:`~pile_drake.hardware.message_gate.LcmMessageGate`
wants them."""

from __future__ import annotations

import time

from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image_array, lcmt_scope

from .message_decoding import (
    MessageRejected,
    color_image,
    color_pixels,
    decode_any_image,
    validate_command,
    validate_status,
    validate_truth,
)

__all__ = [
    "check_command",
    "check_image_array",
    "check_status",
    "color_image",
    "decode_color_image",
    "grab_color_image",
    "image_fingerprint",
    "truth_poses",
]


def _reason(check, *args) -> str | None:
    try:
        check(*args)
    except MessageRejected as err:
        return str(err)
    return None


def check_status(msg: lcmt_iiwa_status, num_joints: int) -> str | None:
    """None for a well-formed status of ``num_joints`` joints, else why not."""
    return _reason(validate_status, msg, num_joints)


def check_command(msg: lcmt_iiwa_command, num_joints: int) -> str | None:
    """None for a well-formed position command of ``num_joints`` joints, else why not."""
    return _reason(validate_command, msg, num_joints)


def check_image_array(msg: lcmt_image_array, width: int, height: int) -> str | None:
    """None for an image array holding an 8-bit colour image of ``width`` x ``height``
    pixels (raw or zlib-compressed, inflating to exactly the image), else why not."""
    return _reason(color_pixels, msg, (width, height))


def truth_poses(msg: lcmt_scope):
    """The (n, 3) true carrot poses of a truth message, or None if malformed."""
    try:
        return validate_truth(msg)
    except MessageRejected:
        return None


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
    """The colour image of an image array as an (H, W, 3) uint8 RGB array;
    :class:`MessageRejected` (a ValueError) saying why if it has none that decodes (the
    reasons of :func:`check_image_array`)."""
    return color_pixels(msg).copy()


def grab_color_image(lcm, channel: str, timeout: float = 5.0):
    """The next valid colour image on ``channel`` of ``lcm`` (a ``DrakeLcm``), as
    :func:`decode_color_image` returns it; TimeoutError if none comes in ``timeout`` s."""
    got = []

    def on_image(data):
        if not got:
            try:
                got.append(decode_any_image(data))
            except MessageRejected:
                pass

    lcm.Subscribe(channel, on_image)  # DrakeLcm cannot unsubscribe: the handler goes idle once it has one
    deadline = time.monotonic() + timeout
    while not got and time.monotonic() < deadline:
        lcm.HandleSubscriptions(20)
    if not got:
        raise TimeoutError(f"no colour image on LCM channel {channel!r} within {timeout} s")
    return got[0]
