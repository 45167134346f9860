"""Words and marks drawn on the printable sheets and on overlays, in pixels (no Drake).

OpenCV's Hershey font, sized by the box it must fit in, so that a sheet drawn at another
scale carries the same words at the same printed size."""

from __future__ import annotations

import cv2
import numpy as np

FONT = cv2.FONT_HERSHEY_SIMPLEX
# Below this cap height (px) words are unreadable blots: they are left out instead.
MIN_CAP_PX = 4.0


def text_scale(text: str, width: float, height: float) -> float:
    """The largest font scale at which ``text`` fits ``width`` x ``height`` pixels (its
    cap height plus its descenders), for :func:`put_text`."""
    (w, h), base = cv2.getTextSize(text, FONT, 1.0, 2)
    return max(0.0, min(width / w, height / (h + base)))


def cap_height(scale: float) -> float:
    """The cap height (px) of text at font ``scale``."""
    return cv2.getTextSize("H", FONT, 1.0, 2)[0][1] * scale


def put_text(image: np.ndarray, text: str, centre, scale: float, color, align: str = "centre") -> bool:
    """Write ``text`` at font ``scale`` with its cap-height middle at ``centre`` (pixels),
    centred on it or (``align="left"``) starting there; stroke width in proportion.
    Returns False, writing nothing, when it would be too small to read."""
    if cap_height(scale) < MIN_CAP_PX:
        return False
    thickness = max(1, int(round(2 * scale)))
    (w, h), _ = cv2.getTextSize(text, FONT, scale, thickness)
    x = centre[0] - (w / 2 if align == "centre" else 0)
    cv2.putText(image, text, (int(round(x)), int(round(centre[1] + h / 2))), FONT, scale, color, thickness, cv2.LINE_AA)
    return True


def put_text_in_box(image: np.ndarray, text: str, box, color, max_scale: float | None = None) -> float:
    """Write ``text`` centred in ``box`` = (left, top, right, bottom) pixels, as large as
    fits (at most ``max_scale``); returns the scale used (0 when nothing was written)."""
    left, top, right, bottom = box
    scale = text_scale(text, right - left, bottom - top)
    if max_scale is not None:
        scale = min(scale, max_scale)
    written = put_text(image, text, ((left + right) / 2, (top + bottom) / 2), scale, color)
    return scale if written else 0.0
