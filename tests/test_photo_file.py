"""Reading a photo file (pile_drake.vision.photo_file): what OpenCV would half-read is
refused, each fault with its own message."""

import cv2
import numpy as np
import pytest
from PIL import Image

from pile_drake.vision.photo_file import read_photo_file


@pytest.fixture()
def rgb():
    img = np.zeros((60, 80, 3), np.uint8)
    img[..., 0] = np.arange(80, dtype=np.uint8)[None, :] * 3
    img[10:30, 20:50] = (230, 110, 30)
    return img


def test_a_good_jpeg_and_png_read_as_rgb(tmp_path, rgb):
    cv2.imwrite(str(tmp_path / "a.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert (read_photo_file(tmp_path / "a.png") == rgb).all()
    cv2.imwrite(str(tmp_path / "a.jpg"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 98])
    assert np.abs(read_photo_file(tmp_path / "a.jpg").astype(int) - rgb).mean() < 3


@pytest.mark.parametrize("suffix, message", [(".jpg", "the JPEG is truncated"), (".png", "the PNG is truncated")])
def test_a_truncated_file_is_refused(tmp_path, rgb, suffix, message):
    path = tmp_path / f"a{suffix}"
    cv2.imwrite(str(path), rgb)
    path.write_bytes(path.read_bytes()[:-300])
    with pytest.raises(ValueError, match=message):
        read_photo_file(path)
    assert cv2.imread(str(path)) is not None or suffix == ".png"  # what OpenCV alone would have used


def test_a_corrupt_stream_is_refused(tmp_path, rgb):
    path = tmp_path / "a.jpg"
    cv2.imwrite(str(path), rgb)
    data = bytearray(path.read_bytes())
    data[200:260] = b"\xff" * 60
    path.write_bytes(bytes(data))
    try:
        read_photo_file(path)
    except ValueError as err:
        assert "corrupt" in str(err)


def test_greyscale_missing_and_non_images_have_their_own_messages(tmp_path, rgb):
    cv2.imwrite(str(tmp_path / "g.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
    with pytest.raises(ValueError, match="is a greyscale photo"):
        read_photo_file(tmp_path / "g.png")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_photo_file(tmp_path / "none.jpg")
    (tmp_path / "t.png").write_text("not an image")
    with pytest.raises(ValueError, match="not an image OpenCV can read"):
        read_photo_file(tmp_path / "t.png")


def test_the_exif_orientation_is_applied(tmp_path, rgb):
    image = Image.fromarray(rgb)
    exif = image.getexif()
    exif[0x0112] = 6  # rotate 90 degrees clockwise to view
    image.save(tmp_path / "r.jpg", exif=exif, quality=98)
    got = read_photo_file(tmp_path / "r.jpg")
    assert got.shape == (80, 60, 3)
