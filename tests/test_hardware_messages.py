"""The checks on incoming LCM messages, decoding them from hostile bytes, and decoding
camera images."""

import logging
import struct
import threading
import tracemalloc
import zlib

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image, lcmt_image_array, lcmt_scope
from pydrake.systems.sensors import ImageRgba8U, ImageToLcmImageArrayT, PixelType

from pile_drake.hardware.message_decoding import (
    MessageRejected,
    RejectionLog,
    decode_command,
    decode_image,
    decode_status,
    image_message_limit,
    status_size,
    truth_from_bytes,
)
from pile_drake.hardware.messages import (
    check_command,
    check_image_array,
    check_status,
    decode_color_image,
    image_fingerprint,
    truth_poses,
)


def status(n=7, q=0.1, utime=5000):
    """An iiwa status of ``n`` joints, every array ``q`` (the other tests use it too)."""
    msg = lcmt_iiwa_status()
    msg.utime, msg.num_joints = utime, n
    for name in (
        "joint_position_measured",
        "joint_position_commanded",
        "joint_velocity_estimated",
        "joint_torque_measured",
        "joint_torque_commanded",
        "joint_torque_external",
        "joint_position_ipo",
    ):
        setattr(msg, name, [q] * n)
    return msg


def image_array(width=64, height=48, compress=True, seed=0):
    rgba = np.random.default_rng(seed).integers(0, 255, (height, width, 4), dtype=np.uint8)
    to_lcm = ImageToLcmImageArrayT(do_compress=compress)
    port = to_lcm.DeclareImageInputPort[PixelType.kRgba8U]("color")
    context = to_lcm.CreateDefaultContext()
    image = ImageRgba8U(width, height)
    image.mutable_data[:] = rgba
    port.FixValue(context, image)
    # the C++ message, carried over to the Python type as it goes over the wire
    from pydrake.systems.lcm import _Serializer_

    data = _Serializer_[lcmt_image_array]().Serialize(to_lcm.get_output_port().EvalAbstract(context))
    return lcmt_image_array.decode(data), rgba[..., :3]


def test_a_status_of_seven_finite_joints_passes_and_others_say_what_is_wrong():
    assert check_status(status(), 7) is None
    assert "3 joints" in check_status(status(3), 7)
    bad = status()
    bad.joint_velocity_estimated = [0.0] * 6
    assert "joint_velocity_estimated" in check_status(bad, 7)
    assert "non-finite" in check_status(status(q=float("nan")), 7)


def test_a_command_needs_seven_positions_and_zero_or_seven_torques():
    msg = lcmt_iiwa_command()
    msg.num_joints, msg.joint_position = 7, [0.0] * 7
    assert check_command(msg, 7) is None
    msg.num_joints, msg.joint_position = 3, [0.0] * 3
    assert "3 joints" in check_command(msg, 7)


@pytest.mark.parametrize("compress", [False, True])
def test_a_drake_camera_image_decodes_to_its_pixels(compress):
    msg, rgb = image_array(compress=compress)
    assert check_image_array(msg, 64, 48) is None
    np.testing.assert_array_equal(decode_color_image(msg), rgb)


def test_image_arrays_of_the_wrong_size_type_or_data_are_refused():
    msg, _ = image_array()
    assert "64x48" in check_image_array(msg, 640, 480)
    msg.images[0].pixel_format = lcmt_image.PIXEL_FORMAT_DEPTH
    assert "no 8-bit RGB" in check_image_array(msg, 64, 48)
    msg, _ = image_array()
    msg.images[0].data = b"not zlib" + bytes(msg.images[0].data[8:])
    assert "does not decompress" in check_image_array(msg, 64, 48)
    raw, _ = image_array(compress=False)
    raw.images[0].data = bytes(raw.images[0].data[:100])
    raw.images[0].size = 100
    assert "too few" in check_image_array(raw, 64, 48)
    empty = lcmt_image_array()
    assert "0 images" in check_image_array(empty, 64, 48)


