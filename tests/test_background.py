"""The empty board's colour (pile_drake.vision.background): measured from an empty-board
photo, refused when the photo shows carrots or is of another camera mode."""

import pytest
from phone_photos import empty, photo

from pile_drake.vision.background import with_background
from pile_drake.vision.calibration import BoardCalibration, calibrate


def test_the_background_is_stored_with_the_calibration():
    board = empty("dark")
    cal = with_background(calibrate(board.rgb, marker_height=board.marker_plane_height), board.rgb)
    back = BoardCalibration.from_dict(cal.to_dict())
    assert back.background["spread"] == cal.background["spread"] and len(back.background["chroma"]) == 32


def test_an_empty_board_photo_with_carrots_is_refused():
    board = empty("pale")
    cal = calibrate(board.rgb, marker_height=board.marker_plane_height)
    with pytest.raises(ValueError, match="looks like carrot in the empty-board photo"):
        with_background(cal, photo("pale").rgb)
    with pytest.raises(ValueError, match="recalibrate for this camera mode"):
        with_background(cal, board.rgb[:300])
