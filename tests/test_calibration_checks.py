"""The gates a calibration passes (pile_drake.vision.calibration_checks): a turned marker, a
turned sheet and wrong marker sizes are refused with their cause; a turned sheet can be
corrected instead; the reprojection limit scales with the image."""

import pytest
from phone_photos import board_error_mm, empty

from pile_drake.vision.calibration import calibrate
from pile_drake.vision.calibration_checks import CalibrationError, default_rms_limit
from pile_drake.vision.marker_layout import MarkerLayout


def test_the_rms_limit_scales_with_the_image():
    assert default_rms_limit(640, 480) == 1.0
    assert default_rms_limit(4032, 3024) == pytest.approx(5.04)


def test_a_marker_glued_back_turned_is_named():
    board = empty("turned marker")
    with pytest.raises(CalibrationError, match="marker 2 is turned a quarter turn") as err:
        calibrate(board.rgb, marker_height=board.marker_plane_height)
    assert set(err.value.found) == {0, 1, 2, 3}  # for the overlay of what was found


@pytest.mark.parametrize(
    "name, how, edge", [("sheet 90", "a quarter turn", "right"), ("sheet 180", "half a turn", "top")]
)
def test_a_turned_sheet_is_refused_with_where_its_arrow_points(name, how, edge):
    board = empty(name)
    with pytest.raises(CalibrationError, match=f"turned {how}: its ROBOT SIDE arrow points to the image's {edge} edge"):
        calibrate(board.rgb, marker_height=board.marker_plane_height)


def test_a_turned_sheet_can_be_corrected_to_the_robots_side():
    board = empty("sheet 180")
    cal = calibrate(board.rgb, marker_height=board.marker_plane_height, turned_sheet="correct")
    assert cal.sheet_turn == 2 and board_error_mm(cal, board)[1] < 2.0
    # and a camera that sees the robot at the top takes the sheet as it lies
    seen_from_far = calibrate(board.rgb, marker_height=board.marker_plane_height, robot_side="top")
    assert seen_from_far.sheet_turn == 0
    assert calibrate(board.rgb, marker_height=board.marker_plane_height, robot_side="any").sheet_turn == 0


def test_wrong_marker_sizes_are_measured_and_named():
    board = empty("pale")
    with pytest.raises(CalibrationError, match=r"fit as \d+ mm wide .* not 50 mm: measure the printed black square"):
        calibrate(board.rgb, MarkerLayout(marker_side=0.05), marker_height=board.marker_plane_height)


def test_bad_options_are_one_line_errors():
    board = empty("pale")
    with pytest.raises(ValueError, match="robot_side must be one of"):
        calibrate(board.rgb, robot_side="front")
    with pytest.raises(ValueError, match="turned_sheet must be"):
        calibrate(board.rgb, turned_sheet="ignore")