def test_two_different_frames_have_different_fingerprints_and_a_copy_the_same():
    a, _ = image_array(seed=0)
    b, _ = image_array(seed=1)
    assert image_fingerprint(a) != image_fingerprint(b)
    assert image_fingerprint(a) == image_fingerprint(lcmt_image_array.decode(a.encode()))


# -- decoding raw bytes ------------------------------------------------------------------


def rejected(decode, data, *args) -> MessageRejected:
    with pytest.raises(MessageRejected) as info:
        decode(data, *args)
    return info.value


def status_bytes(declared: int, arrays: int, utime: int = 0, q: float = 0.0) -> bytes:
    """A status encoded by hand: ``declared`` joints in its header, ``arrays`` values in each array."""
    head = lcmt_iiwa_status._get_packed_fingerprint() + struct.pack(">qi", utime, declared)
    return head + struct.pack(f">{7 * arrays}d", *[q] * (7 * arrays))


def test_a_good_status_decodes_to_its_values():
    assert status_size(7) == len(status().encode()) == 8 + 12 + 7 * 7 * 8  # seven arrays, joint_position_ipo too
    msg = decode_status(status(q=0.25, utime=123).encode())
    assert (msg.utime, msg.num_joints) == (123, 7)
    assert list(msg.joint_position_measured) == [0.25] * 7 and list(msg.joint_position_ipo) == [0.25] * 7
    assert decode_status(status(6).encode(), 6).num_joints == 6


@pytest.mark.parametrize("length", [0, 5, 8, 19, 21, 100, 411])
def test_a_cut_status_is_truncated_and_says_how_long_it_should_be(length):
    err = rejected(decode_status, status().encode()[:length])
    assert err.kind == "truncated" and str(err) == f"an iiwa status of {length} bytes (a 7-joint status is 412)"


def test_random_bytes_of_a_status_length_are_garbage():
    err = rejected(decode_status, np.random.default_rng(0).bytes(412))
    assert err.kind == "garbage" and "412 bytes" in str(err) and "fingerprint" in str(err)
    err = rejected(decode_command, status(1).encode())  # a (short) status on the command channel
    assert err.kind == "garbage" and lcmt_iiwa_command._get_packed_fingerprint().hex() in str(err)


def test_a_status_of_another_arm_is_a_joint_count():
    err = rejected(decode_status, status(6).encode())
    assert err.kind == "joint count"
    assert str(err) == "an iiwa status of 356 bytes, a 6-joint status (the arm has 7; its status is 412)"
    assert rejected(decode_status, status(8).encode()).kind == "joint count"


def test_a_status_whose_joint_count_disagrees_with_its_arrays_is_a_declared_size():
    six = status_bytes(declared=7, arrays=6)  # 7 joints said, 6 sent
    assert len(six) == status_size(6)
    err = rejected(decode_status, six)
    assert err.kind == "declared size" and "declaring 7 joints in 356 bytes" in str(err)
    err = rejected(decode_status, status_bytes(declared=6, arrays=7))  # the length of a 7-joint status
    assert err.kind == "declared size" and "declaring 6 joints in 412 bytes" in str(err)
    # the same mismatch in a decoded message (which the gate's check sees)
    msg = status()
    msg.joint_position_ipo = [0.0] * 6
    assert check_status(msg, 7) == "an iiwa status whose joint_position_ipo has 6 entries, not num_joints 7"


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_measured_position_is_rejected_naming_the_field(bad):
    msg = status()
    msg.joint_position_measured = [0.0, 0.0, bad, 0.0, 0.0, 0.0, 0.0]
    err = rejected(decode_status, msg.encode())
    assert err.kind == "non-finite"
    assert str(err) == f"an iiwa status with a non-finite joint_position_measured[2] = {bad} (1 of 7 entries)"


