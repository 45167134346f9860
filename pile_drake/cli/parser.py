"""The ``pile-drake`` command line: every subcommand and its flags. The lists of choices
come from the modules that own them, so the help never falls behind the code."""

from __future__ import annotations

import argparse

from ..data.collect import KINDS
from ..foresight.registry import DVF_MODELS, MODEL_NAMES, ORACLE_PROPOSALS
from ..foresight.switched_linear.fit import SUPPORTS
from ..foresight.switched_linear.lstsq import METHODS
from ..pile.params import PLANTS
from ..scenario import CAMERAS, ClosedLoopScenario
from .camera_commands import cmd_calibrate, cmd_markers, cmd_plan
from .intrinsics_commands import cmd_calibrate_camera
from .loop_commands import cmd_demo, cmd_report, cmd_run, cmd_sweep
from .model_commands import cmd_collect, cmd_evaluate, cmd_fit, cmd_inspect, cmd_train
from .robot_commands import cmd_robot_sim

DESCRIPTION = """Linear visual foresight for object-pile manipulation, in Drake: run the
Lyapunov-greedy closed loop with any foresight model, collect data, fit and train models,
evaluate them, and regenerate the reproduction report."""


def bounded_int(lo: int, hi: int):
    """An argparse type: an integer in [lo, hi], else argparse's one-line error (exit 2)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} is not in [{lo}, {hi}]")
        return value

    return parse


def bounded_float(lo: float, hi: float):
    """An argparse type: a number in [lo, hi], else argparse's one-line error (exit 2)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value:g} is not in [{lo:g}, {hi:g}]")
        return value

    return parse


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{value} is not a positive finite number")
    return value


WORKERS = bounded_int(1, 512)


def _add_executor_args(parser, what: str) -> None:
    parser.add_argument("--workers", type=WORKERS, default=1, help="local worker processes")
    parser.add_argument(
        "--ray-address", help=f"{what} on Ray: 'auto' (running cluster), 'local' (start one) or an address"
    )


def _add_partial_arg(parser) -> None:
    parser.add_argument(
        "--partial",
        action="store_true",
        help="read a dataset whose collection has not finished: use the chunks written so far",
    )


def _add_marker_args(parser) -> None:
    from ..vision.marker_layout import MarkerLayout

    layout = MarkerLayout()
    # Bounds of real cutting boards and printable markers: a 100 m board's sheet at 200 dpi
    # was a 580 GB array, a 0.1 mm marker an OpenCV assertion.
    parser.add_argument("--board-side", type=bounded_float(0.1, 2.0), default=0.5, help="board side (m; default 0.5)")
    parser.add_argument(
        "--marker-side",
        type=bounded_float(0.005, 0.5),
        default=layout.marker_side,
        help=f"edge of a marker's black square (m; default {layout.marker_side:g})",
    )
    parser.add_argument(
        "--gap",
        type=bounded_float(0.0, 0.5),
        default=layout.gap,
        help=f"gap between the board's edge and each marker (m; default {layout.gap:g}, clear of a 2 cm rim)",
    )


TARGET_FILL_HELP = (
    "size the target (a built-in shape) so that the pile's carrots cover this fraction of its area, "
    "e.g. 0.6: 200 carrots do not fit in the default square"
)
HORIZON_HELP = "pushes the controller plans ahead (default 1: the paper's greedy step)"
BEAM_HELP = "with --horizon above 1, the plans kept at each depth (default 4; refused with horizon 1)"
ACCEPT_COST_HELP = (
    "run work that is refused otherwise: an estimate above an hour, or a plan scoring more than "
    "10 million candidate pushes per decision (the estimate is printed either way)"
)
ADAPT_HELP = "the switched-linear model learns from every push it executes (online adaptation)"


