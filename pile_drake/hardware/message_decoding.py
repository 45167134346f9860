"""Decoding the LCM messages the controller and the simulated robot take in, from the raw
bytes of a subscription, so that no message can crash them, blind them or make them
inflate it.

Anyone on the bus can send anything on a channel. The generated Python types decode
whatever they are given: ``lcmt_iiwa_status.decode`` raises on truncated or foreign bytes,
builds a status of any joint count (Drake's C++ receivers abort on a wrong one), and takes
NaN for a position; ``zlib.decompress`` inflates a 1 MB camera message to whatever it
inflates to (1 GiB, say). Each decoder here works on the bytes and, in this order,

- bounds their length before reading them: an iiwa status has one exact length for a
  joint count (:func:`status_size`), a command a range, an image array at most the
  calibrated image's raw size plus a header allowance (:func:`image_message_limit`), a
  truth message at most :data:`MAX_TRUTH_VALUES` values;
- checks the type's fingerprint and the counts the message declares against its length;
- decodes inside ``try``;
- checks what it decoded: the joint count, every array's length, every float finite, the
  time not negative; for a camera image its size (the calibrated one), pixel format, row
  stride, compression and data length. zlib data is inflated to at most the calibrated
  image's size, whatever the message says, so a message never takes more memory than one
  frame.

What fails raises :class:`MessageRejected`, a ``ValueError`` whose ``kind`` is one of
:data:`KINDS` and whose text is a one-line reason naming the numbers:

- ``truncated``: shorter than the message it says it is (or cut inside a field);
- ``oversized``: longer than any message of the expected kind may be;
- ``garbage``: not a message of the type at all (another fingerprint);
- ``joint count``: a well-formed message for another number of joints (or torques);
- ``non-finite``: a NaN or infinite float;
- ``image size``: a camera image of another size than the calibration's;
- ``declared size``: a count or size the message declares that its data does not match;
- ``inflation``: zlib data that does not inflate to exactly the image;
- ``format``: a value of the wrong kind (a negative time, no 8-bit colour image, another
  compression, poses that are not triples).

:class:`RejectionLog` counts rejections per channel and kind and logs them so that a
flood cannot drown the log. The checks on decoded messages (``check_status`` and the like
in :mod:`pile_drake.hardware.messages`) are the ones here.
"""

from __future__ import annotations

import functools
import io
import logging
import struct
import threading
import zlib
from collections import Counter

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image, lcmt_image_array, lcmt_scope

log = logging.getLogger("pile_drake.hardware")

KINDS = (
    "truncated",
    "oversized",
    "garbage",
    "joint count",
    "non-finite",
    "image size",
    "declared size",
    "inflation",
    "format",
)

# the per-joint arrays of a status (seven: joint_position_ipo too), read off the type
STATUS_ARRAYS = tuple(
    name for name, dims in zip(lcmt_iiwa_status.__slots__, lcmt_iiwa_status.__dimensions__) if dims == ["num_joints"]
)
MAX_JOINTS = 64  # a length that fits more joints than this is no arm's status, just too long
MAX_TRUTH_VALUES = 3 * 10_000
ROW_PADDING = 64  # bytes a camera image's row may be padded by
HEADER_ALLOWANCE = 64 * 1024  # bytes an image array may hold besides its colour image's pixels
MAX_UNCALIBRATED = (4096, 4096)  # the largest image decoded where no calibration says the size

_FINGERPRINT = 8
_INFLATE_PIECE = 64 * 1024
_HEAD = struct.Struct(">8sqi")  # fingerprint, utime and the first count of a status, command or scope
_COLOR_FORMATS = {lcmt_image.PIXEL_FORMAT_RGB: 3, lcmt_image.PIXEL_FORMAT_RGBA: 4}
_COMPRESSIONS = (lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED, lcmt_image.COMPRESSION_METHOD_ZLIB)


class MessageRejected(ValueError):
    """A message that failed a check: ``kind`` is one of :data:`KINDS`, the text says why."""

    def __init__(self, kind: str, reason: str):
        if kind not in KINDS:
            raise ValueError(f"no rejection kind {kind!r} (one of {KINDS})")
        super().__init__(reason)
        self.kind = kind


