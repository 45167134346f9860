"""``pile-drake markers``, ``calibrate`` and ``plan``: the printed ArUco marker sheet, the
camera-to-board calibration measured from a photo of it (``pile_drake.vision.calibration``),
and one push decided from one photo (``pile_drake.loops.photo_plan``). OpenCV is imported
inside the commands, so ``pile-drake --help`` stays instant."""

from __future__ import annotations

from pathlib import Path

from ..util.files import atomic_path, atomic_write_json
from .checks import check_outputs, reject
from .intrinsics_commands import CHARUCO_FLAGS, charuco_spec


def _layout_and_board(args):
    from ..pile.board import Board
    from ..vision.marker_layout import MarkerLayout

    return MarkerLayout(marker_side=args.marker_side, gap=args.gap), Board(args.board_side)


def cmd_markers(args) -> int:
    """The board markers' sheet, or the ChArUco sheet, as a PNG or a PDF at true size."""
    from ..vision.sheet_files import save_sheet, save_tiles

    suffix = Path(args.out).suffix.lower()
    if suffix not in (".png", ".pdf"):
        raise ValueError(f"--out: {args.out!r} must be a .png or .pdf file")
    if args.tiles and suffix != ".pdf":
        raise ValueError(f"--tiles makes pages: --out {args.out!r} must be a .pdf file")
    if not args.charuco:
        reject(args, CHARUCO_FLAGS, "without --charuco")
    check_outputs(args, files=("out",))
    if args.pixels_per_metre is not None:
        ppm = float(args.pixels_per_metre)
        dpi = ppm * 0.0254
    else:
        dpi = 200.0 if args.dpi is None else args.dpi
        ppm = dpi / 0.0254
    if args.charuco:
        from ..vision.charuco import charuco_sheet

        spec = charuco_spec(args)
        sheet, what = charuco_sheet(spec, dpi), f"ChArUco sheet ({spec.describe()})"
        check = "a square"
    else:
        from ..vision.marker_sheet import marker_sheet

        layout, board = _layout_and_board(args)
        sheet = marker_sheet(layout, board, ppm)
        what = f"marker sheet ({layout.marker_side * 1000:g} mm markers around a {board.side * 1000:g} mm board)"
        check = "its 100 mm bar"
    if args.tiles:
        pages = save_tiles(sheet, args.out, dpi, args.tiles, title="pile-drake " + what.split(" (")[0])
        form = f"in {pages} pages of {args.tiles.upper()}"
    else:
        save_sheet(sheet, args.out, dpi)
        form = f"{sheet.shape[1]}x{sheet.shape[0]} px"
    height_mm, width_mm = (1000 * n / ppm for n in sheet.shape)
    print(
        f"{args.out}: {what}, {width_mm:.0f} x {height_mm:.0f} mm {form} at {round(dpi, 1):g} dpi; "
        f"print at 100 % / actual size, then check {check} with a ruler"
    )
    return 0


def read_photo(path):
    """An RGB uint8 photo (PNG, JPEG, ...), or a one-line error naming ``--image``."""
    import cv2

    if not Path(path).is_file():
        raise FileNotFoundError(f"--image {str(path)!r} does not exist")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"--image: {str(path)!r} is not an image OpenCV can read")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_intrinsics(path):
    """The 3 x 3 camera matrix in a YAML or JSON file (``camera_matrix: [[fx, 0, cx],
    [0, fy, cy], [0, 0, 1]]``), or a one-line error naming ``--intrinsics``."""
    from pydrake.common.yaml import yaml_load

    if not Path(path).is_file():
        raise FileNotFoundError(f"--intrinsics {str(path)!r} does not exist")
    try:
        doc = yaml_load(filename=str(path))
    except Exception as err:
        raise ValueError(
            f"--intrinsics: {str(path)!r} is not YAML or JSON ({' '.join(str(err).split())[:120]})"
        ) from None
    if not isinstance(doc, dict) or "camera_matrix" not in doc:
        raise ValueError(f"--intrinsics: {str(path)!r} has no camera_matrix (a 3 x 3 list)")
    return doc["camera_matrix"]