def test_a_status_from_before_time_began_is_a_format_error():
    err = rejected(decode_status, status(utime=-5).encode())
    assert err.kind == "format" and "utime -5" in str(err)


def test_a_ten_megabyte_blob_is_rejected_unread(monkeypatch):
    def must_not_decode(data):
        raise AssertionError("decoded a blob its length rules out")

    for lcm_type in (lcmt_iiwa_status, lcmt_iiwa_command, lcmt_image_array, lcmt_scope):
        monkeypatch.setattr(lcm_type, "decode", staticmethod(must_not_decode))
    blob = status().encode() + bytes(10_000_000)
    for decode, args, limit in [
        (decode_status, (), "a 7-joint status is 412"),
        (decode_command, (), "at most 136"),
        (decode_image, (640, 480), f"at most {image_message_limit(640, 480)}"),
        (truth_from_bytes, (), "at most 30000 values"),
    ]:
        err = rejected(decode, blob, *args)
        assert err.kind == "oversized" and "10000412 bytes" in str(err) and limit in str(err), err


def command(n=7, torques=0, q=0.1, utime=1000):
    msg = lcmt_iiwa_command()
    msg.utime, msg.num_joints, msg.joint_position = utime, n, [q] * n
    msg.num_torques, msg.joint_torque = torques, [0.5] * torques
    return msg


def test_a_command_decodes_with_no_torques_or_all_and_is_rejected_otherwise():
    msg = decode_command(command(q=0.3).encode())
    assert list(msg.joint_position) == [0.3] * 7 and msg.num_torques == 0
    assert list(decode_command(command(torques=7).encode()).joint_torque) == [0.5] * 7
    err = rejected(decode_command, command(3).encode())
    assert (err.kind, str(err)) == ("joint count", "an iiwa command with 3 joints (the arm has 7)")
    err = rejected(decode_command, command(torques=3).encode())
    assert (err.kind, str(err)) == ("joint count", "an iiwa command with 3 torques (0 or 7 expected)")
    err = rejected(decode_command, command(torques=7).encode()[:-1])
    assert err.kind == "truncated" and "135 bytes declaring 7 joints and 7 torques (136 bytes)" in str(err)
    err = rejected(decode_command, command().encode()[:50])
    assert err.kind == "truncated" and "at least 80" in str(err)
    err = rejected(decode_command, command().encode() + bytes(8))
    assert err.kind == "declared size" and "88 bytes declaring 7 joints and 0 torques (80 bytes)" in str(err)
    err = rejected(decode_command, command(torques=7).encode() + bytes(1))
    assert err.kind == "oversized" and "137 bytes" in str(err)
    nan = command(torques=7)
    nan.joint_torque = [0.0] * 6 + [float("nan")]
    err = rejected(decode_command, nan.encode())
    assert err.kind == "non-finite" and "joint_torque[6] = nan" in str(err)


def image_bytes(width=64, height=48, compress=True, seed=0):
    msg, rgb = image_array(width, height, compress, seed)
    return msg.encode(), rgb


@pytest.mark.parametrize("compress", [False, True])
def test_a_good_image_decodes_from_its_bytes(compress):
    data, rgb = image_bytes(compress=compress)
    got = decode_image(data, 64, 48)
    assert got.shape == (48, 64, 3) and got.dtype == np.uint8
    np.testing.assert_array_equal(got, rgb)


def test_an_image_of_another_size_is_an_image_size():
    data, _ = image_bytes(32, 24)
    err = rejected(decode_image, data, 64, 48)
    assert (err.kind, str(err)) == ("image size", "a 32x24 camera image; the calibration is for 64x48")


def edited(message: bytes, **fields) -> bytes:
    """The image array ``message`` with its first image's ``fields`` replaced."""
    msg = lcmt_image_array.decode(message)
    for name, value in fields.items():
        setattr(msg.images[0], name, value)
    return msg.encode()


