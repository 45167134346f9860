"""Intrinsics from photos of the ChArUco sheet (pile_drake.vision.charuco), on synthetic
photos of the printed sheet taken by a known camera with known lens distortion."""

import cv2
import numpy as np
import pytest

from pile_drake.cli import main
from pile_drake.vision.charuco import (
    SHEET_MARGIN,
    CharucoSpec,
    calibrate_intrinsics,
    charuco_board,
    charuco_sheet,
    detect_charuco,
)
from pile_drake.vision.intrinsics import CameraIntrinsics, load_intrinsics
from pile_drake.vision.marker_detection import find_markers

SPEC = CharucoSpec()
SIZE = (800, 600)  # width, height
TRUE = CameraIntrinsics(
    np.array([[690.0, 0.0, 407.0], [0.0, 694.0, 293.5], [0.0, 0.0, 1.0]]),
    np.array([-0.19, 0.07, 0.0008, -0.0005, 0.0]),
    SIZE,
)
DPI = 120  # the sheet rendered: ~4 sheet pixels per photo pixel at 2x
# Board poses: rotation vector (rad), where the board's centre lies (camera frame, m).
POSES = [
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.36)),
    ((0.55, 0.0, 0.1), (-0.04, -0.03, 0.36)),
    ((-0.55, 0.1, -0.1), (0.04, 0.03, 0.36)),
    ((0.1, 0.6, 0.2), (0.04, -0.03, 0.38)),
    ((0.0, -0.6, -0.2), (-0.04, 0.03, 0.38)),
    ((0.35, 0.35, 0.6), (0.05, 0.04, 0.34)),
    ((-0.35, -0.35, -0.5), (-0.05, -0.04, 0.34)),
    ((0.3, -0.3, 1.57), (0.0, 0.0, 0.42)),
]


def render_views(camera=TRUE, poses=POSES, seed=0):
    """Photos (uint8 grey) of the ChArUco sheet at ``poses`` by ``camera``: the ideal
    pinhole view rendered at twice the size by its plane homography, the lens distortion
    applied by remapping through the undistorted position of every photo pixel, averaged
    down 2 x 2 (a pixel integrates light), then a little blur and sensor noise."""
    sheet = charuco_sheet(SPEC, DPI)
    ppm, square = DPI / 0.0254, int(round(SPEC.square_length * DPI / 0.0254))
    margin = int(round(SHEET_MARGIN * ppm))
    # board point (m, OpenCV's board frame) -> sheet pixel
    S = np.array(
        [[square / SPEC.square_length, 0, margin - 0.5], [0, square / SPEC.square_length, margin - 0.5], [0, 0, 1]]
    )
    w2, h2 = 2 * SIZE[0], 2 * SIZE[1]
    pad = 400  # the ideal view reaches beyond the photo's frame where barrel distortion pulls it in
    u, v = np.meshgrid(np.arange(w2, dtype=float), np.arange(h2, dtype=float))
    photo_px = np.column_stack([(u.ravel() + 0.5) / 2 - 0.5, (v.ravel() + 0.5) / 2 - 0.5])
    ideal = 2 * (camera.undistort_points(photo_px) + 0.5) - 0.5 + pad
    map_x, map_y = (ideal[:, k].reshape(h2, w2).astype(np.float32) for k in (0, 1))
    to_2x = np.array([[2.0, 0, 0.5 + pad], [0, 2.0, 0.5 + pad], [0, 0, 1]])
    centre = np.array([SPEC.squares_x, SPEC.squares_y, 0.0]) * SPEC.square_length / 2
    rng = np.random.default_rng(seed)
    photos = []
    for rvec, position in poses:
        R = cv2.Rodrigues(np.array(rvec))[0]
        t = np.array(position) - R @ centre
        H = to_2x @ camera.camera_matrix @ np.column_stack([R[:, 0], R[:, 1], t]) @ np.linalg.inv(S)
        ideal_view = cv2.warpPerspective(sheet, H, (w2 + 2 * pad, h2 + 2 * pad), flags=cv2.INTER_LINEAR, borderValue=85)
        big = cv2.remap(ideal_view, map_x, map_y, cv2.INTER_LINEAR, borderValue=85)
        photo = cv2.GaussianBlur(cv2.resize(big, SIZE, interpolation=cv2.INTER_AREA).astype(float), (0, 0), 0.6)
        photos.append(np.clip(np.round(photo + rng.normal(0, 2.0, photo.shape)), 0, 255).astype(np.uint8))
    return photos


