"""Camera-to-board calibration from four ArUco markers (pile_drake.vision.calibration), on a
synthetic oblique photo of the printed sheet with carrots on it, whose true homography is
known."""

import json

import cv2
import numpy as np
import pytest

from pile_drake.cli import main
from pile_drake.pile.board import Board
from pile_drake.pile.params import PileParams
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.vision.calibration import BoardCalibration, calibrate
from pile_drake.vision.marker_detection import find_markers
from pile_drake.vision.marker_layout import MarkerLayout, marker_corners
from pile_drake.vision.marker_sheet import marker_sheet, sheet_homography
from pile_drake.vision.pile_perception import pile_image_converter
from pile_drake.vision.raster import PileRasterizer

BOARD, LAYOUT = Board(), MarkerLayout()
CARROT = (242, 115, 13)
PPM = 1000.0  # sheet scale: marker side, gap and board half side are whole pixels
PHOTO = (800, 600)  # width, height
# An oblique view: the far (+y) edge of the sheet appears narrower than the near one.
SHEET_QUAD_IN_PHOTO = np.float32([[190, 40], [610, 40], [770, 570], [30, 570]])


def project(H, xy):
    p = np.column_stack([xy, np.ones(len(xy))]) @ np.asarray(H).T
    return p[:, :2] / p[:, 2:3]


@pytest.fixture(scope="module")
def scene():
    return make_scene()


def make_scene():
    """(photo RGB, true board-to-photo homography, carrot poses, physics)."""
    physics, state = PilePhysics.random(PileParams(count=40), 3)
    poses = physics.carrot_poses(state)
    sheet = cv2.cvtColor(marker_sheet(LAYOUT, BOARD, PPM), cv2.COLOR_GRAY2RGB)
    S = sheet_homography(LAYOUT, BOARD, PPM)
    for poly in physics.shapes.world_polygons(poses):
        # fillPoly's vertices are in pixel-centre-at-integer coordinates, like S; 4
        # fractional bits keep the outline to 1/16 px.
        pts = np.round(project(S, poly) * 16).astype(np.int32)
        cv2.fillPoly(sheet, [pts], CARROT, lineType=cv2.LINE_8, shift=4)
    side = sheet.shape[0]
    # Render the photo at twice the size and average 2 x 2 blocks (INTER_AREA): a camera
    # integrates light over each pixel instead of point-sampling the sheet.
    quad2 = (SHEET_QUAD_IN_PHOTO + 0.5) * 2 - 0.5
    src = np.float32([[-0.5, -0.5], [side - 0.5, -0.5], [side - 0.5, side - 0.5], [-0.5, side - 0.5]])
    W2 = cv2.getPerspectiveTransform(src, quad2)
    big = cv2.warpPerspective(
        sheet,
        W2,
        (2 * PHOTO[0], 2 * PHOTO[1]),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=(90, 90, 90),
    )
    photo = cv2.resize(big, PHOTO, interpolation=cv2.INTER_AREA)
    D = np.array([[0.5, 0, -0.25], [0, 0.5, -0.25], [0, 0, 1.0]])  # 2x-photo pixel -> photo pixel (centres)
    return photo, D @ W2 @ S, poses, physics


def board_error_mm(calibration, H_true):
    """Largest distance (mm) on the board's top between grid points and where the
    calibration puts them in the photo (its lens included), read back through the true H."""
    g = np.linspace(-BOARD.half, BOARD.half, 11)
    xy = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    back = project(np.linalg.inv(H_true), calibration.project(xy))
    return 1000 * np.linalg.norm(back - xy, axis=1).max()


def test_layout_puts_upright_markers_outside_the_board_beyond_each_corner():
    corners = marker_corners(LAYOUT, BOARD)
    assert sorted(corners) == [0, 1, 2, 3]
    for marker_id, sign in zip(LAYOUT.ids, [(-1, 1), (1, 1), (1, -1), (-1, -1)]):
        c = corners[marker_id]
        # Diagonally beyond its corner: every point is at least the gap outside both edges.
        assert np.all(c * sign >= BOARD.half + LAYOUT.gap - 1e-12)
        # ArUco order TL, TR, BR, BL with top = +y: x grows TL->TR, y falls TR->BR.
        assert c[1, 0] - c[0, 0] == pytest.approx(LAYOUT.marker_side)
        assert c[1, 1] - c[2, 1] == pytest.approx(LAYOUT.marker_side)
        assert np.allclose(c[0], [c[3, 0], c[0, 1]]) and np.allclose(c[2], [c[1, 0], c[3, 1]])