def cmd_calibrate(args) -> int:
    import cv2

    from ..vision.calibration import calibrate, segmentation_overlay
    from ..vision.photo import CarrotColor

    color = CarrotColor(args.hue_min, args.hue_max, args.saturation_min, args.value_min)
    check_outputs(args, files=("out", "overlay"))
    K = read_intrinsics(args.intrinsics) if args.intrinsics else None
    if bool(args.image) == bool(args.from_lcm):
        raise ValueError("calibrate needs exactly one of --image PHOTO and --from-lcm")
    if not args.from_lcm:
        reject(args, ("lcm_url", "save_frame"), "without --from-lcm")
    check_outputs(args, files=("save_frame",))
    if args.from_lcm:
        from ..hardware.messages import grab_color_image
        from .robot_commands import make_lcm

        try:
            rgb = grab_color_image(make_lcm(args.lcm_url), args.channel)
        except TimeoutError as err:
            raise ValueError(f"--from-lcm: {err}; is the camera driver (or pile-drake robot-sim) running?") from None
        if args.save_frame:
            with atomic_path(args.save_frame, suffix=".png") as tmp:
                cv2.imwrite(str(tmp), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    else:
        rgb = read_photo(args.image)
    layout, board = _layout_and_board(args)
    calibration = calibrate(rgb, layout, board, color, camera_matrix=K)
    if args.overlay:
        with atomic_path(args.overlay, suffix=Path(args.overlay).suffix or ".png") as tmp:
            cv2.imwrite(str(tmp), cv2.cvtColor(segmentation_overlay(rgb, calibration), cv2.COLOR_RGB2BGR))
    atomic_write_json(args.out, calibration.to_dict(), allow_nan=False)
    w, h = calibration.image_size
    print(
        f"{args.out}: board homography of a {w}x{h} photo from markers {list(calibration.marker_ids)}; "
        f"reprojection error {calibration.rms_px:.3f} px RMS, {calibration.max_px:.3f} px max"
    )
    return 0


def cmd_plan(args) -> int:
    """The best push for the pile in one photo, as JSON and as an overlay on the photo."""
    import cv2

    from ..loops.photo_plan import overlay, plan_from_photo
    from ..util.files import read_json
    from ..vision.calibration import BoardCalibration

    check_outputs(args, files=("json", "overlay"))
    if args.overlay and Path(args.overlay).suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise ValueError(f"--overlay: {args.overlay!r} must be a .png or .jpg file")
    calibration = BoardCalibration.from_dict(read_json(args.calibration, "--calibration"))
    rgb = read_photo(args.image)
    calibration.check_image(rgb.shape[1], rgb.shape[0])
    plan = plan_from_photo(rgb, calibration, args.model, args.target, args.resolution)
    result = plan.to_dict(args.model, args.target, calibration)
    if args.json:
        atomic_write_json(args.json, result, allow_nan=False)
    if args.overlay:
        with atomic_path(args.overlay, suffix=Path(args.overlay).suffix) as tmp:
            cv2.imwrite(str(tmp), cv2.cvtColor(overlay(rgb, plan, calibration, args.target), cv2.COLOR_RGB2BGR))
    a = result["action"]
    (u0, v0), (u1, v1) = result["push_start_pixel"], result["push_end_pixel"]
    print(
        f"push from ({a['x']:+.3f}, {a['y']:+.3f}) m along {a['theta']:.2f} rad for {a['l']:.2f} m "
        f"(pixels ({u0:.0f}, {v0:.0f}) -> ({u1:.0f}, {v1:.0f})); V {plan.value:.4f} m, predicted "
        f"{plan.predicted_value:.4f} m"
    )
    return 0
