"""The checks on incoming LCM messages, and decoding camera images."""

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image, lcmt_image_array
from pydrake.systems.sensors import ImageRgba8U, ImageToLcmImageArrayT, PixelType

from pile_drake.hardware.messages import (
    check_command,
    check_image_array,
    check_status,
    decode_color_image,
    image_fingerprint,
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