def _add_run(sub) -> None:
    """``pile-drake run``."""
    run = sub.add_parser("run", help="run the closed loop and report per-push figures")
    run.add_argument("--scenario", help="scenario YAML (fields of ClosedLoopScenario); flags override it")
    run.add_argument(
        "--model",
        choices=MODEL_NAMES,
        help=f"foresight model: {', '.join(MODEL_NAMES)} (default {ClosedLoopScenario().model}; "
        "linear, object-centric and the DVF models are the shipped trained files)",
    )
    run.add_argument("--model-path", help="file of a learned model (default: the shipped one)")
    run.add_argument("--target", help="square, circle, pentagon, L, ring, or a mask image path")
    run.add_argument("--carrots", type=int, help="number of carrot pieces (default 100)")
    run.add_argument("--target-fill", type=float, help=TARGET_FILL_HELP)
    run.add_argument("--horizon", type=int, help=HORIZON_HELP)
    run.add_argument("--beam", type=int, help=BEAM_HELP)
    run.add_argument("--adapt", action="store_const", const=True, help=ADAPT_HELP)
    run.add_argument("--accept-cost", action="store_true", help=ACCEPT_COST_HELP)
    run.add_argument("--pushes", type=int, help="number of pushes (default 30)")
    run.add_argument("--seed", type=int, help="pile seed (default 0)")
    run.add_argument("--resolution", type=int, help="image resolution N (default 32)")
    run.add_argument("--norm", help="distance p-norm: 1, 2 or inf (default 2)")
    run.add_argument("--oracle-subset", type=int, help="max candidate pushes the oracle simulates per step")
    run.add_argument(
        "--oracle-proposal",
        choices=ORACLE_PROPOSALS,
        help="which candidates the oracle simulates: those this shipped model predicts best, random, "
        "or auto (default: linear where a shipped model fits the board and resolution)",
    )
    run.add_argument(
        "--arm", action="store_true", help="the iiwa arm executes the pushes (push period 6 s; see docs/arm.md)"
    )
    run.add_argument(
        "--camera",
        choices=CAMERAS,
        help="pile image from the raster camera (default) or a rendered RGB camera + colour threshold",
    )
    run.add_argument(
        "--plant",
        choices=PLANTS,
        help="the pile's physics: pymunk (default, the paper's 2D pile) or multibody (the pieces as free "
        "bodies in Drake's contact physics; docs/multibody.md)",
    )
    run.add_argument("--json", help="write the run's figures to this JSON file")
    run.add_argument("--images", help="write the image sequence to this PNG")
    run.add_argument("--plot", help="write the descent curve to this PNG")
    run.add_argument("--meshcat", action="store_true", help="show the loop in Meshcat (prints the URL)")
    run.add_argument("--record", help="record the run to this self-contained HTML replay (implies --meshcat)")
    run.add_argument(
        "--interactive",
        action="store_true",
        help="pause before every push for the Meshcat controls (step, run, stop, action sliders)",
    )
    run.add_argument("--keep-open", action="store_true", help="keep Meshcat serving after the run, until Ctrl+C")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument(
        "--hardware",
        choices=["lcm"],
        help="drive a robot and a camera over LCM (a real iiwa, or pile-drake robot-sim) instead of "
        "simulating the loop; needs --calibration (docs/hardware.md)",
    )
    run.add_argument(
        "--lcm-url",
        help="LCM URL with --hardware lcm, e.g. udpm://239.255.76.67:7667?ttl=0 "
        "(default $LCM_DEFAULT_URL or LCM's default)",
    )
    run.add_argument("--calibration", help="the camera's calibration with --hardware lcm (pile-drake calibrate --out)")
    run.add_argument(
        "--status-timeout",
        type=positive_float,
        default=0.1,
        help="with --hardware lcm: stop when no robot status came for this long (s; default 0.1)",
    )
    run.add_argument(
        "--command-timeout",
        type=positive_float,
        default=0.05,
        help="with --hardware lcm: stop when the command stream itself left this long between two "
        "commands (s; default 0.05)",
    )
    run.add_argument(
        "--image-timeout",
        type=positive_float,
        default=2.0,
        help="with --hardware lcm: stop when no camera image came for this long (s; default 2)",
    )
    run.set_defaults(func=cmd_run)


