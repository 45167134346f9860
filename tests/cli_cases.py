"""Bad input and faults given to ``pile-drake``, each with the exit code and the message it
must give (one line, before any work, nothing written). Shared by tests/test_cli_errors.py
(in process) and benchmarks/bad_input_table.py (real processes, printed as a table).

``{x}`` in a command stands for a file that :func:`make_files` prepares in a folder.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

# (what is wrong, command, exit code, a regular expression the message must match)
CASES = [
    # closed loop: values
    ("unknown target", "run --target hexagon --pushes 1", 2, "unknown target 'hexagon'"),
    ("no carrots", "run --carrots 0 --pushes 1", 2, r"--carrots must be in \[1, 2000\], got 0"),
    ("norm 3", "run --norm 3 --pushes 1", 2, "norm must be 1, 2 or inf"),
    (
        "resolution beyond memory",
        "run --model identity --resolution 10000 --pushes 1",
        2,
        r"10000x10000 identity run .* needs about \d+\.\d GB of memory \(rasteriser",
    ),
    ("linear model beyond memory", "run --resolution 256 --pushes 1", 2, r"needs about \d+\.\d GB .*push-frame"),
    ("negative pushes", "run --pushes -1", 2, r"pushes must be in \[0, 100000\]"),
    ("a million pushes", "run --pushes 1000000", 2, r"pushes must be in \[0, 100000\]"),
    ("negative seed", "run --seed -1 --pushes 1", 2, "seed must be in"),
    ("unknown model", "run --model hexagon", 2, "invalid choice: 'hexagon'"),
    ("missing model file", "run --model-path {missing}.npz --pushes 1", 2, "does not exist"),
    (
        "model file of another resolution",
        "run --model-path {model8} --pushes 1",
        2,
        "8x8 images, but the loop uses 32x32",
    ),
    ("corrupt model file", "run --model-path {corrupt_model} --pushes 1", 2, "truncated or corrupt"),
    (
        "--model-path with the oracle",
        "run --model oracle --model-path {model8} --pushes 1",
        2,
        "--model-path is the file of one learned model .* does not apply to oracle",
    ),
    (
        "--oracle-subset without the oracle",
        "run --model identity --oracle-subset 5 --pushes 1",
        2,
        "--oracle-subset does not apply to model 'identity'",
    ),
    (
        "--oracle-proposal without the oracle",
        "run --oracle-proposal random --pushes 1",
        2,
        "--oracle-proposal does not apply to model 'linear'",
    ),
    ("--keep-open without Meshcat", "run --keep-open --pushes 1", 2, "--keep-open does not apply without --meshcat"),
    ("horizon 0", "run --horizon 0 --pushes 1", 2, r"horizon must be in \[1, 10\], got 0"),
    (
        "an oracle plan of two pushes",
        "run --model oracle --horizon 2 --pushes 1",
        2,
        "the oracle plans one push ahead only",
    ),
    (
        "a target too big for the board",
        "run --carrots 900 --target-fill 0.6 --pushes 1",
        2,
        r"does not fit on the 0.5 m board",
    ),
    ("a sized mask target", "run --target {wide_mask} --target-fill 0.6 --pushes 1", 2, "must be a built-in shape"),
    ("sweep with beam 0", "sweep --horizon 2 --beam 0 --seeds 0 --pushes 1", 2, r"beam must be in \[1, 1000\]"),
    ("non-square target mask", "run --target {wide_mask} --pushes 1", 2, "it must be square"),
    ("missing target mask", "run --target {missing}.png --pushes 1", 2, "does not exist"),
    # closed loop: output paths
    ("--json is a folder", "run --json {folder} --pushes 1", 2, "--json: .* is a folder; give a file name"),
    ("--json under a file", "run --json {a_file}/out.json --pushes 1", 2, "--json: cannot create .* is a file"),
    ("--json unwritable", "run --json /proc/out.json --pushes 1", 2, "--json: cannot write in '/proc'"),
    ("--images unwritable", "run --images /sys/seq.png --pushes 1", 2, "--images: cannot write in '/sys'"),
    ("--plot is a folder", "run --plot {folder} --pushes 1", 2, "--plot: .* is a folder"),
    ("--record unwritable", "run --record /proc/replay.html --pushes 1", 2, "--record: cannot write in"),
    # scenario files
    ("negative friction", "run --scenario {yaml_friction}", 2, r"'pile.friction' must be in \[0, 10\], got -1"),
    ("NaN friction", "run --scenario {yaml_nan}", 2, "'pile.friction' must be finite, got nan"),
    ("no solver iterations", "run --scenario {yaml_iterations}", 2, "'pile.solver_iterations' must be in"),
    ("negative settle time", "run --scenario {yaml_settle}", 2, "'pile.max_settle_time' must be in"),
    ("unknown key", "run --scenario {yaml_key}", 2, "unknown key 'pushs'"),
    ("unknown nested key", "run --scenario {yaml_nested}", 2, "unknown key 'pile.frction'"),
    ("fractional pushes", "run --scenario {yaml_float}", 2, "'pushes' must be an integer, got 2.5"),
    ("a word for the seed", "run --scenario {yaml_word}", 2, "'seed' must be an integer, got 'three'"),
    ("malformed YAML", "run --scenario {yaml_broken}", 2, r"not valid YAML: .* at line \d+, column \d+"),
    (
        "unknown plant",
        "run --scenario {yaml_plant}",
        2,
        "scenario.plant must be one of pymunk, multibody, got 'bullet'",
    ),
    (
        "multibody without substeps",
        "run --plant multibody --scenario {yaml_substeps}",
        2,
        r"'plant.substeps' must be in \[1, 1000\]",
    ),
    ("unknown --plant", "run --plant bullet", 2, "invalid choice: 'bullet'"),
    (
        "collect on an unknown plant",
        "collect --kind random --samples 2 --out {missing}.zarr --plant ode",
        2,
        "invalid choice: 'ode'",
    ),
    ("a key of the flat scenario", "run --scenario {yaml_old_arm}", 2, "'arm' is now 'pusher: !Iiwa {}'"),
    (
        "a camera by its old name",
        "run --scenario {yaml_old_camera}",
        2,
        "'camera: rendered' is now 'camera: !RenderedCamera {}'",
    ),
    ("empty scenario", "run --scenario {yaml_empty}", 2, "the file is empty"),
    ("a list at the root", "run --scenario {yaml_list}", 2, "the document must be a mapping"),
    ("missing scenario", "run --scenario {missing}.yaml", 2, "scenario file .* does not exist"),
    ("push period too short", "run --scenario {yaml_period}", 2, "needs a push period of at least"),
    # data collection
    ("--out is a file", "collect --kind random --samples 10 --out {a_file}", 2, "--out: .* is a file, not a dataset"),
    (
        "unreadable piece range",
        "collect --kind random --samples 10 --carrots 30-x --out {new}",
        2,
        "--carrots: cannot read '30-x'",
    ),
    ("no samples", "collect --kind random --samples 0 --out {new}", 2, "--samples must be in"),
    (
        "resolution 3",
        "collect --kind random --samples 5 --resolution 3 --out {new}",
        2,
        r"--resolution must be in \[4, 1024\]",
    ),
    (
        "resume with other arguments",
        "collect --kind random --samples 10 --seed 9 --out {random}",
        2,
        "different configuration",
    ),
    (
        "collection beyond memory",
        "collect --kind random --samples 10 --resolution 1000 --workers 64 --out {new}",
        2,
        r"needs about \d+\.\d GB of memory",
    ),
    ("unknown collection kind", "collect --kind sideways --samples 10 --out {new}", 2, "invalid choice: 'sideways'"),
    # fitting, training, evaluating, inspecting
    ("damaged dataset (fit)", "fit --data {damaged} --out {new}", 2, r"is damaged: .*chunk 0 \(samples 0-9\)"),
    ("damaged test set (fit --test)", "fit --data {push} --test {damaged} --out {new}", 2, "is damaged"),
    ("missing dataset", "fit --data {missing}.zarr --out {new}", 2, "does not exist"),
    ("not a dataset", "fit --data {folder} --out {new}", 2, "is not a readable zarr store"),
    (
        "local support for OLS",
        "fit --data {push} --method ols --support local --out {new}",
        2,
        "--support local is implemented for --method nnls only",
    ),
    ("fit --out unwritable", "fit --data {push} --out /proc/model", 2, "--out: cannot write in '/proc'"),
    (
        "workers for an OLS fit",
        "fit --data {push} --method ols --workers 2 --out {new}",
        2,
        "--workers does not apply to --method ols",
    ),
    (
        "workers for evaluate prediction",
        "evaluate prediction --test {random} --workers 2",
        2,
        "--workers does not apply to evaluate prediction",
    ),
    (
        "damaged dataset (evaluate)",
        "evaluate prediction --models identity,linear --test {damaged}",
        2,
        r"chunk 0 \(samples 0-9\): before does not match its checksum",
    ),
    ("evaluate the oracle", "evaluate prediction --models oracle --test {random}", 2, "the oracle needs the true pile"),
    (
        "lstsq flag for prediction",
        "evaluate prediction --test {random} --plot {new}.png",
        2,
        "--plot does not apply to evaluate prediction",
    ),
    (
        "prediction flag for lstsq",
        "evaluate lstsq --data {push} --models linear",
        2,
        "--models does not apply to evaluate lstsq",
    ),
    ("prediction without a test set", "evaluate prediction", 2, "evaluate prediction needs --test"),
    ("more pairs than collected", "evaluate lstsq --data {push} --train 100000", 2, "only .* pairs with push length"),
    ("zero epochs", "train dvf-affine --data {push} --out {new} --epochs 0", 2, r"0 is not in \[1, 100000\]"),
    (
        "negative learning rate",
        "train dvf-affine --data {push} --out {new} --lr -1",
        2,
        "is not a positive finite number",
    ),
    ("DVF on 12 x 12", "train dvf-affine --data {push12} --out {new}", 2, "divisible by 8"),
    ("a bin the model lacks", "inspect kernels --bin 7 --out {new}", 2, "--bin 7: the model has 5 push-length bins"),
    # sweeps, demo, report
    ("unreadable seeds", "sweep --seeds 3-x --pushes 1", 2, "--seeds: cannot read '3-x'"),
    (
        "--model-path for two models",
        "sweep --models linear,identity --model-path {model8} --pushes 1",
        2,
        "--model-path is the file of one learned model",
    ),
    ("unknown target in a sweep", "sweep --targets hexagon --seeds 0 --pushes 1", 2, "unknown target 'hexagon'"),
    ("unknown model in a sweep", "sweep --models hexagon --seeds 0 --pushes 1", 2, "unknown foresight model 'hexagon'"),
    ("demo --out is a file", "demo --out {a_file}", 2, "--out: .* is a file, not a folder"),
    ("demo without carrots", "demo --carrots 0 --out {new}", 2, "--carrots must be in"),
    ("render a missing run", "report --render {missing}.json", 2, "not a report's results.json"),
    ("--quick with --render", "report --render {missing}.json --quick", 2, "--quick does not apply with --render"),
    # hardware over LCM
    ("robot-sim at negative real time", "robot-sim --realtime -1", 2, "--realtime must be 0"),
    ("robot-sim for no time", "robot-sim --duration 0", 2, "--duration must be positive"),
    ("robot-sim on a URL that is not LCM's", "robot-sim --lcm-url http://x --duration 1", 2, "--lcm-url must be udpm"),
    (
        "robot-sim on an address that is not one",
        "robot-sim --lcm-url udpm://999.1.1.1:7667 --duration 1",
        2,
        "'999.1.1.1' is not an IPv4 address",
    ),
    ("hardware run without a calibration", "run --hardware lcm --pushes 1", 2, "--hardware lcm needs --calibration"),
    (
        "hardware run with Meshcat",
        "run --hardware lcm --meshcat --calibration {missing}.json",
        2,
        "--meshcat does not apply with --hardware lcm",
    ),
    (
        "a calibration without hardware",
        "run --calibration {missing}.json --pushes 1",
        2,
        "--calibration does not apply without --hardware lcm",
    ),
    (
        "hardware run with a missing calibration",
        "run --hardware lcm --calibration {missing}.json --lcm-url memq://",
        2,
        "does not exist",
    ),
    (
        "a simulated pile's physics for the real one",
        "run --hardware lcm --plant multibody --calibration {missing}.json --lcm-url memq://",
        2,
        "--plant does not apply with --hardware lcm",
    ),
    (
        "calibrate from a photo and from LCM",
        "calibrate --image {missing}.png --from-lcm --out {new}.json",
        2,
        "exactly one of --image PHOTO and --from-lcm",
    ),
    ("calibrate from nothing", "calibrate --out {new}.json", 2, "exactly one of --image PHOTO and --from-lcm"),
    (
        "markers 2 m under the board",
        "calibrate --image {wide_mask} --marker-height -2 --out {new}.json",
        2,
        r"argument --marker-height: -2 is not in \[-0.5, 0.5\]",
    ),
    (
        "a robot in front of the camera",
        "calibrate --image {wide_mask} --robot-side front --out {new}.json",
        2,
        "argument --robot-side: invalid choice: 'front'",
    ),
    (
        "calibrate on a greyscale photo",
        "calibrate --image {wide_mask} --out {new}.json",
        2,
        "is a greyscale photo; carrots are found by their colour",
    ),
    # an output that names an input (or another output) of the same command
    (
        "a result over its own scenario",
        "run --scenario {scenario} --json {scenario}",
        2,
        "--json .*scenario.yaml' is also --scenario .*: writing it would overwrite an input",
    ),
    (
        "a result over a hard link of its scenario",
        "run --scenario {scenario} --json {scenario_link}",
        2,
        "--json .*scenario_link.yaml' is also --scenario",
    ),
    (
        "an overlay over its own photo",
        "plan --image {wide_mask} --calibration {a_file} --overlay {wide_mask}",
        2,
        "--overlay .*wide.png' is also --image",
    ),
    (
        "two outputs in one file",
        "calibrate --image {wide_mask} --out {new}.png --overlay {new}.png",
        2,
        "--overlay and --out name the same file",
    ),
    # printed sheets and the camera's intrinsics
    ("a marker sheet as JPEG", "markers --out {new}.jpg", 2, "must be a .png or .pdf file"),
    ("tiles of a PNG", "markers --out {new}.png --tiles a4", 2, "--tiles makes pages"),
    ("a marker sheet at 5000 dpi", "markers --out {new}.pdf --dpi 5000", 2, r"5000 is not in \[50, 600\]"),
    (
        "intrinsics from a missing photo",
        "calibrate-camera --images {missing}.jpg --out {new}.yaml",
        2,
        "--images .*missing.jpg' does not exist",
    ),
    ("intrinsics from a text file", "calibrate-camera --images {a_file} --out {new}.yaml", 2, "is not an image"),
    ("intrinsics to a .txt", "calibrate-camera --images {wide_mask} --out {new}.txt", 2, "must end in .yaml"),
    (
        "intrinsics from one photo",
        "calibrate-camera --images {wide_mask} --out {new}.yaml",
        2,
        "0 of 1 photos show the ChArUco board .* 3 are needed",
    ),
    # the user's own paths (issue 30, part 1): quoted as given, with the true cause
    (
        "a dotted model name that is not there",
        "run --model-path {model_v1_5} --pushes 1",
        2,
        r"switched-linear model '.*model_v1\.5' does not exist \(nor '.*model_v1\.5\.npz'\)",
    ),
    (
        "a system file as the model",
        "run --model-path /etc/passwd --pushes 1",
        2,
        "'/etc/passwd' is not a switched-linear model file",
    ),
    (
        "a linear model file for DVF-Affine",
        "run --model dvf-affine --model-path {model8} --resolution 8 --pushes 1",
        2,
        r"linear8\.npz' is not a DVF-Affine index file: one ends in \.json",
    ),
    (
        "a linear model's sidecar for DVF-Affine",
        "run --model dvf-affine --model-path {model8_stem} --resolution 8 --pushes 1",
        2,
        "is not a DVF-Affine index .*it is the sidecar of a switched-linear model",
    ),
    ("a folder as the target", "run --target {folder} --pushes 1", 2, "target mask image .* is a folder, not a file"),
    (
        "a DVF-Affine model over a linear one of the same name",
        "train dvf-affine --data {push} --out {model8_stem} --epochs 1",
        2,
        "linear8.json' is the sidecar of a switched-linear model, which this dvf-affine model would overwrite",
    ),
    (
        "a linear fit over a DVF-Affine index of the same name",
        "fit --data {push} --out {trained}",
        2,
        "trained_lr0.01.json' is the sidecar of a dvf-affine model, which this switched-linear model would overwrite",
    ),
    (
        "a model named like another's bin",
        "train dvf-affine --data {push} --out {trained}_bin0 --epochs 1",
        2,
        "trained_lr0.01_bin0.json' is the sidecar of bin 0 of a DVF-Affine model, which this dvf-affine",
    ),
    # resumes that check their settings (part 3)
    (
        "a resumed training with other settings",
        "train dvf-affine --data {push} --out {trained} --epochs 1 --restarts 1 --lr 0.5 --batch-size 3 --seed 7",
        2,
        r"holds a training run with other settings \(--lr was 0.01, now 0.5; --batch-size was 64, now 3; --seed was 0, now 7\)",
    ),
    (
        "a resumed training on other data",
        "train dvf-affine --data {push} --out {trained} --epochs 1 --restarts 1 --max-samples 12",
        2,
        r"other settings \(the data \(--data, --max-samples\) differs\)",
    ),
    (
        "a report in another report's work folder",
        "report --quick --work {full_work} --out {new}",
        2,
        "holds the work of a 'full' report, not of this 'quick' one",
    ),
    # YAML that means one thing (part 5)
    ("a key given twice", "run --scenario {yaml_twice}", 2, "key 'pushes' is given twice, at lines 1 and 3; keep one"),
    ("a billion laughs", "run --scenario {yaml_laughs}", 2, "anchors and aliases .* are not allowed"),
    (
        "an integer in exponent form",
        "run --scenario {yaml_int_exponent}",
        2,
        "'seed' must be an integer written in digits, got '1e3'",
    ),
    (
        "a number in exponent form, out of range",
        "run --scenario {yaml_exponent}",
        2,
        r"'pile.friction' must be in \[0, 10\], got 1000000000000.0",
    ),
    # one line, not a traceback (part 7)
    (
        "a multibody density of 1e-30",
        "run --scenario {yaml_density}",
        2,
        r"'plant.density' must be in \[10, 20000\], got 1e-30",
    ),
    (
        "an overlay as text",
        "calibrate --image {wide_mask} --overlay {new}.txt --out {new}.json",
        2,
        "--overlay: .*txt' must be a .png, .jpg",
    ),
    ("an image sequence as text", "run --images {new}.txt --pushes 1", 2, "--images: .*txt' must be a .png, .pdf"),
    (
        "a 0.1 mm marker",
        "markers --out {new}.png --marker-side 0.0001",
        2,
        r"--marker-side: 0.0001 is not in \[0.005, 0.5\]",
    ),
    (
        "a marker too small at 50 dpi",
        "markers --out {new}.png --marker-side 0.005 --dpi 50",
        2,
        "its 6 cells need at least 12 px",
    ),
    ("a 100 m board's sheet", "markers --out {new}.png --board-side 100", 2, r"--board-side: 100 is not in \[0.1, 2\]"),
    (
        "a sheet of 13.9 GB",
        "markers --out {new}.png --board-side 2 --marker-side 0.5 --gap 0.5 --dpi 600",
        2,
        r"118110 x 118110 px \(13.9 GB\).* over 20000 px a side",
    ),
    (
        "a 0.5 mm ChArUco marker",
        "markers --charuco --out {new}.png --square-length 0.001 --marker-length 0.0005",
        2,
        "0.5 mm ChArUco marker is 3.9 px at 200 dpi",
    ),
    (
        "a reversed piece range",
        "collect --kind random --samples 5 --carrots 50-30 --out {new}",
        2,
        "the smaller piece count comes first",
    ),
    # nonsense refused at load (part 9)
    ("a model of NaN weights", "run --model-path {nan_model} --resolution 8 --pushes 1", 2, "holds non-finite weights"),
    ("an all-white target mask", "run --target {white_mask} --pushes 1", 2, "covers the whole board"),
    ("an all-black target mask", "run --target {black_mask} --pushes 1", 2, "has no target pixel: nothing to push"),
    # messages that name the flag the user wrote (part 10)
    (
        "a seed out of range, by its flag",
        "run --seed -1 --pushes 1",
        2,
        r"^pile-drake: error: --seed must be in \[0, 9223372036854775807\], got -1$",
    ),
    (
        "a target fill of 5, by its flag",
        "run --target-fill 5 --pushes 1",
        2,
        r"--target-fill must be in \[0, 1\], got 5.0",
    ),
    ("a marker side, by its flag", "markers --out {new}.pdf --marker-side 0.6", 2, r"--marker-side: 0.6 is not in"),
    # hardware (part 8)
    (
        "an LCM port of 99999",
        "robot-sim --lcm-url udpm://239.255.76.67:99999 --duration 1",
        2,
        "99999.: Port out of range 0-65535",
    ),
    (
        "an LCM ttl of 300",
        "robot-sim --lcm-url udpm://239.255.76.67:7667?ttl=300 --duration 1",
        2,
        "ttl must be one integer in 0-",
    ),
    # datasets that are not whole (issue 30, part 4)
    (
        "partial dataset (fit)",
        "fit --data {partial} --out {new}",
        2,
        r"dataset .*partial8.zarr' is partial: 1 of 2 chunks \(10 of 20 pairs\) are collected; rerun the same "
        r"`pile-drake collect` command \(same --out and arguments\) to finish it, or pass --partial to use what is there",
    ),
    ("partial test set (fit --test)", "fit --data {push} --test {partial} --out {new}", 2, "partial8.zarr' is partial"),
    (
        "partial test set (evaluate)",
        "evaluate prediction --models identity --test {partial}",
        2,
        r"partial8.zarr' is partial: 1 of 2 chunks \(10 of 20 pairs\)",
    ),
    ("partial dataset (evaluate lstsq)", "evaluate lstsq --data {partial}", 2, "partial8.zarr' is partial: 1 of 2"),
    ("partial dataset (train)", "train dvf-affine --data {partial} --out {new}", 2, "partial8.zarr' is partial"),
    (
        "--partial on a dataset with no chunk yet",
        "fit --data {unstarted} --out {new} --partial",
        2,
        r"unstarted8.zarr' has no written chunk yet; rerun the same `pile-drake collect` command",
    ),
    # remote engines, costs and flags without effect (issue 30, parts 6, 7, 9)
    (
        "Ray at a closed port",
        "sweep --ray-address 127.0.0.1:1 --seeds 0 --pushes 1",
        2,
        r"--ray-address '127.0.0.1:1': no Ray cluster answers there \(127.0.0.1:1: connection refused\)",
    ),
    (
        "Ray at a host that does not resolve",
        "collect --kind random --samples 10 --out {new}.zarr --ray-address no-such-host.invalid:6379",
        2,
        r"--ray-address 'no-such-host.invalid:6379': no Ray cluster answers there \(the host name .* does not resolve\)",
    ),
    (
        "Ray 'auto' with no cluster running",
        "sweep --ray-address auto --seeds 0 --pushes 1",
        2,
        "--ray-address 'auto': no Ray cluster answers there \\(none runs on this machine",
    ),
    ("Ray at a URL", "sweep --ray-address http://head:80 --seeds 0 --pushes 1", 2, "'http://head:80': not an address"),
    (
        "a sweep of 100,000 seeds",
        "sweep --seeds 0-99999",
        2,
        r"= 100,000 runs of 30 pushes .*; about .* on 1 worker: more than the 1 h .*; give --accept-cost to run",
    ),
    (
        "a plan 10 deep with a beam of 1000",
        "run --horizon 10 --beam 1000 --pushes 1",
        2,
        r"29,163,240 candidate pushes scored per decision; about .*: more than the 10,000,000 .* --accept-cost",
    ),
    (
        "a beam for a greedy run",
        "run --beam 8 --pushes 1",
        2,
        "--beam does not apply with --horizon 1: a beam search needs a plan of two pushes or more",
    ),
    ("a beam for a greedy sweep", "sweep --beam 8 --seeds 0 --pushes 1", 2, "--beam does not apply with --horizon 1"),
    ("a sweep of no model", "sweep --models , --seeds 0 --pushes 1", 2, "--models ',' names no model"),
    ("a sweep of no target", "sweep --targets ,, --seeds 0 --pushes 1", 2, "--targets ',,' names no target"),
]


def make_files(folder: Path) -> dict[str, str]:
    """Prepare the files the commands name, in ``folder``; returns the placeholders."""
    import cv2

    from pile_drake.cli import main

    folder = Path(folder)
    files = {
        "folder": folder / "a_folder",
        "a_file": folder / "a_file.txt",
        "missing": folder / "missing",
        "new": folder / "new_output",
        "push": folder / "push8.zarr",
        "random": folder / "random8.zarr",
        "push12": folder / "push12.zarr",
        "damaged": folder / "damaged8.zarr",
        "partial": folder / "partial8.zarr",
        "unstarted": folder / "unstarted8.zarr",
        "model8": folder / "linear8.npz",
        "corrupt_model": folder / "corrupt.npz",
        "wide_mask": folder / "wide.png",
        "scenario": folder / "scenario.yaml",
        "scenario_link": folder / "scenario_link.yaml",
        "model_v1_5": folder / "model_v1.5",  # beside model_v1.npz, which it must not be taken for
        "model8_stem": folder / "linear8",
        "trained": folder / "trained_lr0.01",
        "full_work": folder / "full_report_work",
        "nan_model": folder / "nan8.npz",
        "white_mask": folder / "white.png",
        "black_mask": folder / "black.png",
    }
    files["folder"].mkdir()
    files["a_file"].write_text("not a dataset\n")
    files["scenario"].write_text("pushes: 1\n")
    os.link(files["scenario"], files["scenario_link"])  # a hard link: another name, the same file
    collect = ["collect", "--samples", "20", "--chunk", "10", "--carrots", "30-50", "--no-progress"]
    assert main([*collect, "--kind", "push-frame", "--resolution", "8", "--out", str(files["push"])]) == 0
    assert main([*collect, "--kind", "random", "--resolution", "8", "--seed", "1", "--out", str(files["random"])]) == 0
    assert (
        main([*collect, "--kind", "push-frame", "--resolution", "12", "--samples", "10", "--out", str(files["push12"])])
        == 0
    )
    shutil.copytree(files["random"], files["damaged"])
    chunk = next(p for p in sorted((files["damaged"] / "before").rglob("*")) if p.is_file() and p.name != "zarr.json")
    chunk.unlink()  # the first chunk of 'before'
    for name, undone in (("partial", [0]), ("unstarted", [0, 1])):
        shutil.copytree(files["push"], files[name])
        unfinish(files[name], undone)  # as a collection stopped before these chunks were written
    assert main(["fit", "--data", str(files["push"]), "--out", str(folder / "linear8"), "--no-progress"]) == 0
    for suffix in (".npz", ".json"):
        shutil.copy(files["model8"].with_suffix(suffix), folder / f"model_v1{suffix}")
    train = ["train", "dvf-affine", "--data", str(files["push"]), "--out", str(files["trained"]), "--no-progress"]
    assert main([*train, "--epochs", "1", "--restarts", "1"]) == 0
    from pile_drake.foresight.switched_linear.model import SwitchedLinearModel
    from pile_drake.report.build import claim_work
    from pile_drake.report.config import ReportConfig

    claim_work(files["full_work"], ReportConfig.full())
    model = SwitchedLinearModel.load(files["model8"])
    for m in model.matrices:
        m.data[:] = np.nan
    model.save(files["nan_model"])  # a valid checksum over NaN weights
    cv2.imwrite(str(files["white_mask"]), np.full((64, 64), 255, np.uint8))
    cv2.imwrite(str(files["black_mask"]), np.zeros((64, 64), np.uint8))
    shutil.copy(files["model8"], files["corrupt_model"])
    shutil.copy(files["model8"].with_suffix(".json"), files["corrupt_model"].with_suffix(".json"))
    files["corrupt_model"].write_bytes(files["corrupt_model"].read_bytes()[:200])
    cv2.imwrite(str(files["wide_mask"]), np.full((40, 60), 255, np.uint8))
    yamls = {
        "friction": "pile: {friction: -1}\n",
        "nan": "pile: {friction: .nan}\n",
        "iterations": "pile: {solver_iterations: 0}\n",
        "settle": "pile: {max_settle_time: -1}\n",
        "key": "pushs: 3\n",
        "nested": "pile: {frction: 0.5}\n",
        "float": "pushes: 2.5\n",
        "word": "seed: three\n",
        "broken": "pile: [1, 2\n",
        "empty": "",
        "list": "- 1\n- 2\n",
        "period": "pusher: {push_cycle: {period: 1.0}}\n",
        "plant": "plant: bullet\n",
        "substeps": "plant: !MultibodyPile {substeps: 0}\n",
        "old_arm": "arm: true\n",
        "old_camera": "camera: rendered\n",
        "twice": "pushes: 1\nseed: 2\npushes: 7\n",
        "laughs": "a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
        "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\nmodel: [*c, *c, *c, *c, *c, *c, *c, *c, *c]\n",
        "int_exponent": "seed: 1e3\n",
        "exponent": "pile: {friction: 1e12}\n",
        "density": "plant: !MultibodyPile {density: 1e-30}\n",
    }
    for name, text in yamls.items():
        files[f"yaml_{name}"] = folder / f"{name}.yaml"
        files[f"yaml_{name}"].write_text(text)
    return {k: str(v) for k, v in files.items()}


def unfinish(path: Path, chunks) -> None:
    """Clear the done flags of ``chunks`` of the store at ``path``, and its finished time."""
    import zarr

    group = zarr.open_group(str(path), mode="a")
    del group.attrs["finished"]
    flags = group["chunk_done"].with_config({"write_empty_chunks": True})
    for k in chunks:
        flags[k] = False


def command(case, files: dict[str, str]) -> list[str]:
    """The argv of a case with its placeholders filled in."""
    return case[1].format(**files).split()