@pytest.mark.parametrize(
    "bad",
    [
        dict(ids=[0, 1, 2]),
        dict(ids=[0, 1, 1, 2]),
        dict(ids=[0, 1, 2, 50]),
        dict(marker_side=0.0),
        dict(gap=-0.01),
        dict(dictionary="DICT_9X9_1"),
    ],
)
def test_bad_layouts_are_one_line_errors(bad):
    with pytest.raises(ValueError) as err:
        MarkerLayout(**bad)
    assert "\n" not in str(err.value)


def test_sheet_is_white_with_the_markers_where_the_sheet_homography_says():
    sheet = marker_sheet(LAYOUT, BOARD, PPM)
    # the board, the gap and the markers, then a quiet zone of one cell or the gap
    side = int(
        round(2 * (BOARD.half + LAYOUT.gap + LAYOUT.marker_side + max(LAYOUT.gap, LAYOUT.marker_side / 6)) * PPM)
    )
    assert sheet.dtype == np.uint8 and sheet.shape == (side, side) == (740, 740)
    assert sheet[side // 2, side // 2] == 255  # board centre: blank
    found = find_markers(sheet)
    assert sorted(found) == [0, 1, 2, 3]
    S = sheet_homography(LAYOUT, BOARD, PPM)
    for marker_id, xy in marker_corners(LAYOUT, BOARD).items():
        assert np.abs(found[marker_id] - project(S, xy)).max() < 0.3


def test_calibration_from_an_oblique_photo(scene):
    photo, H_true, poses, physics = scene
    cal = calibrate(photo, LAYOUT, BOARD, carrot_height=0.0)
    assert cal.marker_ids == (0, 1, 2, 3) and cal.image_size == PHOTO
    err = board_error_mm(cal, H_true)
    print(f"\noblique photo: board error {err:.3f} mm, reprojection {cal.rms_px:.3f} px RMS {cal.max_px:.3f} px max")
    assert err < 1.0
    assert cal.rms_px < 1.0 and cal.max_px >= cal.rms_px

    convert = pile_image_converter(cal, 32)
    image = convert(photo)
    truth = PileRasterizer(physics.shapes, BOARD, 32).render(poses)
    diff = float(np.abs(image - truth).mean())
    print(
        f"pile image: mean abs difference {diff:.4f} (max {np.abs(image - truth).max():.3f}), "
        f"mass {image.sum():.2f} vs {truth.sum():.2f}"
    )
    assert image.shape == (32, 32) and image.dtype == np.float32
    assert truth.sum() > 5  # the pile is really there
    assert diff < 0.02
    assert convert.sees_whole_board(*PHOTO)
    with pytest.raises(ValueError, match="640x480.*800x600"):
        convert(np.zeros((480, 640, 3), np.uint8))


def test_calibration_round_trips_through_json(scene):
    cal = calibrate(scene[0], LAYOUT, BOARD, carrot_height=0.0)
    back = BoardCalibration.from_dict(json.loads(json.dumps(cal.to_dict())))
    assert np.allclose(back.homography, cal.homography) and back.image_size == cal.image_size
    assert back.marker_ids == cal.marker_ids and back.layout == cal.layout and back.rms_px == cal.rms_px
    back.check_image(800, 600)
    with pytest.raises(ValueError, match="1024x768.*800x600"):
        back.check_image(1024, 768)
    with pytest.raises(ValueError, match="not a board calibration"):
        BoardCalibration.from_dict({"format": "something else"})
    with pytest.raises(ValueError, match="lacks homography"):
        BoardCalibration.from_dict({k: v for k, v in cal.to_dict().items() if k != "homography"})


def test_a_covered_marker_is_named(scene):
    photo, H_true, _, _ = scene
    covered = photo.copy()
    quad = project(H_true, marker_corners(LAYOUT, BOARD)[2])
    centre = quad.mean(axis=0)
    cv2.fillConvexPoly(covered, np.round(centre + 1.3 * (quad - centre)).astype(np.int32), (255, 255, 255))
    with pytest.raises(ValueError) as err:
        calibrate(covered, LAYOUT, BOARD)
    msg = str(err.value)
    assert "missing id 2 " in msg and "hidden" in msg and "\n" not in msg
    assert sorted(find_markers(covered)) == [0, 1, 3]


@pytest.mark.parametrize(
    "image, match",
    [
        (np.full((600, 800), 128, np.uint8), "missing ids 0, 1, 2, 3"),
        (np.zeros((600, 800, 3), np.float32), "uint8"),
        (np.zeros((600, 800, 2), np.uint8), "uint8"),
        (np.zeros((8, 8), np.uint8), "too small"),
        (None, "None"),
    ],
)
def test_images_without_markers_or_not_images_are_errors(image, match):
    with pytest.raises(ValueError, match=match):
        calibrate(image)


def _tint(photo):
    out = photo.astype(np.float32)
    out[..., 0] *= 1.1
    out[..., 2] *= 0.9
    return out


CASES = {
    "dark x0.5": lambda p: p.astype(np.float32) * 0.5,
    "bright x1.5": lambda p: p.astype(np.float32) * 1.5,
    "warm tint": _tint,
    "noise sigma 5": lambda p: p + np.random.default_rng(0).normal(0, 5, p.shape),
    "blur 5x5": lambda p: cv2.GaussianBlur(p, (5, 5), 0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_calibration_survives_lighting_noise_and_blur(scene, case):
    photo, H_true, poses, physics = scene
    changed = np.clip(np.round(CASES[case](photo)), 0, 255).astype(np.uint8)
    cal = calibrate(changed, LAYOUT, BOARD, carrot_height=0.0)
    err = board_error_mm(cal, H_true)
    truth = PileRasterizer(physics.shapes, BOARD, 32).render(poses)
    diff = float(np.abs(pile_image_converter(cal, 32)(changed) - truth).mean())
    print(f"\n{case}: board error {err:.3f} mm, reprojection {cal.rms_px:.3f} px RMS, pile image MAD {diff:.4f}")
    assert cal.marker_ids == (0, 1, 2, 3)
    assert err < 1.0 and cal.rms_px < 1.0
    assert diff < 0.02


def test_cli_markers_writes_the_sheet(tmp_path, capsys):
    out = tmp_path / "sheet.png"
    assert main(["markers", "--out", str(out), "--pixels-per-metre", "1000"]) == 0
    sheet = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert np.array_equal(sheet, marker_sheet(LAYOUT, BOARD, 1000))
    assert "25.4 dpi" in capsys.readouterr().out


def test_cli_calibrate_writes_a_calibration_that_loads_back(scene, tmp_path, capsys):
    photo, H_true, _, _ = scene
    frame, out = tmp_path / "frame.png", tmp_path / "cal" / "cal.json"
    cv2.imwrite(str(frame), cv2.cvtColor(photo, cv2.COLOR_RGB2BGR))
    assert main(["calibrate", "--image", str(frame), "--out", str(out)]) == 0
    assert "px RMS" in capsys.readouterr().out
    cal = BoardCalibration.from_dict(json.loads(out.read_text()))
    assert cal.image_size == PHOTO and board_error_mm(cal, H_true) < 1.0


@pytest.mark.parametrize(
    "argv_tail, match",
    [
        (["--image", "{txt}", "--out", "{out}"], "is not an image"),
        (["--image", "{missing}", "--out", "{out}"], "does not exist"),
        (["--image", "{frame}", "--out", "{tmp}"], "is a folder"),
    ],
)
def test_cli_calibrate_bad_input_is_one_line_exit_2(tmp_path, capsys, argv_tail, match):
    txt = tmp_path / "frame.png"
    txt.write_text("not a picture\n")
    names = dict(txt=txt, out=tmp_path / "cal.json", missing=tmp_path / "nope.png", frame=txt, tmp=tmp_path)
    argv = ["calibrate"] + [a.format(**names) for a in argv_tail]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1
    assert not (tmp_path / "cal.json").exists()


def render(intensity=1.0, color=(1.0, 1.0, 1.0)):
    """A rendered oblique 1280 x 960 frame of the simulated board (which carries the
    markers) under a light of ``intensity`` and ``color``, its camera's intrinsics and
    true board homography, and the raster image."""
    from pile_drake.arm.config import RenderedCameraSpec
    from pile_drake.diagrams import build_closed_loop
    from pile_drake.scenario import ClosedLoopScenario, RenderedCamera
    from pile_drake.vision.photo import board_to_pixel_homography

    spec = RenderedCameraSpec(
        eye=[0.0, -0.7, 0.8],
        target=[0.0, 0.0, 0.0],
        width=1280,
        height=960,
        fov_y=0.9,
        light_intensity=intensity,
        light_color=list(color),
    )
    sc = ClosedLoopScenario(model="identity", pushes=0, camera=RenderedCamera.of(spec), pile=PileParams(count=40))
    loop = build_closed_loop(sc)
    ctx = loop.diagram.CreateDefaultContext()
    rgb = loop.diagram.GetOutputPort("color_image").Eval(ctx).data[..., :3].copy()
    K = loop.rendered_camera.info.intrinsic_matrix()
    H_true = board_to_pixel_homography(K, loop.rendered_camera.X_WC.inverse().GetAsMatrix4(), 0.0)
    return rgb, K, H_true, loop.diagram.GetOutputPort("raster_image").Eval(ctx)


@pytest.fixture(scope="module")
def rendered():
    return render()


@pytest.mark.parametrize(
    "intensity, color",
    [(0.5, (1.0, 1.0, 1.0)), (1.5, (1.0, 1.0, 1.0)), (1.0, (1.0, 0.9, 0.75)), (1.0, (0.8, 0.9, 1.0))],
    ids=["half light", "1.5 x light", "warm white", "cold white"],
)
def test_rendered_calibration_holds_under_other_lighting(intensity, color):
    rgb, K, H_true, raster = render(intensity, color)
    calibration = calibrate(rgb, camera_matrix=K)
    assert board_error_mm(calibration, H_true) < 1.0
    assert np.abs(pile_image_converter(calibration, 32)(rgb) - raster).mean() < 0.02


def test_a_rendered_frame_of_the_simulated_board_calibrates_like_a_photo(rendered):
    rgb, K, H_true, raster = rendered
    plain = calibrate(rgb)  # the homography alone: the board's plane, carrot tops seen with parallax
    assert plain.marker_ids == (0, 1, 2, 3) and plain.rms_px < 1.5
    with_pose = calibrate(rgb, camera_matrix=K)  # PnP: the pose, and the carrots' own plane
    assert board_error_mm(with_pose, H_true) < 1.0
    pile = pile_image_converter(with_pose, 32)(rgb)
    assert np.abs(pile - raster).mean() < 0.02
    # without the pose the carrots' 15 mm height shows: the pose-corrected image is closer
    assert np.abs(pile - raster).mean() < np.abs(pile_image_converter(plain, 32)(rgb) - raster).mean()
    again = BoardCalibration.from_dict(json.loads(json.dumps(with_pose.to_dict())))
    np.testing.assert_allclose(again.carrot_plane_homography, with_pose.carrot_plane_homography)


def test_calibrate_reads_the_intrinsics_file(rendered, tmp_path, capsys):
    rgb, K, _, _ = rendered
    cv2.imwrite(str(tmp_path / "frame.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    (tmp_path / "K.yaml").write_text(f"camera_matrix: {np.asarray(K).tolist()}\n")
    assert (
        main(
            [
                "calibrate",
                "--image",
                str(tmp_path / "frame.png"),
                "--intrinsics",
                str(tmp_path / "K.yaml"),
                "--out",
                str(tmp_path / "cal.json"),
            ]
        )
        == 0
    )
    assert json.loads((tmp_path / "cal.json").read_text())["board_pose"] is not None
    (tmp_path / "bad.yaml").write_text("focal: 3\n")
    assert (
        main(
            [
                "calibrate",
                "--image",
                str(tmp_path / "frame.png"),
                "--intrinsics",
                str(tmp_path / "bad.yaml"),
                "--out",
                str(tmp_path / "cal2.json"),
            ]
        )
        == 2
    )
    assert "has no camera_matrix" in capsys.readouterr().err


# The printed sheet: what it says, and its files at true size.

SHEET_DPI = 200


@pytest.fixture(scope="module")
def printed_sheet():
    return marker_sheet(LAYOUT, BOARD, SHEET_DPI / 0.0254)


def test_the_words_and_marks_leave_every_markers_quiet_zone_white(printed_sheet):
    ppm = SHEET_DPI / 0.0254
    S = sheet_homography(LAYOUT, BOARD, ppm)
    found = find_markers(printed_sheet)
    assert sorted(found) == [0, 1, 2, 3]
    cell = LAYOUT.marker_side / 6
    for marker_id, xy in marker_corners(LAYOUT, BOARD).items():
        assert np.abs(found[marker_id] - project(S, xy)).max() < 0.5
        # The ring one cell wide around the marker's black square is untouched white.
        (c0, r0), (c1, r1) = np.round(project(S, xy[[0, 2]]) + 0.5).astype(int)
        pad = int(np.ceil(cell * ppm))
        ring = printed_sheet[r0 - pad : r1 + pad, c0 - pad : c1 + pad].copy()
        ring[pad:-pad, pad:-pad] = 255
        assert ring.min() == 255, f"marker {marker_id}'s quiet zone is drawn on"


def _ink(sheet, S, x0, y0, x1, y1):
    """Fraction of dark pixels in the board rectangle [x0, x1] x [y0, y1] (m) of the sheet."""
    (c0, r0), (c1, r1) = np.round(project(S, [[x0, y1], [x1, y0]])).astype(int)
    return float((sheet[r0:r1, c0:c1] < 128).mean())


def test_the_sheet_says_where_the_robot_is_and_carries_a_scale(printed_sheet):
    S = sheet_homography(LAYOUT, BOARD, SHEET_DPI / 0.0254)
    h, reach = BOARD.half, LAYOUT.gap + LAYOUT.marker_side
    near = _ink(printed_sheet, S, -0.2, -h - reach, 0.2, -h - 0.005)  # ROBOT SIDE and its arrow
    far = _ink(printed_sheet, S, -0.2, h + 0.005, 0.2, h + reach)  # the scale bar and the layout
    centre = _ink(printed_sheet, S, -0.02, -0.02, 0.02, 0.02)
    inside = _ink(printed_sheet, S, -0.2, -0.2, -0.05, 0.2)  # the rest of the board is blank
    assert near > 0.02 and far > 0.02 and centre > 0.01 and inside == 0.0
    assert printed_sheet[printed_sheet.shape[0] // 2, printed_sheet.shape[1] // 2] == 255  # an open cross
    # The bar: 11 ticks, 10 mm apart, in a row of the far strip.
    row = None
    for y in np.arange(h + 0.005, h + reach, 0.0005):
        (c0, r), (c1, _) = np.round(project(S, [[-0.2, y], [0.2, y]])).astype(int)
        dark = np.flatnonzero(printed_sheet[r, c0:c1] < 128)
        runs = np.split(dark, np.flatnonzero(np.diff(dark) > 1) + 1) if len(dark) else []
        if len(runs) >= 11 and row is None:
            centres = [c0 + r_.mean() for r_ in runs]
            gaps = np.diff(centres[:11]) / (SHEET_DPI / 0.0254)
            if np.allclose(gaps, 0.01, atol=0.0003):
                row = y
    assert row is not None, "no row of 11 ticks 10 mm apart"


def test_cli_markers_png_carries_its_dpi(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "sheet.png"
    assert main(["markers", "--out", str(out), "--dpi", "150"]) == 0
    printed = capsys.readouterr().out
    assert "740 x 740 mm" in printed and "print at 100 % / actual size" in printed and "150 dpi" in printed
    with Image.open(out) as image:
        # PNG keeps whole pixels per metre: 150 dpi is 5905.5 of them, stored as 5906.
        assert image.info["dpi"] == pytest.approx((150, 150), abs=0.0254 / 2)
        assert image.size == (round(0.74 * 150 / 0.0254),) * 2


def test_cli_markers_pdf_page_is_the_sheets_true_size(tmp_path):
    from pile_drake.vision.sheet_files import pdf_page_sizes

    out = tmp_path / "sheet.pdf"
    assert main(["markers", "--out", str(out), "--dpi", "100", "--board-side", "0.4"]) == 0
    ((w, h),) = pdf_page_sizes(out)
    side = 0.4 + 2 * (LAYOUT.gap + LAYOUT.marker_side + LAYOUT.gap)
    assert w == pytest.approx(side, abs=0.0005) and h == pytest.approx(side, abs=0.0005)


def test_cli_markers_charuco_pdf_fits_a4_landscape(tmp_path, capsys):
    from pile_drake.vision.charuco import SHEET_MARGIN, CharucoSpec
    from pile_drake.vision.sheet_files import pdf_page_sizes

    out = tmp_path / "charuco.pdf"
    assert main(["markers", "--charuco", "--out", str(out)]) == 0
    assert "ChArUco sheet" in capsys.readouterr().out
    spec = CharucoSpec()
    ((w, h),) = pdf_page_sizes(out)
    assert w == pytest.approx(spec.squares_x * spec.square_length + 2 * SHEET_MARGIN, abs=0.0005)
    assert h == pytest.approx(spec.squares_y * spec.square_length + 2 * SHEET_MARGIN, abs=0.0005)
    assert w <= 0.297 and h <= 0.210


def test_tiles_are_a4_pages_that_put_back_together_make_the_sheet(tmp_path):
    from pile_drake.vision.sheet_files import PAPERS, pdf_page_sizes, tile_sheet

    dpi = 60
    sheet = marker_sheet(LAYOUT, BOARD, dpi / 0.0254)
    tiles = tile_sheet(sheet, dpi, "a4")
    rows, cols = max(t.row for t in tiles) + 1, max(t.col for t in tiles) + 1
    assert len(tiles) == rows * cols >= 9
    glued, written = np.full(sheet.shape, 255, np.uint8), np.zeros(sheet.shape, bool)
    for t in tiles:
        assert sorted(t.page.shape) == sorted(round(s / 0.0254 * dpi) for s in PAPERS["a4"])
        x, y, m = *t.origin, t.margin
        part = t.page[m : t.page.shape[0] - m, m : t.page.shape[1] - m][: sheet.shape[0] - y, : sheet.shape[1] - x]
        window = np.s_[y : y + part.shape[0], x : x + part.shape[1]]
        # Where two pages overlap they print the same pixels.
        assert np.array_equal(glued[window][written[window]], part[written[window]])
        glued[window], written[window] = part, True
    changed = glued != sheet
    assert (sheet[changed] == 255).all(), "the alignment marks fall only on white"
    assert 0 < changed.mean() < 0.01
    found = find_markers(glued)
    S = sheet_homography(LAYOUT, BOARD, dpi / 0.0254)
    for marker_id, xy in marker_corners(LAYOUT, BOARD).items():
        assert np.abs(found[marker_id] - project(S, xy)).max() < 0.5

    out = tmp_path / "tiles.pdf"
    assert main(["markers", "--out", str(out), "--dpi", str(dpi), "--tiles", "a4"]) == 0
    sizes = pdf_page_sizes(out)
    assert len(sizes) == len(tiles)
    for w, h in sizes:
        assert sorted((w, h)) == pytest.approx(sorted(PAPERS["a4"]), abs=0.0005)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--out", "{tmp}/sheet.jpg"], "must be a .png or .pdf file"),
        (["--out", "{tmp}/sheet.png", "--tiles", "a4"], "must be a .pdf file"),
        (["--out", "{tmp}/sheet.pdf", "--squares-x", "9"], "--squares-x does not apply without --charuco"),
        (["--out", "{tmp}/c.pdf", "--charuco", "--marker-length", "0.05"], "must be less than square_length"),
    ],
)
def test_cli_markers_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, match):
    assert main(["markers", *(a.format(tmp=tmp_path) for a in argv)]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1
    assert not list(tmp_path.iterdir())
