"""``pile-drake calibrate-camera``: the camera's intrinsics from photos of the printed
ChArUco sheet (``pile_drake.vision.charuco``), written where ``calibrate --intrinsics``
reads them. OpenCV is imported inside the command, so ``pile-drake --help`` stays
instant."""

from __future__ import annotations

from pathlib import Path

from ..util.files import atomic_path
from .checks import check_outputs

CHARUCO_FLAGS = ("squares_x", "squares_y", "square_length", "marker_length", "dictionary")


def charuco_spec(args):
    """The ``CharucoSpec`` of the ChArUco flags (the defaults for those not given)."""
    from ..vision.charuco import CharucoSpec

    given = {name: getattr(args, name) for name in CHARUCO_FLAGS if getattr(args, name) is not None}
    return CharucoSpec(**given)


def read_photos(paths) -> list:
    """The RGB uint8 photos at ``paths`` (EXIF orientation applied, as every command reads
    a photo), or a one-line error naming ``--images`` and the file."""
    import cv2

    for path in paths:
        if not Path(path).is_file():
            raise FileNotFoundError(f"--images {str(path)!r} does not exist")
    photos = []
    for path in paths:
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise ValueError(f"--images: {str(path)!r} is not an image OpenCV can read")
        photos.append(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
    return photos


def cmd_calibrate_camera(args) -> int:
    """Detect the ChArUco corners in every photo, calibrate, write the intrinsics (and the
    overlays), print the fit and each photo's share in it."""
    import cv2

    from ..vision.charuco import calibrate_intrinsics, draw_view
    from ..vision.intrinsics import SUFFIXES

    if Path(args.out).suffix.lower() not in SUFFIXES:
        raise ValueError(f"--out: {args.out!r} must end in {', '.join(SUFFIXES)}")
    check_outputs(args, files=("out",), folders=("overlay_dir",))
    spec = charuco_spec(args)
    if len(set(args.images)) != len(args.images):
        raise ValueError("--images names a photo twice: each view must be another photo")
    photos = read_photos(args.images)
    intrinsics, reports = calibrate_intrinsics(photos, spec, names=args.images)
    intrinsics.save(args.out)
    if args.overlay_dir:
        folder = Path(args.overlay_dir)
        for k, (photo, report) in enumerate(zip(photos, reports)):
            target = folder / f"{k + 1:02d}_{Path(report.name).stem}.png"
            with atomic_path(target, suffix=".png") as tmp:
                cv2.imwrite(str(tmp), cv2.cvtColor(draw_view(photo, report), cv2.COLOR_RGB2BGR))
    (fx, _, cx), (_, fy, cy) = intrinsics.camera_matrix[:2]
    k1, k2, p1, p2, k3 = intrinsics.distortion
    w, h = intrinsics.image_size
    used = sum(r.used for r in reports)
    print(
        f"{args.out}: {w}x{h} camera from {used} of {len(reports)} photos: fx {fx:.1f} fy {fy:.1f} "
        f"cx {cx:.1f} cy {cy:.1f} px, k1 {k1:+.4f} k2 {k2:+.4f} p1 {p1:+.5f} p2 {p2:+.5f} k3 {k3:+.4f}; "
        f"reprojection error {intrinsics.rms_px:.3f} px RMS"
    )
    for r in reports:
        state = f"{r.rms_px:.3f} px RMS" if r.used else f"not used: {r.problem}"
        print(f"  {r.name}: {len(r.ids)} corners, {state}")
    return 0
