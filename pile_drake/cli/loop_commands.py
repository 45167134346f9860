"""``pile-drake run``, ``demo``, ``sweep`` and ``report``: commands that run closed loops."""

from __future__ import annotations

from pathlib import Path

from ..core.files import atomic_write_json


def write_result_json(path, data) -> None:
    """A result file, written whole or not at all; NaN is an error, not invalid JSON."""
    atomic_write_json(path, data, allow_nan=False)


# run's flags that override a scenario field: flag -> field (dotted for nested ones)
SCENARIO_FLAGS = {
    "camera": "camera", "model": "model", "target": "target", "carrots": "pile.count", "pushes": "pushes",
    "seed": "seed", "resolution": "resolution", "norm": "norm", "oracle_subset": "oracle_max_simulated",
    "oracle_proposal": "oracle_proposal", "model_path": "model_path",
}


def scenario_from_args(args):
    """The scenario of ``run``: ``--scenario`` YAML (or the defaults), then the flags."""
    from ..scenario import ClosedLoopScenario, arm_scenario, load_scenario, norm_from_cli

    scenario = load_scenario(args.scenario) if args.scenario else ClosedLoopScenario()
    if args.arm and not scenario.arm:
        # The arm's push cycle (slower approach, retreat) unless the YAML set the arm up.
        scenario = arm_scenario(scenario, scenario.camera)
    for flag, field in SCENARIO_FLAGS.items():
        value = getattr(args, flag)
        if value is None:
            continue
        *parents, name = field.split(".")
        owner = scenario
        for parent in parents:
            owner = getattr(owner, parent)
        setattr(owner, name, norm_from_cli(value) if flag == "norm" else value)
    scenario.validate()
    return scenario


def start_meshcat():
    from pydrake.geometry import StartMeshcat

    meshcat = StartMeshcat()
    print(f"Meshcat: open {meshcat.web_url()} in a browser", flush=True)
    return meshcat


def keep_open(meshcat):
    import time

    print(f"Meshcat stays open at {meshcat.web_url()}; press Ctrl+C to exit.", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass


def cmd_run(args) -> int:
    from ..loops.diagram_loop import run_closed_loop
    from ..loops.results import summary_line
    from ..visualization.figures import save_descent_plot, save_image_sequence

    scenario = scenario_from_args(args)
    meshcat = start_meshcat() if (args.meshcat or args.record or args.interactive) else None
    run = run_closed_loop(scenario, progress=not args.no_progress, record_images=bool(args.images),
                          meshcat=meshcat, record_html=args.record, interactive=args.interactive)
    if args.json:
        write_result_json(args.json, run.result)
    if args.images:
        mask = scenario.make_target().mask(scenario.resolution)
        every = max(1, len(run.images) // 16)
        save_image_sequence(run.images, args.images, mask, every=every, title=summary_line(run.result))
    if args.plot:
        save_descent_plot([run.result], args.plot)
    print(summary_line(run.result))
    if args.record:
        print(f"wrote {args.record}")
    if meshcat is not None and args.keep_open:
        keep_open(meshcat)
    return 0


def cmd_demo(args) -> int:
    """The main job: the closed loop with the shipped switched-linear model in Meshcat,
    recorded to a replay page, with the descent plot and image sequence written."""
    from ..loops.diagram_loop import run_closed_loop
    from ..loops.results import summary_line
    from ..scenario import ClosedLoopScenario
    from ..visualization.figures import save_descent_plot, save_image_sequence

    scenario = ClosedLoopScenario(seed=args.seed, pushes=args.pushes, model=args.model, target=args.target)
    scenario.pile.count = args.carrots
    scenario.validate()
    out = Path(args.out)
    print(f"pile-drake demo: {scenario.pile.count} carrots, target {scenario.target}, model {scenario.model}, "
          f"{scenario.pushes} pushes; writing {out}/")
    meshcat = start_meshcat()
    run = run_closed_loop(scenario, progress=True, record_images=True, meshcat=meshcat,
                          record_html=out / "demo.html", interactive=args.interactive)
    write_result_json(out / "run.json", run.result)
    mask = scenario.make_target().mask(scenario.resolution)
    save_image_sequence(run.images, out / "sequence.png", mask, every=max(1, scenario.pushes // 15),
                        title=summary_line(run.result))
    save_descent_plot([run.result], out / "descent.png")
    print(summary_line(run.result))
    print(f"wrote {out / 'demo.html'} (open it in any browser, offline), {out / 'descent.png'}, "
          f"{out / 'sequence.png'}, {out / 'run.json'}")
    if args.keep_open:
        keep_open(meshcat)
    return 0


def parse_seeds(text: str) -> list[int]:
    """Seeds from "0-9", "0,3,5" or "0-2,7"."""
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def executor_from_args(args):
    from ..core.executor import make_executor

    return make_executor(args.workers, getattr(args, "ray_address", None))


def cmd_sweep(args) -> int:
    """Many closed loops (models x targets x seeds) on the executor; a summary table."""
    from ..core.executor import map_with_progress
    from ..loops.core_loop import run_scenario_job
    from ..loops.results import group_runs, summarize_runs
    from ..scenario import ClosedLoopScenario

    jobs = []
    for model in args.models.split(","):
        for target in args.targets.split(","):
            for seed in parse_seeds(args.seeds):
                sc = ClosedLoopScenario(model=model.strip(), target=target.strip(), seed=seed, pushes=args.pushes,
                                        resolution=args.resolution, model_path=args.model_path or "")
                sc.pile.count = args.carrots
                sc.validate()
                jobs.append(sc.to_dict())
    results = [r for _, r in map_with_progress(run_scenario_job, jobs, executor_from_args(args), "sweep",
                                               not args.no_progress)]
    results.sort(key=lambda r: (r["model"], r["target"], r["seed"]))
    print(f"{'model':>9} {'target':>8} {'runs':>4} {'final/initial V_true':>22} {'<= 20%':>7} {'control (ms)':>13}")
    summary = []
    for (model, target), runs in group_runs(results, "model", "target").items():
        s = summarize_runs(runs)
        print(f"{model:>9} {target:>8} {s['runs']:>4} {s['mean']:>12.3f} +- {s['std']:.3f} "
              f"{s['converged']:>4}/{s['runs']} {1e3 * s['median_control_seconds']:>12.2f}")
        summary.append({"model": model, "target": target, **s})
    if args.json:
        write_result_json(args.json, {"summary": summary, "runs": results})
    return 0


def cmd_report(args) -> int:
    from ..report.build import build_report, render_report
    from ..report.config import ReportConfig
    from ..report.training import parse_train

    if args.render:
        print(f"wrote {render_report(args.render, args.out)}")
        return 0
    cfg = ReportConfig.quick() if args.quick else ReportConfig.full()
    train = parse_train(args.train)
    command = ("pile-drake report" + (" --quick" if args.quick else "") + f" --workers {args.workers}"
               + (f" --train {','.join(train)}" if train else ""))
    path = build_report(cfg, args.out or "docs", args.work, workers=args.workers, progress=not args.no_progress,
                        command=command, train=train)
    print(f"wrote {path}")
    return 0
