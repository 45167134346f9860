"""Every frame checked against its markers (pile_drake.vision.camera_following): a camera
that moved is followed, refused when too few markers show it, and the stored
calibration is the fallback when the markers are hidden."""

import pytest
from phone_photos import board_error_mm, empty, photo

from pile_drake.vision.calibration import calibrate
from pile_drake.vision.camera_following import follow_markers


@pytest.fixture(scope="module")
def stored():
    board = empty("moved")
    return calibrate(board.rgb, marker_height=board.marker_plane_height)


def test_a_camera_that_moved_is_followed_and_says_how_far(stored):
    moved = photo("moved")
    stale = board_error_mm(stored, moved)
    followed, check = follow_markers(stored, moved.rgb)
    assert check.followed and check.markers_found == (0, 1, 2, 3)
    assert stale[1] > 20.0 and check.moved_mm > 20.0  # 3 degrees of a phone: centimetres on the board
    assert board_error_mm(followed, moved)[1] < 2.0
    assert followed.camera_matrix is stored.camera_matrix or (followed.camera_matrix == stored.camera_matrix).all()


def test_the_same_camera_moved_nothing(stored):
    _, check = follow_markers(stored, empty("moved").rgb)
    assert check.followed and check.moved_mm < 0.5


def test_two_markers_measure_the_motion_but_are_not_followed():
    """Two markers on one side of the board would leave its far side a centimetre off."""
    board = empty("two hidden")
    cal = calibrate(board.rgb, marker_height=board.marker_plane_height)
    same, check = follow_markers(cal, photo("two hidden").rgb)
    assert same is cal and not check.followed and check.markers_found == (2, 3) and check.moved_mm < 1.0


def test_a_moved_camera_with_one_marker_in_view_is_refused(stored):
    with pytest.raises(ValueError, match="the camera moved: marker 3 is .* only 1 of the 4 markers is visible"):
        follow_markers(stored, photo("moved hidden").rgb)


def test_hidden_markers_fall_back_to_the_stored_calibration(stored):
    same, check = follow_markers(stored, photo("moved hidden").rgb, found={})
    assert same is stored and not check.followed and check.moved_mm is None
    assert "stored calibration is used" in check.summary()


def test_a_sheet_turned_since_calibration_is_refused():
    board = empty("pale")
    cal = calibrate(board.rgb, marker_height=board.marker_plane_height)
    with pytest.raises(ValueError, match="sheet was turned since the calibration"):
        follow_markers(cal, empty("sheet 90").rgb)