def _add_collect(sub) -> None:
    """``pile-drake collect``."""
    col = sub.add_parser("collect", help="collect (image, action, image) pairs into a zarr store")
    col.add_argument(
        "--kind",
        choices=KINDS,
        required=True,
        help="push-frame: per push-length bin, aimed at the pile; random: uniform over the grid",
    )
    col.add_argument("--samples", type=int, required=True, help="pairs to collect (the paper: 1,000 per push length)")
    col.add_argument(
        "--seed", type=int, default=0, help="collection seed: sample i depends on (seed, i) only (default 0)"
    )
    col.add_argument("--out", required=True, help="zarr store path (resumed if it exists with the same arguments)")
    _add_executor_args(col, "collect")
    col.add_argument("--resolution", type=int, default=32, help="image resolution N (default 32)")
    col.add_argument("--chunk", type=int, default=50, help="samples per chunk (the unit of writing and resuming)")
    col.add_argument("--carrots", help="piece count range, e.g. 30-200 (the default)")
    col.add_argument("--plant", choices=PLANTS, default="pymunk", help="the pile's physics (default pymunk)")
    col.add_argument("--no-progress", action="store_true", help="no progress bar")
    col.set_defaults(func=cmd_collect)


def _add_fit(sub) -> None:
    """``pile-drake fit``."""
    fit = sub.add_parser("fit", help="fit a switched-linear model on a push-frame dataset")
    fit.add_argument("--data", required=True, help="push-frame zarr store (pile-drake collect --kind push-frame)")
    fit.add_argument("--method", default="nnls", choices=METHODS, help="least-squares family (default nnls)")
    fit.add_argument("--out", required=True, help="model path (.npz; a .json sidecar is written beside it)")
    fit.add_argument("--test", help="random-action zarr store to record the model's test error in its metadata")
    fit.add_argument(
        "--support",
        choices=SUPPORTS,
        help="nnls row support: local (default for nnls: the push-frame neighbourhood a pixel's mass "
        "can come from) or full (every entry, as in the paper; the only choice for other methods)",
    )
    _add_executor_args(fit, "fit the rows")
    _add_partial_arg(fit)
    fit.add_argument("--no-progress", action="store_true", help="no progress bar")
    fit.set_defaults(func=cmd_fit)


def _add_evaluate(sub) -> None:
    """``pile-drake evaluate``."""
    ev = sub.add_parser("evaluate", help="prediction error of models, or the least-squares comparison")
    ev.add_argument(
        "what",
        choices=["prediction", "lstsq"],
        help="prediction: each model's one-step error on --test; lstsq: the paper's four least-squares fits",
    )
    ev.add_argument(
        "--models",
        help="comma-separated model names (prediction; default identity,linear): any of "
        f"{', '.join(m for m in MODEL_NAMES if m != 'oracle')}",
    )
    ev.add_argument("--test", help="random-action zarr store (prediction)")
    ev.add_argument("--data", help="push-frame zarr store (lstsq)")
    ev.add_argument("--length", type=float, help="push length whose pairs are compared (lstsq; default the middle bin)")
    ev.add_argument("--train", type=bounded_int(1, 10**7), help="training pairs (lstsq; default 800)")
    ev.add_argument("--test-pairs", type=bounded_int(1, 10**7), help="test pairs (lstsq; default 200)")
    ev.add_argument("--seed", type=bounded_int(0, 2**63 - 1), help="seed of the train/test split (lstsq; default 0)")
    ev.add_argument("--workers", type=WORKERS, default=1, help="local worker processes for the fits (lstsq)")
    ev.add_argument("--plot", help="bar chart PNG (lstsq)")
    ev.add_argument("--json", help="write the errors to this JSON file")
    _add_partial_arg(ev)
    ev.add_argument("--no-progress", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evaluate)


