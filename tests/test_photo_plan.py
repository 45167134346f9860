"""One push decided from one photo (pile_drake.loops.photo_plan, pile-drake plan), on the
synthetic oblique photo of tests/test_markers.py."""

import json

import cv2
import numpy as np
import pytest
from test_markers import BOARD, LAYOUT, make_scene

from pile_drake.cli import main
from pile_drake.loops.photo_plan import overlay, plan_from_photo
from pile_drake.vision.calibration import calibrate


@pytest.fixture(scope="module")
def scene():
    return make_scene()


@pytest.fixture(scope="module")
def files(scene, tmp_path_factory):
    photo = scene[0]
    folder = tmp_path_factory.mktemp("plan")
    cv2.imwrite(str(folder / "photo.png"), cv2.cvtColor(photo, cv2.COLOR_RGB2BGR))
    assert main(["calibrate", "--image", str(folder / "photo.png"), "--out", str(folder / "cal.json")]) == 0
    return folder


def test_the_chosen_push_is_the_greedy_one_in_board_and_photo_coordinates(scene):
    photo, H_true, _, _ = scene
    cal = calibrate(photo, LAYOUT, BOARD, carrot_height=0.0)
    plan = plan_from_photo(photo, cal, "linear", "square")
    x, y, theta, length = plan.action
    assert abs(x) <= BOARD.half and abs(y) <= BOARD.half and length > 0
    assert plan.predicted_value < plan.value  # a push that brings carrots towards the square
    # the push rectangle in the photo is where the true camera sees it (within a pixel)
    p = np.column_stack([plan.rectangle_board, np.ones(4)]) @ H_true.T
    assert np.abs(p[:, :2] / p[:, 2:3] - plan.rectangle_pixels).max() < 1.0
    drawn = overlay(photo, plan, "square")
    assert drawn.shape == photo.shape and (drawn != photo).any()


def test_plan_writes_the_push_and_the_overlay(files, capsys):
    out, picture = files / "plan.json", files / "plan.png"
    assert (
        main(
            [
                "plan",
                "--image",
                str(files / "photo.png"),
                "--calibration",
                str(files / "cal.json"),
                "--json",
                str(out),
                "--overlay",
                str(picture),
            ]
        )
        == 0
    )
    r = json.loads(out.read_text())
    assert r["model"] == "linear" and set(r["action"]) == {"x", "y", "theta", "l"}
    assert r["predicted_V"] < r["V"] and np.array(r["pile_image"]).shape == (32, 32)
    assert cv2.imread(str(picture)).shape == (600, 800, 3)
    assert "push from" in capsys.readouterr().out


@pytest.mark.parametrize(
    "change, message",
    [
        ("text_as_png", "is not an image OpenCV can read"),
        ("other_size", "the photo is 400x300 pixels but the calibration was measured in a 800x600 photo"),
        ("not_a_calibration", "is not a pile_drake.board_calibration|not a board calibration"),
        ("oracle", "invalid choice: 'oracle'"),
        ("no_carrots", "no carrot is seen in the photo"),
        ("greyscale", "is a greyscale photo"),
        ("truncated_jpeg", "the JPEG is truncated"),
    ],
)
def test_bad_inputs_are_one_line_errors(files, capsys, change, message):
    import re

    image, calibration, extra = files / "photo.png", files / "cal.json", []
    if change == "text_as_png":
        image = files / "text.png"
        image.write_text("not an image\n")
    elif change == "other_size":
        image = files / "small.png"
        cv2.imwrite(str(image), cv2.resize(cv2.imread(str(files / "photo.png")), (400, 300)))
    elif change == "not_a_calibration":
        calibration = files / "other.json"
        calibration.write_text(json.dumps({"format": "something else"}))
    elif change == "oracle":
        extra = ["--model", "oracle"]
    elif change == "no_carrots":
        photo = cv2.imread(str(files / "photo.png"))
        hsv = cv2.cvtColor(photo, cv2.COLOR_BGR2HSV)
        hsv[..., 0] = 110  # every colour turned blue: nothing is orange
        image = files / "blue.png"
        cv2.imwrite(str(image), cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR))
    elif change == "greyscale":
        image = files / "grey.png"
        cv2.imwrite(str(image), cv2.imread(str(files / "photo.png"), cv2.IMREAD_GRAYSCALE))
    elif change == "truncated_jpeg":
        ok, data = cv2.imencode(".jpg", cv2.imread(str(files / "photo.png")))
        image = files / "cut.jpg"
        image.write_bytes(data.tobytes()[: len(data) // 2])
    try:
        code = main(["plan", "--image", str(image), "--calibration", str(calibration), *extra])
    except SystemExit as stop:
        code = stop.code
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("pile-drake")]
    assert code == 2 and len(err) == 1 and re.search(message, err[0]), err


def test_the_calibration_overlay_tints_what_was_counted_as_carrot(files):
    photo = str(files / "photo.png")
    check = files / "check.png"
    assert (
        main(
            ["calibrate", "--image", photo, "--out", str(files / "cal_check.json"), "--overlay", str(check)]
            + ["--carrot-height", "0"]
        )
        == 0
    )
    from pile_drake.vision.photo import carrot_mask

    original = cv2.cvtColor(cv2.imread(photo), cv2.COLOR_BGR2RGB).astype(int)
    drawn = cv2.cvtColor(cv2.imread(str(check)), cv2.COLOR_BGR2RGB).astype(int)
    seen = carrot_mask(original.astype(np.uint8)) > 0  # the scene's flat carrots
    magenta = (drawn[..., 2] - original[..., 2] > 40) & (drawn[..., 1] <= original[..., 1])
    far = cv2.dilate(seen.astype(np.uint8), np.ones((9, 9), np.uint8)) == 0
    assert drawn.shape == (600, 800, 3) and seen.sum() > 500
    assert magenta[seen].mean() > 0.8 and magenta[far].mean() < 0.01  # the carrots, and only they, tinted
