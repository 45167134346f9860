"""``pile-drake markers`` and ``calibrate``: the printed ArUco marker sheet and the
camera-to-board calibration measured from a photo of it (``pile_drake.core.markers``).
OpenCV is imported inside the commands, so ``pile-drake --help`` stays instant."""

from __future__ import annotations

from pathlib import Path

from ..core.files import atomic_path, atomic_write_json
from .checks import check_outputs


def _layout_and_board(args):
    from ..core.board import Board
    from ..core.markers import MarkerLayout

    return MarkerLayout(marker_side=args.marker_side, gap=args.gap), Board(args.board_side)


def cmd_markers(args) -> int:
    import cv2

    from ..core.markers import marker_sheet

    if Path(args.out).suffix.lower() != ".png":
        raise ValueError(f"--out: {args.out!r} must be a .png file")
    check_outputs(args, files=("out",))
    layout, board = _layout_and_board(args)
    sheet = marker_sheet(layout, board, args.pixels_per_metre)
    with atomic_path(args.out, suffix=".png") as tmp:
        if not cv2.imwrite(str(tmp), sheet):
            raise ValueError(f"--out: OpenCV could not write {args.out!r}")
    side_m = sheet.shape[0] / args.pixels_per_metre
    print(f"{args.out}: {sheet.shape[1]}x{sheet.shape[0]} px marker sheet, {side_m:.3f} m square; print it at "
          f"{args.pixels_per_metre * 0.0254:.1f} dpi (100 % scale) so a marker is {layout.marker_side * 1000:g} mm wide")
    return 0


def cmd_calibrate(args) -> int:
    import cv2

    from ..core.markers import calibrate

    image_path = Path(args.image)
    if not image_path.is_file():
        raise FileNotFoundError(f"--image {args.image!r} does not exist")
    check_outputs(args, files=("out",))
    image = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"--image: {args.image!r} is not an image OpenCV can read")
    layout, board = _layout_and_board(args)
    calibration = calibrate(cv2.cvtColor(image, cv2.COLOR_BGR2RGB), layout, board)
    atomic_write_json(args.out, calibration.to_dict(), allow_nan=False)
    w, h = calibration.image_size
    print(f"{args.out}: board homography of a {w}x{h} photo from markers {list(calibration.marker_ids)}; "
          f"reprojection error {calibration.rms_px:.3f} px RMS, {calibration.max_px:.3f} px max")
    return 0