def _add_inspect(sub) -> None:
    """``pile-drake inspect``."""
    ins = sub.add_parser("inspect", help="figures of a model's internals")
    ins.add_argument(
        "what", choices=["kernels"], help="kernels: the switched-linear model's kernels, one figure per push length"
    )
    ins.add_argument("--model-path", help="switched-linear .npz (default: the shipped model)")
    ins.add_argument("--bin", type=bounded_int(0, 99), help="push-length bin (default: all)")
    ins.add_argument("--out", default="kernels", help="output folder")
    ins.set_defaults(func=cmd_inspect)


def _add_train(sub) -> None:
    """``pile-drake train``."""
    tr = sub.add_parser("train", help="train DVF-Original or DVF-Affine (resumable)")
    tr.add_argument("kind", choices=DVF_MODELS, help="the network to train")
    tr.add_argument("--data", required=True, help="random-action store (dvf-original) or push-frame store (dvf-affine)")
    tr.add_argument("--out", required=True, help="model path (no suffix); checkpoints go to <out>.ckpt/")
    tr.add_argument("--epochs", type=bounded_int(1, 100_000), default=500, help="epochs per round (the paper: 500)")
    tr.add_argument(
        "--restarts",
        type=bounded_int(1, 100),
        default=2,
        help="rounds, each restarting the StepLR schedule (the paper: 2)",
    )
    tr.add_argument("--lr", type=positive_float, default=0.01, help="Adam's learning rate (the paper: 0.01)")
    tr.add_argument(
        "--step",
        type=bounded_int(1, 100_000),
        default=100,
        help="StepLR: multiply the rate by 0.1 every this many epochs",
    )
    tr.add_argument("--batch-size", type=bounded_int(1, 65536), default=64, help="pairs per step (default 64)")
    tr.add_argument(
        "--seed", type=bounded_int(0, 2**63 - 1), default=0, help="initial weights, split and batch order (default 0)"
    )
    tr.add_argument("--max-samples", type=bounded_int(2, 10**8), help="use only the first N pairs")
    tr.add_argument("--threads", type=bounded_int(1, 1024), help="torch CPU threads")
    tr.add_argument("--half", action="store_true", help="store the final weights as float16 (half the size)")
    _add_partial_arg(tr)
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.set_defaults(func=cmd_train)


def _add_sweep(sub) -> None:
    """``pile-drake sweep``."""
    sw = sub.add_parser("sweep", help="closed loops over models x targets x seeds, in parallel (local pool or Ray)")
    sw.add_argument("--models", default="linear", help=f"comma-separated, of {', '.join(MODEL_NAMES)} (default linear)")
    sw.add_argument("--targets", default="square", help="comma-separated shapes or mask images (default square)")
    sw.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,3,5")
    sw.add_argument("--pushes", type=int, default=30, help="pushes per run (default 30)")
    sw.add_argument("--carrots", type=int, default=100, help="number of carrot pieces (default 100)")
    sw.add_argument("--target-fill", type=float, default=0.0, help=TARGET_FILL_HELP)
    sw.add_argument("--horizon", type=int, default=1, help=HORIZON_HELP)
    sw.add_argument("--beam", type=int, help=BEAM_HELP)  # None: not given, BeamSearch's default
    sw.add_argument("--adapt", action="store_true", help=ADAPT_HELP)
    sw.add_argument("--resolution", type=int, default=32, help="image resolution N (default 32)")
    sw.add_argument("--model-path", help="a learned model's file (default: the shipped one)")
    sw.add_argument("--plant", choices=PLANTS, default="pymunk", help="the pile's physics (default pymunk)")
    sw.add_argument("--camera", choices=CAMERAS, default="raster", help="the pile image's camera (default raster)")
    _add_executor_args(sw, "run")
    sw.add_argument("--accept-cost", action="store_true", help=ACCEPT_COST_HELP)
    sw.add_argument("--json", help="write the summary and every run to this JSON file")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.set_defaults(func=cmd_sweep)