def _encoded_size(lcm_type, **fields) -> int:
    msg = lcm_type()
    for name, value in fields.items():
        setattr(msg, name, value)
    return len(msg.encode())


@functools.cache
def status_size(num_joints: int) -> int:
    """The exact byte length of an encoded ``lcmt_iiwa_status`` of ``num_joints`` joints."""
    return _encoded_size(lcmt_iiwa_status, num_joints=num_joints, **{a: [0.0] * num_joints for a in STATUS_ARRAYS})


@functools.cache
def _command_size(num_joints: int, num_torques: int) -> int:
    return _encoded_size(
        lcmt_iiwa_command,
        num_joints=num_joints,
        joint_position=[0.0] * num_joints,
        num_torques=num_torques,
        joint_torque=[0.0] * num_torques,
    )


@functools.cache
def _scope_sizes() -> tuple[int, int]:
    """An encoded ``lcmt_scope``'s length with no values, and each value's bytes."""
    empty = _encoded_size(lcmt_scope, size=0, value=[])
    return empty, _encoded_size(lcmt_scope, size=1, value=[0.0]) - empty


def _scope_size(num_values: int) -> int:
    empty, each = _scope_sizes()  # by arithmetic: a message may declare any count
    return empty + each * num_values


def image_message_limit(width: int, height: int) -> int:
    """The largest byte length an ``lcmt_image_array`` of a ``width`` x ``height`` colour
    image may have: its raw RGBA pixels in rows padded by up to :data:`ROW_PADDING` bytes,
    and :data:`HEADER_ALLOWANCE` for the headers. (An array that carries depth or label
    images of that size beside it is longer, and rejected.)"""
    return (4 * width + ROW_PADDING) * height + HEADER_ALLOWANCE


# -- the bytes ---------------------------------------------------------------------------


def _as_bytes(data, what: str) -> bytes:
    if isinstance(data, (bytes, bytearray, memoryview)):
        return bytes(data)
    raise MessageRejected("format", f"{what} given as {type(data).__name__}, not bytes")


def _check_fingerprint(data: bytes, lcm_type, what: str) -> None:
    """garbage if ``data`` starts with another type's fingerprint (too short to have one passes)."""
    want = lcm_type._get_packed_fingerprint()
    got = data[:_FINGERPRINT]
    if len(got) == _FINGERPRINT and got != want:
        raise MessageRejected(
            "garbage",
            f"{what} of {len(data)} bytes with fingerprint {got.hex()} ({lcm_type.__name__}'s is {want.hex()})",
        )


def _declared_count(data: bytes, lcm_type) -> int | None:
    """The count after the fingerprint and utime (num_joints, a scope's size), or None if
    ``data`` is too short for it or another type's."""
    if len(data) < _HEAD.size or data[:_FINGERPRINT] != lcm_type._get_packed_fingerprint():
        return None
    return _HEAD.unpack_from(data)[2]


def _decode(data: bytes, lcm_type, what: str):
    """``lcm_type.decode(data)``, any failure (bytes left over too) a :class:`MessageRejected`."""
    if len(data) < _FINGERPRINT:
        raise MessageRejected("truncated", f"{what} of {len(data)} bytes (its fingerprint alone takes {_FINGERPRINT})")
    _check_fingerprint(data, lcm_type, what)
    buf = io.BytesIO(data)
    try:
        msg = lcm_type.decode(buf)
    except (struct.error, IndexError, RuntimeError, OverflowError, EOFError) as err:
        raise MessageRejected("truncated", f"{what} of {len(data)} bytes that ends inside a field ({err})") from None
    except ValueError as err:  # "Decode error": a fingerprint (of a nested type) that is not the type's
        raise MessageRejected("garbage", f"{what} of {len(data)} bytes that does not decode ({err})") from None
    except Exception as err:  # whatever else a hostile message provokes: rejected, never raised on
        raise MessageRejected("garbage", f"{what} of {len(data)} bytes that does not decode ({err!r})") from None
    if buf.tell() != len(data):
        raise MessageRejected(
            "declared size",
            f"{what} of {len(data)} bytes that ends after {buf.tell()} ({len(data) - buf.tell()} left over)",
        )
    return msg


