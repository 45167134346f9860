"""From a phone photo to the pile image (pile_drake.vision.pile_perception): the footprint
within the aims on pale and dark boards, the camera checked per photo, and the photos
that must not be used refused."""

import numpy as np
import pytest
from phone_photos import empty, photo

from pile_drake.vision.background import with_background
from pile_drake.vision.calibration import calibrate
from pile_drake.vision.pile_perception import PhotoPerception, check_photo


def perception_of(name, background=True, **options):
    board = empty(name)
    cal = calibrate(board.rgb, marker_height=board.marker_plane_height)
    if background:
        cal = with_background(cal, board.rgb)
    return PhotoPerception(cal, **options)


@pytest.mark.parametrize("name", ["pale", "dark", "dark bright"])
def test_the_pile_image_matches_the_true_footprint(name):
    seen = perception_of(name).perceive(photo(name).rgb)
    truth = photo(name).pile_image(32)
    assert np.abs(seen.image - truth).mean() < 0.02
    assert 0.85 < seen.image.sum() / truth.sum() < 1.15
    assert seen.segmentation.plausible and seen.camera.followed
    d = seen.to_dict()
    assert d["carrot_mass"] == pytest.approx(seen.image.sum(), abs=1e-3) and d["camera"]["markers_found"] == [
        0,
        1,
        2,
        3,
    ]


def test_counting_lit_sides_would_overcount():
    """Without telling tops from sides (what a fixed colour box does), the walnut's pile
    is far heavier than it is."""
    from pile_drake.vision.segmentation import segment

    p = perception_of("dark")
    planes = p._sampler.sample(photo("dark").rgb)
    mask, _ = segment(planes, p.background, p.calibration.carrot_height, split_sides=False)
    truth = photo("dark").pile_image(32)
    assert mask.reshape(32, 8, 32, 8).mean(axis=(1, 3)).sum() > 1.3 * truth.sum()


def test_no_empty_board_photo_still_works_on_a_pale_board():
    seen = perception_of("pale", background=False).perceive(photo("pale").rgb)
    truth = photo("pale").pile_image(32)
    assert np.abs(seen.image - truth).mean() < 0.02


def test_a_mass_that_jumps_between_frames_is_refused():
    p = perception_of("pale", max_mass_change=0.3)
    p.perceive(photo("pale").rgb)
    half = photo("pale").rgb.copy()
    half[: half.shape[0] // 2 + 60] = empty("pale").rgb[: half.shape[0] // 2 + 60]  # the far half's carrots gone
    with pytest.raises(ValueError, match="carrot mass seen changed by"):
        p.perceive(half)


def test_photos_that_must_not_be_used_are_refused():
    p = perception_of("pale")
    rgb = photo("pale").rgb
    with pytest.raises(ValueError, match="greyscale"):
        check_photo(np.repeat(rgb[..., :1], 3, axis=2), p.calibration)
    with pytest.raises(ValueError, match="greyscale"):
        check_photo(rgb[..., 0], p.calibration)
    with pytest.raises(ValueError, match="recalibrate for this camera mode"):
        check_photo(rgb[:400], p.calibration)
    with pytest.raises(ValueError, match="uint8"):
        check_photo(rgb.astype(np.float32), p.calibration)
    orange = rgb.copy()
    orange[...] = (230, 110, 30)
    orange[:120, :160] = rgb[:120, :160]  # a marker still in view, the rest all orange
    with pytest.raises(ValueError, match="of the board is seen as carrot"):
        p.perceive(orange)