def _add_demo(sub) -> None:
    """``pile-drake demo``."""
    demo = sub.add_parser("demo", help="the main job: the closed loop in Meshcat, demo.html and figures in --out")
    demo.add_argument("--out", default="demo_out", help="output folder (default demo_out)")
    demo.add_argument("--seed", type=int, default=0, help="pile seed (default 0)")
    demo.add_argument("--carrots", type=int, default=100, help="number of carrot pieces (default 100)")
    demo.add_argument("--pushes", type=int, default=30, help="pushes per run (default 30)")
    demo.add_argument(
        "--model",
        default="linear",
        choices=MODEL_NAMES,
        help=f"foresight model: {', '.join(MODEL_NAMES)} (default linear, the shipped switched-linear one)",
    )
    demo.add_argument("--target", default="square", help="square (default), circle, pentagon, L, ring, or a mask image")
    demo.add_argument("--interactive", action="store_true", help="pause before every push for the Meshcat controls")
    demo.add_argument("--keep-open", action="store_true", help="keep Meshcat serving after the run, until Ctrl+C")
    demo.set_defaults(func=cmd_demo)


def _add_report(sub) -> None:
    """``pile-drake report``."""
    rep = sub.add_parser("report", help="regenerate docs/results.md: the paper's tables and figures, and more")
    rep.add_argument("--quick", action="store_true", help="the reduced run (under 30 minutes on 2 cores)")
    rep.add_argument(
        "--out",
        help="folder of results.md and results/ (default docs; with --render, the folder above the given results/)",
    )
    rep.add_argument("--work", help="datasets and refitted models (default report_work)")
    rep.add_argument("--workers", type=WORKERS, help="local worker processes (default 2)")
    rep.add_argument(
        "--ray-address",
        help="run every closed loop on Ray: 'auto' (running cluster), 'local' (start one) or an address; "
        "the workers need no disk of this machine (docs/cluster.md)",
    )
    rep.add_argument(
        "--section",
        help="run only this section (transfer, planning, adaptation) and add it to the "
        "last complete report's results/results.json and results.md",
    )
    rep.add_argument(
        "--train",
        help="models to train on this run's data and evaluate instead of the shipped ones: "
        "a comma list of linear, object-centric, dvf-affine, dvf-original, or all "
        "(DVF: hours on 2 cores in the full run)",
    )
    rep.add_argument(
        "--render",
        metavar="RESULTS_JSON",
        help="only rewrite results.md from a run's results/results.json (no experiment is rerun)",
    )
    rep.add_argument(
        "--plan",
        action="store_true",
        help="only print the cost model's plan: each section's tasks, CPU time and wall time on these workers "
        "and on 8 and 64 CPUs (nothing is run or written)",
    )
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep.set_defaults(func=cmd_report)


def _add_charuco_args(parser, defaults: bool = True) -> None:
    """The ChArUco board's flags (``CharucoSpec``); without ``defaults`` they default to None,
    so that a command can tell whether they were given."""
    from ..vision.charuco import CharucoSpec
    from ..vision.marker_layout import DICTIONARIES

    spec = CharucoSpec()
    for name, kind, text in (
        ("squares-x", int, "chessboard squares along the board's long side"),
        ("squares-y", int, "chessboard squares along its short side"),
        ("square-length", positive_float, "a square's side (m)"),
        ("marker-length", positive_float, "the side of the ArUco marker in each white square (m)"),
    ):
        default = getattr(spec, name.replace("-", "_"))
        parser.add_argument(
            f"--{name}", type=kind, default=default if defaults else None, help=f"ChArUco: {text}; default {default:g}"
        )
    parser.add_argument(
        "--dictionary",
        choices=DICTIONARIES,
        default=spec.dictionary if defaults else None,
        metavar="DICT",
        help=f"ChArUco: the markers' ArUco dictionary (default {spec.dictionary}: not the board markers' DICT_4X4_50)",
    )


