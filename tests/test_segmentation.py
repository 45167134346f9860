"""Which board samples are carrot (pile_drake.vision.segmentation): chroma, not HSV
saturation, so a dark walnut is not carrot; thresholds from the board's own level; tops
told from sides by their light; the board passing as carrot reported."""

import cv2
import numpy as np

from pile_drake.vision.segmentation import (
    BoardBackground,
    carrot_samples,
    chroma_and_hue,
    lab,
    lit_tops,
    otsu_threshold,
    relative_luminance,
    segment,
)

CARROT = (235, 115, 30)
PALE = (222, 190, 150)
WALNUT = (92, 56, 34)  # HSV saturation 0.63, more than a carrot's shaded side


def board_of(colour, size=64, carrots=()):
    rgb = np.empty((size, size, 3), np.uint8)
    rgb[:] = colour
    for r, c, k, shade in carrots:
        rgb[r : r + k, c : c + k] = np.clip(np.array(CARROT) * shade, 0, 255)
    return rgb


def test_carrot_is_far_more_chromatic_than_any_wood():
    c, h = chroma_and_hue(lab(np.array([[CARROT, PALE, WALNUT]], np.uint8)))
    assert c[0, 0] > 2 * max(c[0, 1], c[0, 2]) and 20 < h[0, 0] < 88
    hsv = cv2.cvtColor(np.array([[WALNUT]], np.uint8), cv2.COLOR_RGB2HSV)
    assert hsv[0, 0, 1] / 255 > 0.6  # what fooled the fixed HSV box


def test_a_dark_board_is_not_carrot_and_the_carrots_on_it_are():
    rgb = board_of(WALNUT, carrots=[(10, 10, 8, 1.0), (30, 40, 8, 0.5)])
    mask, report = segment({0.0: rgb}, None, 0.0, split_sides=False)
    truth = np.zeros((64, 64), bool)
    truth[10:18, 10:18] = truth[30:38, 40:48] = True
    assert (mask == truth).all() and report.plausible
    assert report.carrot_fraction == truth.mean()


def test_otsu_splits_two_groups_and_keeps_to_its_bounds():
    values = np.concatenate([np.full(900, 5.0), np.full(100, 50.0)])
    assert 5.0 < otsu_threshold(values, 0.0, 128.0) < 50.0
    assert otsu_threshold(values, 60.0, 70.0) == 70.0  # nothing to split in the bounds


def test_lit_tops_drop_darker_sides_but_not_a_uniform_class_of_tops():
    rgb = board_of(PALE, carrots=[(10, 10, 10, 1.0), (20, 10, 4, 0.6), (30, 30, 10, 1.0), (40, 30, 4, 0.6)])
    carrot = carrot_samples(rgb, 20.0, 15.0)
    samples = lab(rgb)
    rel = relative_luminance(samples, ~carrot)
    tops = lit_tops(rel, carrot)
    assert carrot.sum() == 232 and tops.sum() == 200  # the darker 4 x 4 "sides" dropped
    only_tops = board_of(PALE, carrots=[(10, 10, 10, 1.0), (30, 30, 10, 0.95)])
    c2 = carrot_samples(only_tops, 20.0, 15.0)
    assert (lit_tops(relative_luminance(lab(only_tops), ~c2), c2) == c2).all()


def test_a_board_that_passes_as_carrot_is_reported_implausible():
    orange_board = board_of(CARROT, carrots=[(10, 10, 8, 0.9)])
    background = BoardBackground.from_samples(board_of(PALE))
    _, report = segment({0.0: orange_board}, background, 0.0, split_sides=False)
    assert not report.plausible and report.carrot_fraction > 0.9


def test_the_background_round_trips_and_refuses_bad_files():
    bg = BoardBackground.from_samples(board_of(PALE, size=256))
    back = BoardBackground.from_dict(bg.to_dict())
    assert np.allclose(back.chroma, bg.chroma, atol=0.01) and back.at(256).shape == (256, 256)
    for bad in ({}, {"chroma": [[1, 2]], "spread": 1.0}, {"chroma": "x", "spread": 1}):
        try:
            BoardBackground.from_dict(bad)
        except ValueError as err:
            assert "background" in str(err)
        else:
            raise AssertionError(f"{bad} loaded")