# -- checks on decoded messages ------------------------------------------------------------


def _check_finite(msg, fields, what: str) -> None:
    for name in fields:
        values = np.asarray(getattr(msg, name), dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            raise MessageRejected(
                "non-finite",
                f"{what} with a non-finite {name}[{bad[0]}] = {values[bad[0]]} ({len(bad)} of {len(values)} entries)",
            )


def _check_utime(msg, what: str) -> None:
    if msg.utime < 0:
        raise MessageRejected("format", f"{what} with utime {msg.utime} (negative)")


def _check_length(values, n: int, what: str, name: str, count: str) -> None:
    if len(values) != n:
        raise MessageRejected("declared size", f"{what} whose {name} has {len(values)} entries, not {count} {n}")


def validate_status(msg: lcmt_iiwa_status, num_joints: int) -> lcmt_iiwa_status:
    """``msg`` if it is a well-formed status of ``num_joints`` joints (every array that
    long, every value finite, utime not negative); else :class:`MessageRejected`."""
    what = "an iiwa status"
    if msg.num_joints != num_joints:
        raise MessageRejected("joint count", f"{what} with {msg.num_joints} joints (the arm has {num_joints})")
    for name in STATUS_ARRAYS:
        _check_length(getattr(msg, name), num_joints, what, name, "num_joints")
    _check_finite(msg, STATUS_ARRAYS, what)
    _check_utime(msg, what)
    return msg


def validate_command(msg: lcmt_iiwa_command, num_joints: int) -> lcmt_iiwa_command:
    """``msg`` if it is a well-formed position command of ``num_joints`` joints (0 or
    ``num_joints`` torques, every value finite, utime not negative); else
    :class:`MessageRejected`."""
    what = "an iiwa command"
    if msg.num_joints != num_joints:
        raise MessageRejected("joint count", f"{what} with {msg.num_joints} joints (the arm has {num_joints})")
    if msg.num_torques not in (0, num_joints):
        raise MessageRejected("joint count", f"{what} with {msg.num_torques} torques (0 or {num_joints} expected)")
    _check_length(msg.joint_position, msg.num_joints, what, "joint_position", "num_joints")
    _check_length(msg.joint_torque, msg.num_torques, what, "joint_torque", "num_torques")
    _check_finite(msg, ("joint_position", "joint_torque"), what)
    _check_utime(msg, what)
    return msg


def validate_truth(msg: lcmt_scope) -> np.ndarray:
    """The (n, 3) true poses (x, y, theta) of a truth message; :class:`MessageRejected` if
    its size is not that of its values, not triples, or a value is not finite."""
    what = "a truth message"
    if not 0 <= msg.size <= MAX_TRUTH_VALUES:
        raise MessageRejected("declared size", f"{what} declaring {msg.size} values (0 to {MAX_TRUTH_VALUES})")
    _check_length(msg.value, msg.size, what, "value", "size")
    if msg.size % 3:
        raise MessageRejected("format", f"{what} of {msg.size} values, not (x, y, theta) triples")
    _check_finite(msg, ("value",), what)
    _check_utime(msg, what)
    return np.asarray(msg.value, dtype=float).reshape(-1, 3)


def color_image(msg: lcmt_image_array) -> lcmt_image | None:
    """The first 8-bit RGB or RGBA image of the array (the one ``LcmImageArrayToImages``
    decodes as the colour image), or None."""
    for image in msg.images[: max(msg.num_images, 0)]:
        if image.pixel_format in _COLOR_FORMATS and image.channel_type == lcmt_image.CHANNEL_TYPE_UINT8:
            return image
    return None


def color_pixels(msg: lcmt_image_array, size: tuple[int, int] | None = None) -> np.ndarray:
    """The colour image of an image array as an (H, W, 3) uint8 RGB view of its pixels;
    :class:`MessageRejected` if there is none that decodes. ``size`` (width, height) is
    the size it must have; without one, at most :data:`MAX_UNCALIBRATED`."""
    if msg.num_images != len(msg.images) or msg.num_images < 1:
        raise MessageRejected(
            "declared size", f"an image array with {msg.num_images} images declared and {len(msg.images)} present"
        )
    image = color_image(msg)
    if image is None:
        kinds = [(i.pixel_format, i.channel_type) for i in msg.images]
        raise MessageRejected(
            "format", f"an image array with no 8-bit RGB or RGBA image (pixel format, channel type: {kinds})"
        )
    width, height = image.width, image.height
    if size is not None and (width, height) != tuple(size):
        raise MessageRejected(
            "image size", f"a {width}x{height} camera image; the calibration is for {size[0]}x{size[1]}"
        )
    most = MAX_UNCALIBRATED
    if size is None and not (0 < width <= most[0] and 0 < height <= most[1]):
        raise MessageRejected("image size", f"a {width}x{height} camera image (1x1 to {most[0]}x{most[1]} decode)")
    if image.size != len(image.data):
        raise MessageRejected(
            "declared size", f"a camera image declaring {image.size} bytes and holding {len(image.data)}"
        )
    channels = _COLOR_FORMATS[image.pixel_format]
    row = width * channels
    if not row <= image.row_stride <= row + ROW_PADDING:
        raise MessageRejected(
            "declared size",
            f"a camera image with rows of {image.row_stride} bytes "
            f"({width} pixels of {channels} bytes take {row}, padded by at most {ROW_PADDING})",
        )
    need = image.row_stride * height
    if image.compression_method not in _COMPRESSIONS:
        raise MessageRejected(
            "format", f"a camera image compressed with method {image.compression_method} (raw or zlib expected)"
        )
    if image.compression_method == lcmt_image.COMPRESSION_METHOD_ZLIB:
        pixels = inflate(bytes(image.data), need, f"a zlib {width}x{height} camera image")
    elif len(image.data) != need:
        few = "too few" if len(image.data) < need else "too many"
        raise MessageRejected(
            "declared size",
            f"a raw camera image of {len(image.data)} bytes, {few} for {width}x{height} pixels "
            f"in rows of {image.row_stride} bytes ({need})",
        )
    else:
        pixels = bytes(image.data)
    rows = np.frombuffer(pixels, np.uint8).reshape(height, image.row_stride)
    return rows[:, :row].reshape(height, width, channels)[..., :3]


def inflate(data: bytes, size: int, what: str = "a zlib stream") -> bytearray:
    """The ``size`` bytes ``data`` inflates to; :class:`MessageRejected` ("inflation") if it
    inflates to more or fewer, does not end there or is corrupt. Never inflates more than
    ``size`` bytes (a bomb stops there): the output goes into one buffer of ``size``, the
    input is fed a piece at a time."""
    inflater, out, filled = zlib.decompressobj(), bytearray(size), 0
    view, fed = memoryview(data), 0

    def next_input():
        nonlocal fed
        if inflater.unconsumed_tail:  # what the last call left for want of room
            return inflater.unconsumed_tail
        piece = view[fed : fed + _INFLATE_PIECE]
        fed += len(piece)
        return piece

    try:
        while filled < size and not inflater.eof:
            piece = next_input()
            got = inflater.decompress(piece, min(size - filled, _INFLATE_PIECE))
            if not got and not piece:
                break  # no input left
            out[filled : filled + len(got)] = got
            filled += len(got)
        # full: the rest of the stream may only be its end and checksum, not one more byte
        more = b""
        while filled == size and not inflater.eof and not more:
            piece = next_input()
            more = inflater.decompress(piece, 1)
            if not piece:
                break
    except zlib.error as err:
        raise MessageRejected("inflation", f"{what} of {len(data)} bytes that does not decompress ({err})") from None
    if more:
        raise MessageRejected("inflation", f"{what} of {len(data)} bytes that inflates to more than {size} bytes")
    if filled < size:
        raise MessageRejected("inflation", f"{what} of {len(data)} bytes that inflates to {filled} bytes, not {size}")
    left = len(inflater.unused_data) + len(data) - fed
    if not inflater.eof or left:
        raise MessageRejected(
            "inflation", f"{what} of {len(data)} bytes whose stream does not end after {size} bytes ({left} left over)"
        )
    return out


# -- from bytes ----------------------------------------------------------------------------


def _joints_of_length(n: int, size_of) -> int | None:
    """The joint count k <= :data:`MAX_JOINTS` for which ``size_of(k) == n``, if any."""
    step = size_of(1) - size_of(0)
    k, rest = divmod(n - size_of(0), step)
    return k if rest == 0 and 0 <= k <= MAX_JOINTS else None


def decode_status(data: bytes, num_joints: int = 7) -> lcmt_iiwa_status:
    """The ``lcmt_iiwa_status`` of ``num_joints`` joints that ``data`` encodes;
    :class:`MessageRejected` for anything else. The length is checked before a byte is
    read (it is exact for a joint count); then the fingerprint and declared joint count,
    then the decoded arrays (:func:`validate_status`)."""
    what = "an iiwa status"
    data = _as_bytes(data, what)
    n, exact = len(data), status_size(num_joints)
    if n != exact:
        k = _joints_of_length(n, status_size)
        if k is None and n > exact:
            raise MessageRejected("oversized", f"{what} of {n} bytes (a {num_joints}-joint status is {exact})")
        _check_fingerprint(data, lcmt_iiwa_status, what)
        declared = _declared_count(data, lcmt_iiwa_status)
        if k is None:
            raise MessageRejected("truncated", f"{what} of {n} bytes (a {num_joints}-joint status is {exact})")
        if declared != k:
            raise MessageRejected(
                "declared size", f"{what} declaring {declared} joints in {n} bytes, the length of a {k}-joint status"
            )
        raise MessageRejected(
            "joint count", f"{what} of {n} bytes, a {k}-joint status (the arm has {num_joints}; its status is {exact})"
        )
    _check_fingerprint(data, lcmt_iiwa_status, what)
    declared = _declared_count(data, lcmt_iiwa_status)
    if declared != num_joints:
        raise MessageRejected(
            "declared size",
            f"{what} declaring {declared} joints in {n} bytes, the length of a {num_joints}-joint status",
        )
    return validate_status(_decode(data, lcmt_iiwa_status, what), num_joints)


def decode_command(data: bytes, num_joints: int = 7) -> lcmt_iiwa_command:
    """The position ``lcmt_iiwa_command`` of ``num_joints`` joints (and 0 or ``num_joints``
    torques) that ``data`` encodes; :class:`MessageRejected` for anything else. Its length
    is bounded by that of a command with every torque before a byte is read."""
    what = "an iiwa command"
    data = _as_bytes(data, what)
    n, least, most = len(data), _command_size(num_joints, 0), _command_size(num_joints, num_joints)
    if n > most:
        raise MessageRejected("oversized", f"{what} of {n} bytes (a {num_joints}-joint command is at most {most})")
    _check_fingerprint(data, lcmt_iiwa_command, what)
    declared = _declared_count(data, lcmt_iiwa_command)
    if declared is not None and declared != num_joints:
        fits = 0 <= declared <= MAX_JOINTS and n in (_command_size(declared, 0), _command_size(declared, declared))
        kind, why = ("joint count", "") if fits else ("declared size", f" in {n} bytes")
        raise MessageRejected(kind, f"{what} with {declared} joints{why} (the arm has {num_joints})")
    if n < least:
        raise MessageRejected("truncated", f"{what} of {n} bytes (a {num_joints}-joint command is at least {least})")
    torques = struct.unpack_from(">i", data, least - 4)[0]
    if torques not in (0, num_joints):
        raise MessageRejected("joint count", f"{what} with {torques} torques (0 or {num_joints} expected)")
    want = _command_size(num_joints, torques)
    if n != want:
        raise MessageRejected(
            "truncated" if n < want else "declared size",
            f"{what} of {n} bytes declaring {num_joints} joints and {torques} torques ({want} bytes)",
        )
    return validate_command(_decode(data, lcmt_iiwa_command, what), num_joints)


def truth_from_bytes(data: bytes) -> np.ndarray:
    """The (n, 3) true poses of the ``lcmt_scope`` truth message ``data`` encodes (at most
    :data:`MAX_TRUTH_VALUES` values); :class:`MessageRejected` for anything else."""
    what = "a truth message"
    data = _as_bytes(data, what)
    n, most = len(data), _scope_size(MAX_TRUTH_VALUES)
    if n > most:
        raise MessageRejected("oversized", f"{what} of {n} bytes (at most {MAX_TRUTH_VALUES} values, {most} bytes)")
    _check_fingerprint(data, lcmt_scope, what)
    declared = _declared_count(data, lcmt_scope)
    if declared is None:
        raise MessageRejected("truncated", f"{what} of {n} bytes (at least {_scope_size(0)})")
    if not 0 <= declared <= MAX_TRUTH_VALUES:
        raise MessageRejected("declared size", f"{what} declaring {declared} values (0 to {MAX_TRUTH_VALUES})")
    want = _scope_size(declared)
    if n != want:
        raise MessageRejected(
            "truncated" if n < want else "declared size", f"{what} of {n} bytes declaring {declared} values ({want})"
        )
    return validate_truth(_decode(data, lcmt_scope, what))


def _decode_image(data: bytes, size: tuple[int, int] | None) -> np.ndarray:
    what = "an image-array message"
    data = _as_bytes(data, what)
    width, height = size or MAX_UNCALIBRATED
    limit = image_message_limit(width, height)
    if len(data) > limit:
        raise MessageRejected(
            "oversized", f"{what} of {len(data)} bytes (that of a {width}x{height} colour image is at most {limit})"
        )
    return color_pixels(_decode(data, lcmt_image_array, what), size).copy()


def decode_image(data: bytes, width: int, height: int) -> np.ndarray:
    """The (H, W, 3) uint8 RGB colour image of the ``lcmt_image_array`` that ``data``
    encodes, which must be ``width`` x ``height`` (the calibrated size);
    :class:`MessageRejected` for anything else. The length is bounded by
    :func:`image_message_limit` before decoding, and zlib data inflates to at most the
    image's bytes (:func:`inflate`)."""
    return _decode_image(data, (width, height))


def decode_any_image(data: bytes) -> np.ndarray:
    """:func:`decode_image` for a colour image of any size up to :data:`MAX_UNCALIBRATED`
    (before there is a calibration)."""
    return _decode_image(data, None)


# -- the log -----------------------------------------------------------------------------


class RejectionLog:
    """Counts of rejected messages per channel label and :data:`KINDS` kind, and the latest
    reason per channel; safe to use from several threads. Each rejection of a kind on a
    channel is logged as a warning the first time and then every ``every``-th time, so a
    flood of bad messages cannot drown the log."""

    def __init__(self, every: int = 100):
        self.every = every
        self._lock = threading.Lock()
        self._counts: dict[str, Counter] = {}
        self._last: dict[str, str] = {}

    def reject(self, channel: str, err: MessageRejected) -> None:
        """Count ``err`` against ``channel`` (and log it if it is the first or an ``every``-th)."""
        with self._lock:
            counts = self._counts.setdefault(channel, Counter())
            counts[err.kind] += 1
            n = counts[err.kind]
            self._last[channel] = str(err)
        if n % self.every == 1 or self.every == 1:
            log.warning("rejected a message on %s (%s, %d so far): %s", channel, err.kind, n, err)

    def add(self, counts: dict[str, dict[str, int]]) -> None:
        """Add the counts of another log's :meth:`as_dict` (another process's) to these."""
        with self._lock:
            for channel, kinds in counts.items():
                self._counts.setdefault(channel, Counter()).update(kinds)

    def count(self, channel: str | None = None) -> int:
        """The rejections on ``channel``, or on every channel."""
        with self._lock:
            chosen = self._counts.values() if channel is None else [self._counts.get(channel, Counter())]
            return sum(sum(c.values()) for c in chosen)

    def as_dict(self) -> dict[str, dict[str, int]]:
        """``{channel: {kind: count}}``, ready for JSON."""
        with self._lock:
            return {channel: dict(counts) for channel, counts in self._counts.items()}

    def last(self, channel: str) -> str:
        """Why the latest message on ``channel`` was rejected ('' while none was)."""
        with self._lock:
            return self._last.get(channel, "")