def _add_markers(sub) -> None:
    """``pile-drake markers``."""
    from ..vision.sheet_files import PAPERS

    mk = sub.add_parser(
        "markers", help="write the printable sheet of the four ArUco board markers, or a ChArUco sheet (PNG or PDF)"
    )
    mk.add_argument(
        "--out", required=True, help="the sheet: .png (with its dpi) or .pdf (a page of the sheet's true size)"
    )
    scale = mk.add_mutually_exclusive_group()
    scale.add_argument("--dpi", type=bounded_float(50, 600), help="printing resolution in dots per inch (default 200)")
    scale.add_argument(
        "--pixels-per-metre", type=bounded_int(100, 20000), help="sheet scale in pixels per metre, instead of --dpi"
    )
    mk.add_argument(
        "--tiles",
        choices=sorted(PAPERS),
        help="with a .pdf --out: the sheet cut into pages of this paper, with overlaps and alignment marks",
    )
    mk.add_argument(
        "--charuco",
        action="store_true",
        help="the ChArUco sheet for pile-drake calibrate-camera instead (A4 landscape at the defaults)",
    )
    _add_marker_args(mk)
    _add_charuco_args(mk, defaults=False)
    mk.set_defaults(func=cmd_markers)


def _add_calibrate_camera(sub) -> None:
    """``pile-drake calibrate-camera``."""
    cc = sub.add_parser(
        "calibrate-camera",
        help="measure the camera's intrinsics (focal lengths, centre, lens distortion) from photos of the ChArUco sheet",
    )
    cc.add_argument(
        "--images",
        nargs="+",
        required=True,
        metavar="PHOTO",
        help="three or more photos of the printed ChArUco sheet (pile-drake markers --charuco), one camera, one size",
    )
    cc.add_argument("--out", required=True, help="the intrinsics: .yaml/.yml/.xml (OpenCV's layout) or .json")
    cc.add_argument("--overlay-dir", help="write each photo with the corners found and reprojected here (PNG)")
    _add_charuco_args(cc)
    cc.set_defaults(func=cmd_calibrate_camera)


def _add_calibrate(sub) -> None:
    """``pile-drake calibrate``."""
    cal = sub.add_parser("calibrate", help="measure the camera-to-board homography from a photo of the four markers")
    cal.add_argument("--image", help="photo (PNG, JPEG, ...) showing all four board markers")
    cal.add_argument(
        "--from-lcm", action="store_true", help="take the photo from the next camera image over LCM instead of --image"
    )
    cal.add_argument("--lcm-url", help="LCM URL with --from-lcm (default $LCM_DEFAULT_URL or LCM's default)")
    cal.add_argument("--channel", default="PILE_CAMERA", help="camera channel with --from-lcm (default PILE_CAMERA)")
    cal.add_argument("--save-frame", help="with --from-lcm: also write the photo used to this PNG")
    cal.add_argument("--out", required=True, help="calibration JSON path")
    cal.add_argument("--overlay", help="write the photo with the board outline and the pixels seen as carrot (PNG)")
    cal.add_argument(
        "--intrinsics",
        help="the camera's intrinsics (pile-drake calibrate-camera, or any YAML/JSON with camera_matrix and "
        "distortion coefficients): the lens is undistorted and the board's pose measured; without, the focal "
        "length is estimated from the markers",
    )
    cal.add_argument(
        "--marker-height",
        type=bounded_float(-0.5, 0.5),
        default=0.0,
        help="height (m) of the markers' plane above the board's top: negative when the sheet lies under the "
        "board (-0.03 under a 3 cm board), 0 for markers stuck on the board (default 0)",
    )
    cal.add_argument(
        "--carrot-height",
        type=bounded_float(0.0, 0.2),
        default=0.015,
        help="height (m) of the carrots' top faces above the board (default 0.015)",
    )
    cal.add_argument(
        "--empty-board",
        help="a photo of the empty board from the same camera: the board's own colour, so that no part of it "
        "passes as carrot (recommended for dark or coloured boards)",
    )
    cal.add_argument(
        "--robot-side",
        choices=("bottom", "top", "left", "right", "any"),
        default="bottom",
        help="the image edge nearest to the robot (default bottom); a sheet whose ROBOT SIDE arrow points "
        "elsewhere is refused (any: not checked)",
    )
    cal.add_argument(
        "--turned-sheet",
        choices=("refuse", "correct"),
        default="refuse",
        help="a sheet laid turned: refuse it (default), or correct the board frame to --robot-side",
    )
    cal.add_argument(
        "--max-rms-px",
        type=positive_float,
        help="the markers' reprojection error refused (px RMS; default 0.001 x the image diagonal, at least 1)",
    )
    _add_marker_args(cal)
    cal.set_defaults(func=cmd_calibrate)


