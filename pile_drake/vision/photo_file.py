"""Reading a photo file, refusing the ones that would be planned on half-read (no Drake).

OpenCV decodes a truncated JPEG without an error: the missing rows come back grey, and
half the carrots vanish from the pile image. So the file's own structure is checked
first: a JPEG must end with its end-of-image marker, a PNG with its IEND chunk, and
Pillow's decoder must read every byte of it. Each fault has its own one-line message.
"""

from __future__ import annotations

import io
from pathlib import Path

import cv2
import numpy as np

_JPEG_START, _JPEG_END = b"\xff\xd8", b"\xff\xd9"
_PNG_START, _PNG_END = b"\x89PNG\r\n\x1a\n", b"IEND\xaeB`\x82"


def check_photo_bytes(data: bytes, what: str) -> None:
    """ValueError naming ``what`` when ``data`` is a truncated JPEG or PNG (by its end
    marker; the decoder catches the rest)."""
    if data.startswith(_JPEG_START) and not data.rstrip(b"\x00").endswith(_JPEG_END):
        raise ValueError(f"{what}: the JPEG is truncated (no end-of-image marker): copy the photo again")
    if data.startswith(_PNG_START) and not data.endswith(_PNG_END):
        raise ValueError(f"{what}: the PNG is truncated (no IEND chunk): copy the photo again")


def read_photo_file(path, what: str = "--image") -> np.ndarray:
    """An (H, W, 3) RGB uint8 photo; one-line errors naming ``what`` for a missing file,
    a truncated or corrupt one, one that is not an image, and a greyscale photo.
    Orientation follows the file's EXIF tag, as photo viewers show it. Decoded once, by
    Pillow (which, unlike OpenCV, fails on a damaged stream), else by OpenCV."""
    from PIL import Image, ImageOps, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {str(path)!r} does not exist")
    data = path.read_bytes()
    name = f"{what} {str(path)!r}"
    check_photo_bytes(data, name)
    try:
        with Image.open(io.BytesIO(data)) as image:
            image.load()
            if image.mode in ("1", "L", "LA", "I", "I;16", "F"):
                raise ValueError(f"{name} is a greyscale photo; carrots are found by their colour")
            if image.mode not in ("RGB", "RGBA", "P", "CMYK", "YCbCr"):
                raise ValueError(f"{name} has {image.mode} pixels; save the photo as an 8-bit colour PNG or JPEG")
            return np.asarray(ImageOps.exif_transpose(image).convert("RGB"))
    except UnidentifiedImageError:
        pass
    except (OSError, SyntaxError) as err:
        raise ValueError(f"{name}: the image file is corrupt ({' '.join(str(err).split())[:100]})") from None
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"{what}: {str(path)!r} is not an image OpenCV can read")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