def test_an_image_whose_declared_size_or_stride_differs_from_its_data_is_rejected():
    data, _ = image_bytes(compress=False)
    image = lcmt_image_array.decode(data).images[0]
    assert image.row_stride == 64 * 4 and image.size == 64 * 48 * 4
    # the size field of the bytes, edited: one less leaves a byte over, one more runs out
    at = data.index(struct.pack(">i", image.size) + image.data[:16])
    err = rejected(decode_image, data[:at] + struct.pack(">i", image.size - 1) + data[at + 4 :], 64, 48)
    assert err.kind == "declared size" and f"of {len(data)} bytes that ends after {len(data) - 1}" in str(err)
    err = rejected(decode_image, data[:at] + struct.pack(">i", image.size + 1) + data[at + 4 :], 64, 48)
    assert err.kind == "truncated" and "ends inside a field" in str(err)
    msg = lcmt_image_array.decode(data)  # a decoded message can say anything
    msg.images[0].size = 12287
    assert check_image_array(msg, 64, 48) == "a camera image declaring 12287 bytes and holding 12288"
    err = rejected(decode_image, edited(data, data=image.data[:100], size=100), 64, 48)
    assert err.kind == "declared size"
    assert str(err) == "a raw camera image of 100 bytes, too few for 64x48 pixels in rows of 256 bytes (12288)"
    err = rejected(decode_image, edited(data, row_stride=256 + 65), 64, 48)
    assert err.kind == "declared size" and "rows of 321 bytes (64 pixels of 4 bytes take 256" in str(err)
    empty = lcmt_image_array()
    empty.num_images = 0
    err = rejected(decode_image, empty.encode(), 64, 48)
    assert err.kind == "declared size" and "0 images declared" in str(err)


def test_an_image_of_another_format_or_compression_is_a_format_error():
    data, _ = image_bytes()
    err = rejected(decode_image, edited(data, pixel_format=lcmt_image.PIXEL_FORMAT_DEPTH), 64, 48)
    assert err.kind == "format" and "no 8-bit RGB or RGBA image" in str(err)
    err = rejected(decode_image, edited(data, compression_method=lcmt_image.COMPRESSION_METHOD_JPEG), 64, 48)
    assert err.kind == "format" and f"method {lcmt_image.COMPRESSION_METHOD_JPEG}" in str(err)


def test_zlib_data_that_does_not_inflate_to_the_image_is_an_inflation():
    data, _ = image_bytes()
    pixels = bytes(lcmt_image_array.decode(data).images[0].data)
    need = 64 * 48 * 4
    cases = {
        "does not decompress": b"not zlib" + pixels[8:],
        f"inflates to {need - 4} bytes, not {need}": zlib.compress(bytes(need - 4)),
        f"inflates to more than {need} bytes": zlib.compress(bytes(need + 1)),
        "does not end after": zlib.compress(bytes(need))[:-4],  # no checksum
        "(3 left over)": zlib.compress(bytes(need)) + b"abc",
    }
    for why, stream in cases.items():
        err = rejected(decode_image, edited(data, data=stream, size=len(stream)), 64, 48)
        assert err.kind == "inflation" and why in str(err), err
    assert (
        decode_image(edited(data, data=zlib.compress(bytes(need)), size=len(zlib.compress(bytes(need)))), 64, 48).sum()
        == 0
    )