def _add_robot_sim(sub) -> None:
    """``pile-drake robot-sim``."""
    rs = sub.add_parser(
        "robot-sim",
        help="the simulated robot over LCM, in its own process: the iiwa behind its "
        "driver's messages, the pile, the camera (docs/hardware.md)",
    )
    rs.add_argument("--lcm-url", help="LCM URL (default $LCM_DEFAULT_URL or LCM's default)")
    rs.add_argument("--seed", type=int, help="pile seed (default 0)")
    rs.add_argument("--carrots", type=int, help="number of carrot pieces (default 100)")
    rs.add_argument(
        "--realtime",
        type=float,
        default=1.0,
        help="target real-time rate (default 1); 0 runs in lock-step with the controller, as fast as it answers",
    )
    rs.add_argument("--duration", type=float, help="simulated seconds to run (default: until Ctrl+C)")
    rs.add_argument(
        "--camera-period", type=positive_float, default=0.5, help="seconds between camera images (default 0.5)"
    )
    rs.add_argument("--scenario", help="arm scenario YAML (pile, pusher: !Iiwa {...}, camera: !RenderedCamera {...})")
    rs.set_defaults(func=cmd_robot_sim)


def _add_plan(sub) -> None:
    """``pile-drake plan``."""
    plan = sub.add_parser("plan", help="the best push for the pile in one photo (JSON, and the photo with it drawn)")
    plan.add_argument(
        "--image", required=True, help="photo (PNG, JPEG, ...) of the board, taken by the calibrated camera"
    )
    plan.add_argument("--calibration", required=True, help="the camera's calibration (pile-drake calibrate --out)")
    plan.add_argument(
        "--model",
        default="linear",
        choices=[m for m in MODEL_NAMES if m != "oracle"],
        help="foresight model (default linear, the shipped switched-linear one)",
    )
    plan.add_argument("--target", default="square", help="square, circle, pentagon, L, ring, or a mask image path")
    plan.add_argument("--resolution", type=bounded_int(8, 256), default=32, help="pile image size N (default 32)")
    plan.add_argument("--json", help="write the push, the pile image and the prediction to this JSON file")
    plan.add_argument("--overlay", help="write the photo with the target and the push drawn on it (PNG/JPEG)")
    plan.add_argument(
        "--max-camera-motion",
        type=positive_float,
        default=5.0,
        help="mm the camera may have moved since calibration when too few markers are visible to follow it "
        "(default 5); with two or more markers in view the camera is followed",
    )
    plan.set_defaults(func=cmd_plan)


COMMANDS = (
    _add_run,
    _add_collect,
    _add_fit,
    _add_evaluate,
    _add_inspect,
    _add_train,
    _add_sweep,
    _add_demo,
    _add_report,
    _add_markers,
    _add_calibrate_camera,
    _add_calibrate,
    _add_robot_sim,
    _add_plan,
)  # the order of ``pile-drake --help``


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser with its errors on one line (the usage block only with
    ``--help``), still exit 2: a user reads the one thing that was wrong."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``pile-drake`` parser: one sub-command per function of :data:`COMMANDS`."""
    from importlib.metadata import PackageNotFoundError, version

    parser = OneLineParser(prog="pile-drake", description=DESCRIPTION)
    try:
        release = version("pile-drake")
    except PackageNotFoundError:  # run from a source tree that was never installed
        release = "unknown (not installed)"
    parser.add_argument("--version", action="version", version=f"pile-drake {release}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for add in COMMANDS:
        add(sub)
    return parser