@pytest.fixture(scope="module")
def views():
    return render_views()


def test_spec_validation_is_one_line():
    for bad, match in (
        (dict(marker_length=0.04), "must be less than square_length"),
        (dict(squares_x=2), r"squares_x must be in \[3, 100\]"),
        (dict(dictionary="DICT_5X5_10"), "must be one of"),
        (dict(squares_x=20, squares_y=20, dictionary="DICT_4X4_50"), "needs 200 markers"),
    ):
        with pytest.raises(ValueError, match=match) as err:
            CharucoSpec(**bad)
        assert "\n" not in str(err.value)


def test_the_sheet_is_true_size_and_every_corner_is_found_where_it_is_drawn():
    dpi = 200
    sheet = charuco_sheet(SPEC, dpi)
    ppm = dpi / 0.0254
    h_mm, w_mm = (1000 * n / ppm for n in sheet.shape)
    assert w_mm == pytest.approx(1000 * (SPEC.squares_x * SPEC.square_length + 2 * SHEET_MARGIN), abs=1.0)
    assert w_mm <= 297 and h_mm <= 210  # A4 landscape
    corners, ids = detect_charuco(sheet, SPEC)
    n = (SPEC.squares_x - 1) * (SPEC.squares_y - 1)
    assert sorted(ids) == list(range(n))
    square, margin = round(SPEC.square_length * ppm), round(SHEET_MARGIN * ppm)
    truth = charuco_board(SPEC).getChessboardCorners()[ids, :2] / SPEC.square_length * square + margin - 0.5
    assert np.abs(corners - truth).max() < 0.05
    # Its markers are of another dictionary: the board markers' detector sees none.
    assert find_markers(cv2.cvtColor(sheet, cv2.COLOR_GRAY2RGB)) == {}


def test_intrinsics_are_recovered_from_eight_synthetic_photos(views):
    camera, reports = calibrate_intrinsics(views, SPEC)
    K, K_true = camera.camera_matrix, TRUE.camera_matrix
    rel = np.abs(K[[0, 1, 0, 1], [0, 1, 2, 2]] / K_true[[0, 1, 0, 1], [0, 1, 2, 2]] - 1)
    print(
        f"\nfx fy cx cy {K[0, 0]:.2f} {K[1, 1]:.2f} {K[0, 2]:.2f} {K[1, 2]:.2f} (relative errors {rel.round(5)}), "
        f"k1 {camera.distortion[0]:+.4f} k2 {camera.distortion[1]:+.4f}, RMS {camera.rms_px:.3f} px, "
        f"corners {[len(r.ids) for r in reports]}"
    )
    assert np.all(rel < 0.01)
    assert abs(camera.distortion[0] - TRUE.distortion[0]) < 0.02
    assert camera.rms_px < 0.5 and camera.image_size == SIZE
    assert [r.name for r in reports] == [f"view {k + 1}" for k in range(len(views))]
    assert all(r.used and len(r.ids) >= 6 and r.rms_px < 0.5 for r in reports)
    # Where the fitted camera puts the corners is where they were found.
    for r in reports:
        assert np.sqrt(np.mean(np.sum((r.reprojected - r.corners) ** 2, axis=1))) == pytest.approx(r.rms_px, rel=1e-3)
    # Where the views saw corners (the image's far corners stay extrapolation), the fitted
    # distortion moves a pixel to where the true one does.
    seen = np.concatenate([r.corners for r in reports])
    moved = np.abs(camera.undistort_points(seen) - TRUE.undistort_points(seen)).max()
    print(f"undistorted corner positions agree to {moved:.3f} px")
    assert moved < 0.5


