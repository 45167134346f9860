"""The ``pile-drake`` command."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _scenario_from_args(args):
    from .scenario import ClosedLoopScenario, load_scenario, norm_from_cli

    scenario = load_scenario(args.scenario) if args.scenario else ClosedLoopScenario()
    if args.model is not None:
        scenario.model = args.model
    if args.target is not None:
        scenario.target = args.target
    if args.carrots is not None:
        scenario.pile.count = args.carrots
    if args.pushes is not None:
        scenario.pushes = args.pushes
    if args.seed is not None:
        scenario.seed = args.seed
    if args.resolution is not None:
        scenario.resolution = args.resolution
    if args.norm is not None:
        scenario.norm = norm_from_cli(args.norm)
    if args.oracle_subset is not None:
        scenario.oracle_max_simulated = args.oracle_subset
    scenario.validate()
    return scenario


def _write_json(path, data):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False))
    tmp.replace(path)  # a crash mid-write never leaves a truncated result file


def cmd_run(args) -> int:
    from .closed_loop import run_closed_loop, summary_line
    from .figures import save_descent_plot, save_image_sequence

    scenario = _scenario_from_args(args)
    run = run_closed_loop(scenario, progress=not args.no_progress, record_images=bool(args.images))
    if args.json:
        _write_json(args.json, run.result)
    if args.images:
        from .core.targets import make_target

        mask = make_target(scenario.target, scenario.pile.board, scenario.target_scale).mask(scenario.resolution)
        every = max(1, len(run.images) // 16)
        save_image_sequence(run.images, args.images, mask, every=every, title=summary_line(run.result))
    if args.plot:
        save_descent_plot([run.result], args.plot)
    print(summary_line(run.result))
    return 0


def cmd_demo(args) -> int:
    """The main job: the closed loop with the best shipped model, figures written."""
    from .closed_loop import run_closed_loop, summary_line
    from .core.targets import make_target
    from .figures import save_descent_plot, save_image_sequence
    from .scenario import ClosedLoopScenario

    scenario = ClosedLoopScenario(seed=args.seed, pushes=args.pushes, model="oracle")
    scenario.pile.count = args.carrots
    scenario.validate()
    out = Path(args.out)
    print(f"pile-drake demo: {scenario.pile.count} carrots, target {scenario.target}, model {scenario.model}, "
          f"{scenario.pushes} pushes; writing {out}/")
    run = run_closed_loop(scenario, progress=True, record_images=True)
    _write_json(out / "run.json", run.result)
    mask = make_target(scenario.target, scenario.pile.board).mask(scenario.resolution)
    save_image_sequence(run.images, out / "sequence.png", mask, every=max(1, scenario.pushes // 15),
                        title=summary_line(run.result))
    save_descent_plot([run.result], out / "descent.png")
    print(summary_line(run.result))
    print(f"wrote {out / 'run.json'}, {out / 'sequence.png'}, {out / 'descent.png'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pile-drake", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run the closed loop and report per-push figures")
    run.add_argument("--scenario", help="scenario YAML (fields of ClosedLoopScenario); flags override it")
    run.add_argument("--model", help="foresight model: oracle, identity")
    run.add_argument("--target", help="square, circle, pentagon, L, ring, or a mask image path")
    run.add_argument("--carrots", type=int, help="number of carrot pieces (default 100)")
    run.add_argument("--pushes", type=int, help="number of pushes (default 30)")
    run.add_argument("--seed", type=int, help="pile seed (default 0)")
    run.add_argument("--resolution", type=int, help="image resolution N (default 32)")
    run.add_argument("--norm", help="distance p-norm: 1, 2 or inf (default 2)")
    run.add_argument("--oracle-subset", type=int, help="max candidate pushes the oracle simulates per step")
    run.add_argument("--json", help="write the run's figures to this JSON file")
    run.add_argument("--images", help="write the image sequence to this PNG")
    run.add_argument("--plot", help="write the descent curve to this PNG")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    demo = sub.add_parser("demo", help="the main job: closed loop, figures in --out")
    demo.add_argument("--out", default="demo_out", help="output folder (default demo_out)")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--carrots", type=int, default=100)
    demo.add_argument("--pushes", type=int, default=30)
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as err:
        print(f"pile-drake: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
