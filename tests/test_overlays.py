"""What the perception saw, drawn on the photo (pile_drake.vision.overlays): pens scale
with the image; a failed calibration still shows the markers found."""

import numpy as np
from phone_photos import empty, photo

from pile_drake.vision.calibration import calibrate
from pile_drake.vision.marker_detection import find_markers
from pile_drake.vision.overlays import board_outline, calibration_overlay, pen
from pile_drake.vision.pile_perception import PhotoPerception


def test_pens_scale_with_the_image():
    small, big = pen(np.zeros((480, 640, 3))), pen(np.zeros((3024, 4032, 3)))
    assert big.thickness >= 5 * small.thickness and big.font_scale > 5 * small.font_scale


def test_a_failed_calibration_still_draws_the_markers_found():
    rgb = photo("moved hidden").rgb
    found = find_markers(rgb)
    drawn = calibration_overlay(rgb, None, found, lines=["calibration refused"])
    assert drawn.shape == rgb.shape and (drawn != rgb).any()
    corner = np.round(found[3][0]).astype(int)
    assert (drawn[corner[1], corner[0]] != rgb[corner[1], corner[0]]).any()


def test_the_footprint_and_the_board_are_drawn_where_the_calibration_puts_them():
    board = empty("pale")
    cal = calibrate(board.rgb, marker_height=board.marker_plane_height)
    seen = PhotoPerception(cal).perceive(photo("pale").rgb)
    drawn = calibration_overlay(photo("pale").rgb, perceived=seen).astype(int)
    outline = np.round(board_outline(cal)).astype(int)
    u, v = outline[::7].T
    assert (np.abs(drawn[v, u] - photo("pale").rgb[v, u]).sum(axis=1) > 30).mean() > 0.8
    changed = np.abs(drawn - photo("pale").rgb.astype(int)).sum(axis=2) > 60
    assert 0.01 < changed.mean() < 0.2  # the carrots and lines, not the whole photo