def test_fewer_than_three_good_views_are_refused_naming_the_bad_ones(views):
    blank = np.full((SIZE[1], SIZE[0]), 128, np.uint8)
    with pytest.raises(ValueError) as err:
        calibrate_intrinsics([views[0], blank, views[1]], SPEC, names=["a.jpg", "b.jpg", "c.jpg"])
    message = str(err.value)
    assert "\n" not in message
    assert "2 of 3 photos" in message and "3 are needed" in message
    assert "b.jpg: no ChArUco corners found" in message and "a.jpg" not in message
    # With the bad one left out of the fit, enough good views still calibrate.
    camera, reports = calibrate_intrinsics([views[0], blank, *views[1:4]], SPEC)
    assert [r.used for r in reports] == [True, False, True, True, True] and reports[1].rms_px is None


@pytest.mark.parametrize(
    "images, match",
    [
        (lambda v: [v[0], v[1], cv2.resize(v[2], (640, 480))], "same size.*view 3 640x480"),
        (lambda v: [v[0], v[1], v[2].astype(np.float32)], "view 3: expected a uint8"),
        (lambda v: [v[0], "photo.jpg", v[2]], "view 2: expected a uint8 grey or RGB image, got str"),
        (lambda v: [v[0], v[1], v[2][..., None].repeat(2, axis=2)], "view 3: expected an"),
    ],
)
def test_not_images_and_mixed_sizes_are_one_line_errors(views, images, match):
    with pytest.raises(ValueError, match=match) as err:
        calibrate_intrinsics(images(views), SPEC)
    assert "\n" not in str(err.value)


def test_cli_calibrate_camera_writes_intrinsics_that_load_back(views, tmp_path, capsys):
    paths = []
    for k, view in enumerate(views[:5]):
        paths.append(str(tmp_path / f"photo{k}.png"))
        cv2.imwrite(paths[-1], view)
    out, overlays = tmp_path / "cam" / "camera.yaml", tmp_path / "overlays"
    argv = ["calibrate-camera", "--images", *paths, "--out", str(out), "--overlay-dir", str(overlays)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "px RMS" in printed and "5 of 5 photos" in printed and printed.count("corners") == 5
    camera = load_intrinsics(out)
    assert camera.image_size == SIZE and camera.rms_px < 0.5
    assert np.allclose(camera.camera_matrix, TRUE.camera_matrix, rtol=0.02)
    drawn = sorted(p.name for p in overlays.iterdir())
    assert drawn == [f"{k + 1:02d}_photo{k}.png" for k in range(5)]
    overlay = cv2.imread(str(overlays / drawn[0]))
    assert overlay.shape == (SIZE[1], SIZE[0], 3) and (overlay[..., 1] > overlay[..., 0] + 100).any()  # green rings


@pytest.mark.parametrize(
    "argv_tail, match",
    [
        (["--images", "{missing}", "--out", "{out}"], "--images .* does not exist"),
        (["--images", "{txt}", "--out", "{out}"], "--images: .* is not an image"),
        (["--images", "{photo}", "--out", "{tmp}/camera.txt"], "must end in .yaml"),
        (["--images", "{photo}", "{photo}", "--out", "{out}"], "names a photo twice"),
        (["--images", "{photo}", "--out", "{out}", "--square-length", "0.02"], "must be less than square_length"),
        (["--images", "{photo}", "--out", "{out}"], "1 of 1 photos .* 3 are needed"),
    ],
)
def test_cli_calibrate_camera_bad_input_is_one_line_exit_2(views, tmp_path, capsys, argv_tail, match):
    txt = tmp_path / "notes.png"
    txt.write_text("not a picture\n")
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), views[0])
    names = dict(missing=tmp_path / "nope.jpg", txt=txt, photo=photo, out=tmp_path / "camera.yaml", tmp=tmp_path)
    assert main(["calibrate-camera"] + [a.format(**names) for a in argv_tail]) == 2
    err = capsys.readouterr().err
    import re

    assert re.search(match, err) and err.count("\n") == 1, err
    assert not (tmp_path / "camera.yaml").exists()
