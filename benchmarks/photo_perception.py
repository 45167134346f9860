"""Perception against phone photos the package did not render with its own camera: per
case, how far the board's top is misread, how well the pile image and the carrot mass
match the true footprint, whether ``pile-drake plan`` chooses the push it would choose on
the true pile image, and what one plan costs (seconds and peak memory of the command).

Every photo comes from :mod:`pile_drake.vision.phone_photo` (an oblique phone, barrel
lens, a 3 cm board with the marker sheet under it, real photo textures, JPEG), with exact
truth. Each case is calibrated the way docs/camera.md tells a user to: ``pile-drake
calibrate`` on a photo of the empty board (the camera not yet moved), which is also the
``--empty-board`` photo; then ``pile-drake plan`` on a photo with carrots, as a
separate process (its time and peak RSS measured by the operating system).

The cases that must be refused are run the same way and pass when the command exits 2
with one line and no traceback.

    python benchmarks/photo_perception.py [--quick] [--only NAME ...] [--json out.json] [--markdown table.md]

Takes about 5 minutes (27 cases, three of them at 4032 x 3024); ``--quick`` skips the
4032 x 3024 ones. ``--table-from results.json`` only prints the table of an earlier run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from pile_drake.control.greedy import greedy_action
from pile_drake.foresight.registry import make_model
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.board import Board
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target
from pile_drake.vision.calibration import BoardCalibration
from pile_drake.vision.charuco import CharucoSpec
from pile_drake.vision.phone_photo import render_phone_photo
from pile_drake.vision.phone_photo_charuco import CHARUCO_VIEWS, render_charuco_photo
from pile_drake.vision.phone_photo_scene import CarrotPile, Light, MarkerSetup, PhoneCamera, PhoneScene

CLI = [sys.executable, "-m", "pile_drake.cli"]
BIG = (4032, 3024)


@dataclass
class Case:
    """One photo set-up: the scene of the plan photo (``scene``; the calibration photo is
    the same scene with the board empty and the camera where it was before any move),
    the calibrate flags, and what must happen (None: a plan; else a pattern of the
    one-line refusal)."""

    name: str
    scene: PhoneScene
    calibrate: list = field(default_factory=list)
    refused: str | None = None
    refused_at: str = "plan"  # or "calibrate"
    empty_board: bool = True
    spoil: str | None = None  # what is done to the plan photo's file: truncate, grey, resize


def scene(seed: int, size=(1280, 960), **changes) -> PhoneScene:
    camera = PhoneCamera(image_size=size, **changes.pop("camera", {}))
    return PhoneScene(seed=seed, camera=camera, **changes)


def cases(quick: bool) -> list[Case]:
    out = [
        Case("pale", scene(1)),
        Case("dark walnut", scene(2, wood="dark")),
        Case("pale, x0.5 light", scene(3, light=Light(exposure=0.5))),
        Case("pale, x1.5 light", scene(4, light=Light(exposure=1.5))),
        Case("dark, x0.5 light", scene(5, wood="dark", light=Light(exposure=0.5))),
        Case("dark, x1.5 light", scene(6, wood="dark", light=Light(exposure=1.5))),
        Case("warm light", scene(7, light=Light(white_balance="warm"))),
        Case("cold light", scene(8, light=Light(white_balance="cold"))),
        Case("dim light", scene(9, light=Light(dim=True))),
        Case("camera moved 3 deg", scene(10, camera={"moved_deg": (3.0, 1.5)})),
        Case("motion blur 7 px", scene(11, camera={"motion_blur_px": 7.0, "motion_blur_deg": 30.0})),
        Case("markers on the board", scene(12, markers=MarkerSetup(placement="on_board"))),
        Case("no empty-board photo", scene(13), empty_board=False),
        Case("pile off centre", scene(14, carrots=CarrotPile(center=(0.1, -0.08), spread=0.08))),
        Case("intrinsics given", scene(15), calibrate=["--intrinsics", "{intrinsics}"]),
        Case("intrinsics from calibrate-camera", scene(16), calibrate=["--intrinsics", "{charuco_intrinsics}"]),
        Case(
            "marker turned 90 deg",
            scene(20, markers=MarkerSetup(turned_markers={2: 90})),
            refused="marker 2 is turned",
            refused_at="calibrate",
        ),
        Case(
            "sheet turned 90 deg",
            scene(21, markers=MarkerSetup(sheet_turn_deg=90)),
            refused="the sheet lies turned a quarter turn",
            refused_at="calibrate",
        ),
        Case(
            "sheet turned 180 deg",
            scene(22, markers=MarkerSetup(sheet_turn_deg=180)),
            refused="the sheet lies turned half a turn",
            refused_at="calibrate",
        ),
        Case(
            "wrong --marker-side",
            scene(23),
            calibrate=["--marker-side", "0.05"],
            refused="--marker-side",
            refused_at="calibrate",
        ),
        Case("truncated JPEG", scene(24), spoil="truncate", refused="the JPEG is truncated"),
        Case("greyscale photo", scene(25), spoil="grey", refused="greyscale"),
        Case("photo of another size", scene(26), spoil="resize", refused="recalibrate for this camera mode"),
        Case(
            "camera moved, 3 markers hidden",
            scene(27, camera={"moved_deg": (3.0, 1.5)}, markers=MarkerSetup(hidden_markers=[0, 1, 2])),
            refused="the camera moved",
        ),
    ]
    if not quick:
        out += [
            Case("4032x3024 pale", scene(30, BIG)),
            Case(
                "4032x3024 dark, blur 15 px",
                scene(31, BIG, wood="dark", camera={"motion_blur_px": 15.0, "motion_blur_deg": 30.0}),
            ),
            Case(
                "4032x3024 intrinsics from calibrate-camera",
                scene(32, BIG),
                calibrate=["--intrinsics", "{charuco_intrinsics}"],
            ),
        ]
    return out


def run_cli(argv) -> tuple[int, str, float, float]:
    """Exit code, last stderr line, wall seconds and the child's peak RSS by ``wait4``
    (MB; an upper bound: Linux counts what this process held when it forked the child,
    so the plan's own peak is read from its JSON, ``peak_memory_mb``)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen([*CLI, *argv], stdout=subprocess.DEVNULL, stderr=err, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        stderr = err.read()
    lines = [line for line in stderr.splitlines() if line.strip()]
    if "Traceback" in stderr:
        return 99, stderr[-400:], wall, usage.ru_maxrss / 1024
    return proc.returncode, lines[-1] if lines else "", wall, usage.ru_maxrss / 1024


def write_photo(path: Path, photo) -> None:
    if photo.jpeg_bytes is not None:
        path.with_suffix(".jpg").write_bytes(photo.jpeg_bytes)
    else:
        cv2.imwrite(str(path.with_suffix(".png")), cv2.cvtColor(photo.rgb, cv2.COLOR_RGB2BGR))


def photo_file(folder: Path, name: str, photo) -> Path:
    path = folder / name
    write_photo(path, photo)
    return path.with_suffix(".jpg" if photo.jpeg_bytes is not None else ".png")


def spoil(path: Path, how: str) -> Path:
    if how == "truncate":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
        return path
    image = cv2.imread(str(path))
    out = path.with_name(path.stem + f"_{how}.png")
    if how == "grey":
        cv2.imwrite(str(out), cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    else:
        cv2.imwrite(
            str(out), cv2.resize(image, (image.shape[1] // 2, image.shape[0] // 2), interpolation=cv2.INTER_AREA)
        )
    return out


def charuco_intrinsics(camera: PhoneCamera, seed: int, folder: Path) -> tuple[Path, int, str]:
    """(camera.yaml, exit code, last stderr line) of ``pile-drake calibrate-camera`` on the
    phone's JPEGs of the ChArUco sheet, one from each of ``CHARUCO_VIEWS``."""
    paths = [
        photo_file(folder, f"charuco_{view:02d}", render_charuco_photo(camera, CharucoSpec(), view, seed))
        for view in range(len(CHARUCO_VIEWS))
    ]
    out = folder / "camera.yaml"
    code, line, _, _ = run_cli(["calibrate-camera", "--images", *map(str, paths), "--out", str(out)])
    return out, code, line


def board_error_mm(calibration: BoardCalibration, photo) -> tuple[float, float]:
    """Mean and max distance (mm) between 11 x 11 points of the board's top and where the
    calibration used for the photo reads them, at the pixels the true camera sees them."""
    g = np.linspace(-0.25, 0.25, 11)
    xy = np.array([[x, y] for x in g for y in g])
    seen = calibration.to_board(photo.board_top_pixels(xy), 0.0)
    e = 1000.0 * np.linalg.norm(seen - xy, axis=1)
    return float(e.mean()), float(e.max())


_DECIDER = {}


def decider() -> dict:
    """The model, Lyapunov function and action grid ``plan`` uses by default."""
    if not _DECIDER:
        board = Board()
        lyapunov = LyapunovFunction(make_target("square", board), 32)
        model = make_model("linear", board=board, resolution=32)
        actions = ActionGridSpec().build(board)
        model.prepare(actions, lyapunov)
        _DECIDER.update(model=model, lyapunov=lyapunov, actions=actions)
    return _DECIDER


def true_push(image: np.ndarray) -> np.ndarray:
    """The push ``plan`` would choose on the true pile image (the same model, grid, target)."""
    d = decider()
    return greedy_action(d["model"], image, d["actions"], d["lyapunov"]).action


def regret_percent(truth: np.ndarray, chosen: np.ndarray) -> float:
    """How much higher (%) the model's predicted V of the chosen push is than the best
    push's, both predicted from the true pile image: 0 when the same push is chosen."""
    d = decider()
    scores = d["model"].lyapunov_values(truth, d["actions"], d["lyapunov"])
    k = int(np.argmin(np.abs(d["actions"] - chosen).sum(axis=1)))
    return float(100.0 * (scores[k] / scores.min() - 1.0))


def run_case(case: Case, folder: Path) -> dict:
    empty_scene = dataclasses.replace(
        case.scene,
        carrots=dataclasses.replace(case.scene.carrots, n_carrots=0),
        camera=dataclasses.replace(case.scene.camera, moved_deg=(0.0, 0.0)),
        markers=dataclasses.replace(case.scene.markers, hidden_markers=()),
    )
    empty = render_phone_photo(empty_scene)
    photo = render_phone_photo(case.scene)
    empty_path = photo_file(folder, "empty", empty)
    plan_path = photo_file(folder, "plan", photo)
    if case.spoil:
        plan_path = spoil(plan_path, case.spoil)
    intrinsics = folder / "camera.json"
    intrinsics.write_text(
        json.dumps(
            {
                "camera_matrix": np.asarray(photo.camera_matrix).tolist(),
                "distortion_coefficients": np.asarray(photo.distortion).tolist(),
                "image_width": case.scene.camera.image_size[0],
                "image_height": case.scene.camera.image_size[1],
            }
        )
    )
    flags = [f.replace("{intrinsics}", str(intrinsics)) for f in case.calibrate]
    row = {"case": case.name, "size": "x".join(map(str, case.scene.camera.image_size))}
    if any("{charuco_intrinsics}" in f for f in flags):
        measured, code, line = charuco_intrinsics(case.scene.camera, case.scene.seed, folder)
        if code != 0:
            return row | {"exit": code, "message": line, "stage": "calibrate-camera", "ok": False}
        flags = [f.replace("{charuco_intrinsics}", str(measured)) for f in flags]
    cal = folder / "calibration.json"
    argv = [
        "calibrate",
        "--image",
        str(empty_path),
        "--out",
        str(cal),
        "--marker-height",
        f"{empty.marker_plane_height}",
    ]
    if case.empty_board:
        argv += ["--empty-board", str(empty_path)]
    code, line, _, _ = run_cli(argv + flags)
    if code != 0:
        row.update(exit=code, message=line, stage="calibrate")
        row["ok"] = case.refused is not None and case.refused_at == "calibrate" and code == 2 and case.refused in line
        return row
    out = folder / "plan.json"
    code, line, wall, peak = run_cli(["plan", "--image", str(plan_path), "--calibration", str(cal), "--json", str(out)])
    row.update(exit=code, message=line, stage="plan", wall_s=round(wall, 2), peak_mb=round(peak))
    if code != 0:
        row["ok"] = case.refused is not None and code == 2 and case.refused in line
        return row
    result = json.loads(out.read_text())
    truth = photo.pile_image(32)
    image = np.asarray(result["pile_image"], np.float32)
    used = BoardCalibration.from_dict(json.loads(cal.read_text()))
    if result["camera"]["followed"]:
        used = followed_calibration(used, photo)
    mean_mm, max_mm = board_error_mm(used, photo)
    chosen = np.array([result["action"][k] for k in ("x", "y", "theta", "l")])
    row.update(
        board_mean_mm=round(mean_mm, 2),
        board_max_mm=round(max_mm, 2),
        mad=round(float(np.abs(image - truth).mean()), 4),
        mass_ratio=round(float(image.sum() / truth.sum()), 3),
        same_push=bool(np.allclose(chosen, true_push(truth), atol=1e-9)),
        regret_pct=round(regret_percent(truth, chosen), 2),
        plan_s=result["seconds"],
        peak_mb=result["peak_memory_mb"],
        moved_mm=result["camera"]["moved_mm"],
        intrinsics=used.intrinsics_source,
    )
    row["ok"] = case.refused is None
    return row


def followed_calibration(calibration: BoardCalibration, photo) -> BoardCalibration:
    """The calibration plan used for this photo: the stored one followed on its markers,
    as the command did (the same function on the same pixels)."""
    from pile_drake.vision.camera_following import follow_markers

    followed, _ = follow_markers(calibration, photo.rgb)
    return followed


def markdown(rows: list[dict]) -> str:
    head = "| case | size | board error mean / max (mm) | pile MAD | mass seen / true | same push (regret %) | plan (s, in command) | `plan` wall (s) | peak memory (MB) | result |"
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        if r.get("stage") == "plan" and r["exit"] == 0:
            same = "yes" if r["same_push"] else f"no ({r['regret_pct']:.2f})"
            lines.append(
                f"| {r['case']} | {r['size']} | {r['board_mean_mm']:.2f} / {r['board_max_mm']:.2f} | {r['mad']:.4f} | "
                f"{r['mass_ratio']:.2f} | {same} | {r['plan_s']:.2f} | {r['wall_s']:.2f} | "
                f"{r['peak_mb']} | {'ok' if r['ok'] else 'NOT OK'} |"
            )
        else:
            message = r["message"].replace("|", "/").removeprefix("pile-drake: error: ")
            message = re.sub(r"'/tmp/[^']*/", "'", message)
            if len(message) > 230:
                message = message[:227] + "..."
            lines.append(
                f"| {r['case']} | {r['size']} | - | - | - | - | - | - | - | exit {r['exit']} at {r['stage']}: "
                f"{message} {'(ok)' if r['ok'] else '(NOT OK)'} |"
            )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 4032 x 3024 cases")
    parser.add_argument("--only", nargs="+", help="run only the cases whose name contains one of these")
    parser.add_argument("--json", help="write the rows to this JSON file")
    parser.add_argument("--markdown", help="write the table to this file")
    parser.add_argument("--table-from", help="print the table of an earlier run's --json file and stop")
    args = parser.parse_args()
    if args.table_from:
        print(markdown(json.loads(Path(args.table_from).read_text())["rows"]))
        return 0
    rows = []
    selected = [c for c in cases(args.quick) if not args.only or any(o in c.name for o in args.only)]
    with tempfile.TemporaryDirectory() as tmp:
        for k, case in enumerate(selected):
            folder = Path(tmp) / f"case{k}"
            folder.mkdir()
            t0 = time.perf_counter()
            row = run_case(case, folder)
            rows.append(row)
            print(
                f"[{k + 1}/{len(selected)}] {case.name}: {json.dumps(row)} ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    planned = [r for r in rows if r.get("stage") == "plan" and r["exit"] == 0]
    summary = {
        "cases": len(rows),
        "as_expected": sum(r["ok"] for r in rows),
        "same_push_fraction": round(np.mean([r["same_push"] for r in planned]), 3) if planned else None,
        "worst_regret_pct": max((r["regret_pct"] for r in planned), default=None),
        "worst_board_mean_mm": max((r["board_mean_mm"] for r in planned), default=None),
        "worst_board_max_mm": max((r["board_max_mm"] for r in planned), default=None),
        "worst_mad": max((r["mad"] for r in planned), default=None),
        "mass_ratio_range": [
            min((r["mass_ratio"] for r in planned), default=None),
            max((r["mass_ratio"] for r in planned), default=None),
        ],
    }
    table = markdown(rows)
    print(table)
    print(json.dumps(summary, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "summary": summary}, indent=1) + "\n")
    if args.markdown:
        Path(args.markdown).write_text(table + "\n")
    return 0 if summary["as_expected"] == summary["cases"] else 1


if __name__ == "__main__":
    sys.exit(main())
