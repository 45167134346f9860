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


def read_photo(path, what: str = "--image"):
    """An RGB uint8 photo (PNG, JPEG, ...), or a one-line error naming ``what``: a file
    that is missing, truncated or corrupt, or not an image (:func:`pile_drake.vision.photo_file.read_photo_file`)."""
    from ..vision.photo_file import read_photo_file

    return read_photo_file(path, what)


def _write_rgb(path, rgb) -> None:
    import cv2

    with atomic_path(path, suffix=Path(path).suffix or ".png") as tmp:
        if not cv2.imwrite(str(tmp), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
            raise ValueError(f"OpenCV could not write {str(path)!r}")


def cmd_calibrate(args) -> int:
    from ..vision.calibration import CalibrationError, calibrate
    from ..vision.intrinsics import load_intrinsics
    from ..vision.overlays import calibration_overlay
    from ..vision.pile_perception import PhotoPerception

    if bool(args.image) == bool(args.from_lcm):
        raise ValueError("calibrate needs exactly one of --image PHOTO and --from-lcm")
    if not args.from_lcm:
        reject(args, ("lcm_url", "save_frame"), "without --from-lcm")
    check_outputs(args, files=("out", "overlay", "save_frame"))
    intrinsics = load_intrinsics(args.intrinsics, "--intrinsics") if args.intrinsics else None
    if args.from_lcm:
        from ..hardware.messages import grab_color_image
        from .robot_commands import make_lcm

        try:
            rgb = grab_color_image(make_lcm(args.lcm_url), args.channel)
        except TimeoutError as err:
            raise ValueError(f"--from-lcm: {err}; is the camera driver (or pile-drake robot-sim) running?") from None
        if args.save_frame:
            _write_rgb(args.save_frame, rgb)
    else:
        rgb = read_photo(args.image)
    empty = read_photo(args.empty_board, "--empty-board") if args.empty_board else None
    layout, board = _layout_and_board(args)
    try:
        calibration = calibrate(
            rgb,
            layout,
            board,
            intrinsics=intrinsics,
            carrot_height=args.carrot_height,
            marker_height=args.marker_height,
            robot_side=args.robot_side,
            max_rms_px=args.max_rms_px,
            turned_sheet=args.turned_sheet,
        )
    except CalibrationError as err:
        if args.overlay:  # what was found, to see why
            _write_rgb(args.overlay, calibration_overlay(rgb, None, err.found, lines=["calibration refused"]))
        raise
    if empty is not None:
        from ..vision.background import with_background

        calibration = with_background(calibration, empty)
    perceived = PhotoPerception(calibration, follow=False).perceive(rgb)
    if args.overlay:
        _write_rgb(
            args.overlay,
            calibration_overlay(
                rgb,
                found=calibration_markers(calibration, rgb),
                perceived=perceived,
                lines=[f"markers {calibration.rms_px:.2f} px RMS", f"carrot mass {perceived.image.sum():.1f} px"],
            ),
        )
    atomic_write_json(args.out, calibration.to_dict(), allow_nan=False)
    w, h = calibration.image_size
    print(
        f"{args.out}: board planes of a {w}x{h} photo from markers {list(calibration.marker_ids)}; "
        f"reprojection error {calibration.rms_px:.3f} px RMS, {calibration.max_px:.3f} px max; "
        f"{describe_intrinsics(calibration)}"
    )
    return 0


def calibration_markers(calibration, rgb) -> dict:
    from ..vision.marker_detection import find_markers

    return find_markers(rgb, calibration.layout)


def describe_intrinsics(calibration) -> str:
    """One clause on where the lens came from and what its uncertainty costs in mm."""
    source = calibration.intrinsics_source
    if source == "given":
        return "intrinsics given"
    if source == "none" or calibration.camera_matrix is None:
        return "one plane only (an older calibration)"
    f, std = calibration.camera_matrix[0, 0], calibration.focal_std_px
    if source == "estimated":
        k1 = 0.0 if calibration.distortion is None else calibration.distortion[0]
        how = f"focal length {f:.0f} +- {std:.0f} px and lens distortion k1 {k1:+.3f} measured on the markers"
    elif source == "homography":
        how = f"focal length {f:.0f} +- {std:.0f} px from the markers' plane (no lens distortion seen)"
    else:
        how = f"focal length {f:.0f} px assumed (the view is too straight to measure it)"
    return (
        f"{how}; board points uncertain by {calibration.board_uncertainty_mm:.1f} mm "
        f"(pass --intrinsics from pile-drake calibrate-camera to remove it)"
    )


def cmd_plan(args) -> int:
    """The best push for the pile in one photo, as JSON and as an overlay on the photo."""
    import time

    from ..loops.photo_plan import overlay, plan_from_photo
    from ..util.files import read_json
    from ..vision.calibration import BoardCalibration

    started = time.perf_counter()
    check_outputs(args, files=("json", "overlay"))
    if args.overlay and Path(args.overlay).suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise ValueError(f"--overlay: {args.overlay!r} must be a .png or .jpg file")
    calibration = BoardCalibration.from_dict(read_json(args.calibration, "--calibration"))
    rgb = read_photo(args.image)
    calibration.check_image(rgb.shape[1], rgb.shape[0])
    plan = plan_from_photo(
        rgb, calibration, args.model, args.target, args.resolution, max_motion_mm=args.max_camera_motion
    )
    result = plan.to_dict(args.model, args.target)
    if args.overlay:
        _write_rgb(args.overlay, overlay(rgb, plan, args.target))
    from ..util.resources import peak_memory_mb

    result["seconds"] = round(time.perf_counter() - started, 3)
    peak = peak_memory_mb()
    result["peak_memory_mb"] = None if peak is None else round(peak, 1)
    if args.json:
        atomic_write_json(args.json, result, allow_nan=False)
    a = result["action"]
    (u0, v0), (u1, v1) = result["push_start_pixel"], result["push_end_pixel"]
    print(
        f"push from ({a['x']:+.3f}, {a['y']:+.3f}) m along {a['theta']:.2f} rad for {a['l']:.2f} m "
        f"(pixels ({u0:.0f}, {v0:.0f}) -> ({u1:.0f}, {v1:.0f})); V {plan.value:.4f} m, predicted "
        f"{plan.predicted_value:.4f} m; {plan.perceived.camera.summary()}; {result['seconds']:.2f} s"
    )
    return 0