def bomb_image_array(width=640, height=480, inflated=256 << 20) -> bytes:
    """An RGBA image array whose zlib data inflates to ``inflated`` zero bytes, compressed a
    MiB at a time (the test never holds them all)."""
    deflate, chunk, parts = zlib.compressobj(9, strategy=zlib.Z_RLE), bytes(1 << 20), []  # RLE: 2.5x faster
    for _ in range(inflated // len(chunk)):
        parts.append(deflate.compress(chunk))
    parts.append(deflate.flush())
    image = lcmt_image()
    image.width, image.height, image.row_stride = width, height, 4 * width
    image.data = b"".join(parts)
    image.size = len(image.data)
    image.pixel_format, image.channel_type = lcmt_image.PIXEL_FORMAT_RGBA, lcmt_image.CHANNEL_TYPE_UINT8
    image.compression_method = lcmt_image.COMPRESSION_METHOD_ZLIB
    msg = lcmt_image_array()
    msg.num_images, msg.images = 1, [image]
    return msg.encode()


def test_a_zlib_bomb_is_rejected_without_inflating_more_than_one_image():
    data = bomb_image_array()
    assert len(data) < 300_000  # 256 MiB in, ~256 KB out
    frame = 640 * 480 * 4
    tracemalloc.start()
    try:
        err = rejected(decode_image, data, 640, 480)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert err.kind == "inflation" and f"inflates to more than {frame} bytes" in str(err)
    assert peak < 3 * frame, f"decoding the bomb took {peak} bytes at its peak"
    assert "inflates to more" in check_image_array(lcmt_image_array.decode(data), 640, 480)


@pytest.mark.parametrize("length", [0, 7, 30, 500])
def test_cut_or_random_image_arrays_are_truncated_or_garbage(length):
    data, _ = image_bytes(compress=False)
    err = rejected(decode_image, data[:length], 64, 48)
    assert err.kind == "truncated" and f"of {length} bytes" in str(err), err
    err = rejected(decode_image, np.random.default_rng(length).bytes(length + 8), 64, 48)
    assert err.kind == "garbage" and "fingerprint" in str(err)


def test_decode_color_image_refuses_a_huge_uncalibrated_image():
    msg, _ = image_array()
    msg.images[0].width = 5000
    with pytest.raises(ValueError, match="a 5000x48 camera image"):
        decode_color_image(msg)


def truth(values, utime=10):
    msg = lcmt_scope()
    msg.utime, msg.value, msg.size = utime, list(values), len(values)
    return msg.encode()


def test_truth_messages_decode_to_poses_and_bad_ones_are_rejected():
    np.testing.assert_array_equal(truth_from_bytes(truth([1, 2, 3, 4, 5, 6])), [[1, 2, 3], [4, 5, 6]])
    assert truth_from_bytes(truth([])).shape == (0, 3)
    err = rejected(truth_from_bytes, truth([1, 2, 3, 4]))
    assert (err.kind, str(err)) == ("format", "a truth message of 4 values, not (x, y, theta) triples")
    err = rejected(truth_from_bytes, truth([1, 2, float("nan")]))
    assert err.kind == "non-finite" and "value[2] = nan" in str(err)
    assert rejected(truth_from_bytes, truth([1, 2, 3])[:-1]).kind == "truncated"
    assert rejected(truth_from_bytes, status().encode()).kind == "garbage"
    err = rejected(truth_from_bytes, lcmt_scope._get_packed_fingerprint() + struct.pack(">qi", 0, -3))
    assert err.kind == "declared size" and "-3 values" in str(err)
    assert truth_poses(lcmt_scope.decode(truth([1, 2]))) is None


# -- the rejection log -------------------------------------------------------------------


def test_the_rejection_log_counts_by_kind_and_logs_the_first_and_every_hundredth(caplog):
    rejections = RejectionLog()
    with caplog.at_level(logging.WARNING, logger="pile_drake.hardware"):
        for i in range(250):
            rejections.reject("status", MessageRejected("garbage", f"bad {i}"))
        rejections.reject("status", MessageRejected("truncated", "short"))
        rejections.reject("camera", MessageRejected("inflation", "a bomb"))
    logged = [r.getMessage() for r in caplog.records]
    assert len(logged) == 5  # garbage 1, 101, 201; truncated 1; inflation 1
    assert "(garbage, 101 so far): bad 100" in logged[1] and "status" in logged[1]
    assert rejections.as_dict() == {"status": {"garbage": 250, "truncated": 1}, "camera": {"inflation": 1}}
    assert (rejections.count(), rejections.count("status"), rejections.count("truth")) == (252, 251, 0)
    assert (rejections.last("status"), rejections.last("camera"), rejections.last("truth")) == ("short", "a bomb", "")
    with pytest.raises(ValueError, match="no rejection kind"):
        MessageRejected("bad", "why")


def test_the_rejection_log_counts_every_rejection_of_two_threads():
    rejections = RejectionLog(every=10**9)  # counting, not logging, is under test
    err = MessageRejected("garbage", "x")

    def flood():
        for _ in range(10_000):
            rejections.reject("status", err)

    threads = [threading.Thread(target=flood) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert rejections.count("status") == 20_000 and rejections.as_dict() == {"status": {"garbage": 20_000}}


def test_the_lock_step_ignores_a_malformed_command_instead_of_raising_in_the_lcm_handler():
    from pile_drake.hardware.config import LcmChannels
    from pile_drake.hardware.lock_step import LockStep

    class Bus:
        def __init__(self):
            self.handlers = {}

        def Subscribe(self, channel, handler):  # noqa: N802 (DrakeLcm's name)
            self.handlers[channel] = handler

    bus, channels = Bus(), LcmChannels()
    step = LockStep(bus, channels)
    on_command = bus.handlers[channels.command]
    on_command(command().encode()[:20])  # the header only: struct.error in lcmt_iiwa_command.decode
    on_command(command(3, utime=9_000_000).encode())
    assert step.answered is None
    on_command(command(utime=2_000_000).encode())
    assert step.answered == 2.0


def test_another_logs_counts_add_to_these():
    mine, theirs = RejectionLog(), RejectionLog()
    mine.reject("camera", MessageRejected("oversized", "too big"))
    theirs.reject("status", MessageRejected("truncated", "cut"))
    theirs.reject("status", MessageRejected("truncated", "cut"))
    theirs.reject("camera", MessageRejected("oversized", "too big"))
    mine.add(theirs.as_dict())
    assert mine.as_dict() == {"camera": {"oversized": 2}, "status": {"truncated": 2}}
    assert mine.count() == 4


def test_the_lock_step_resends_the_robots_newest_status_never_a_late_copy_of_an_older_one():
    """Under load its own newest status came back through the bus late (or not at all):
    resending the older copy it held made the controller see time go back and stop the run
    (test_lcm_processes' flake). With a publisher of its own it publishes the status anew;
    without, it resends the newest copy, never replaced by a late older one."""
    from pile_drake.hardware.config import LcmChannels
    from pile_drake.hardware.lock_step import LockStep

    class Bus:
        def __init__(self):
            self.handlers, self.sent = {}, []

        def Subscribe(self, channel, handler):  # noqa: N802 (DrakeLcm's name)
            self.handlers[channel] = handler

        def Publish(self, channel, data):  # noqa: N802
            self.sent.append(decode_status(data).utime)

        def HandleSubscriptions(self, timeout_ms):  # noqa: N802 (nothing arrives but what the test hands in)
            pass

    republished = []
    bus, channels = Bus(), LcmChannels()
    step = LockStep(bus, channels, timeout=0.1, resend=0.01, republish=lambda: republished.append(1))
    on_status, on_command = bus.handlers[channels.status], bus.handlers[channels.command]
    on_status(status(utime=1_000_000).encode())  # t = 1.000 s came back
    on_command(command(utime=1_000_000).encode())  # answered: in step
    step.wait_for_answer(1.0)
    step.wait_for_answer(1.0055)  # the status of t = 1.005 s went out, its copy not back, no answer
    assert republished and bus.sent == []  # published anew, the older copy never resent
    plain = LockStep(Bus(), channels, timeout=0.05, resend=0.01)
    on_status = plain.lcm.handlers[channels.status]
    on_status(status(utime=1_005_000).encode())
    on_status(status(utime=1_000_000).encode())  # a late copy of the older one
    assert plain.last_status_time == 1.005
