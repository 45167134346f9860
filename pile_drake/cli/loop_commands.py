"""``pile-drake run``, ``demo``, ``sweep`` and ``report``: commands that run closed loops."""

from __future__ import annotations

from pathlib import Path

from ..util import interrupts
from .checks import Interrupted, check_model_path, check_outputs, reject, write_result_json
from .costs import announce, check_cost, run_cost, sweep_cost, sweep_workers
from .scenario_flags import SCENARIO_FLAGS, scenario_with_flags


def scenario_from_args(args):
    """The scenario of ``run``: ``--scenario`` YAML (or the defaults), then the flags."""
    from ..scenario import ClosedLoopScenario, load_scenario

    scenario = load_scenario(args.scenario) if args.scenario else ClosedLoopScenario()
    scenario = scenario_with_flags(scenario, {flag: getattr(args, flag) for flag in SCENARIO_FLAGS})
    check_model_path([scenario.model], args.model_path)
    if scenario.model != "oracle":
        reject(args, ("oracle_subset", "oracle_proposal"), f"to model {scenario.model!r} (only to the oracle)")
    if not (args.meshcat or args.record or args.interactive):
        reject(args, ("keep_open",), "without --meshcat, --record or --interactive")
    check_beam(args.beam, scenario.planner.horizon)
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
    from ..scenario_parts import make_target
    from ..visualization.figures import save_descent_plot, save_image_sequence

    if args.hardware:
        from .robot_commands import cmd_run_hardware

        args.arm = True  # the arm's push cycle, unless the YAML set one up
        scenario = scenario_from_args(args)
        announce(check_cost(run_cost(scenario), args.accept_cost))  # a plan's size: no time is measured
        return cmd_run_hardware(args, scenario)
    reject(args, ("lcm_url", "calibration"), "without --hardware lcm")
    scenario = scenario_from_args(args)
    check_outputs(args, files=("json", "images", "plot", "record"))
    cost_line = check_cost(run_cost(scenario), args.accept_cost)
    target = make_target(scenario)  # an unknown target or a bad mask image stops here, before Drake starts
    model = None
    if args.meshcat or args.record or args.interactive:
        # Meshcat's server starts (and logs) only once what could refuse the run has not:
        # the memory it needs, and the model's file (the oracle's model is the run's pile).
        scenario.check_memory()
        if scenario.model != "oracle":
            from ..scenario_parts import make_model

            model = make_model(scenario, None)
    announce(cost_line)
    meshcat = start_meshcat() if (args.meshcat or args.record or args.interactive) else None
    run = run_closed_loop(
        scenario,
        model=model,
        progress=not args.no_progress,
        record_images=bool(args.images),
        meshcat=meshcat,
        record_html=args.record,
        interactive=args.interactive,
    )
    written = [path for path in (args.json, args.images, args.plot, args.record) if path]
    if args.json:
        write_result_json(args.json, run.result)
    if args.images:
        mask = target.mask(scenario.resolution)
        every = max(1, len(run.images) // 16)
        save_image_sequence(run.images, args.images, mask, every=every, title=summary_line(run.result))
    if args.plot:
        save_descent_plot([run.result], args.plot)
    print(summary_line(run.result))
    if args.record:
        print(f"wrote {args.record}")
    raise_fault(run.result, scenario.pushes, written)
    if run.result.get("partial"):
        raise Interrupted(
            f"after {len(run.result['steps'])} of {scenario.pushes} pushes"
            + (f"; wrote them, marked partial, to {', '.join(map(str, written))}" if written else "")
        )
    if meshcat is not None and args.keep_open:
        keep_open(meshcat)
    return 0


def raise_fault(result: dict, pushes: int, written) -> None:
    """Raise :class:`PileFault` if the pile simulation stopped the run (``pile-drake``
    exits 4), saying during which push and what was kept."""
    from ..util.faults import PileFault

    fault = result.get("fault")
    if fault:
        a = ", ".join(f"{v:.3f}" for v in fault["action"])
        raise PileFault(
            f"the pile simulation failed during push {fault['push'] + 1} of {pushes} (action {a}): "
            f"{fault['message']}; "
            f"the {len(result['steps'])} of {pushes} pushes before it"
            + (
                f" were written, marked partial, to {', '.join(map(str, written))}"
                if written
                else " are in the summary above"
            )
        )


def cmd_demo(args) -> int:
    """The main job: the closed loop with the shipped switched-linear model in Meshcat,
    recorded to a replay page, with the descent plot and image sequence written."""
    from ..loops.diagram_loop import run_closed_loop
    from ..loops.results import summary_line
    from ..scenario import ClosedLoopScenario
    from ..scenario_parts import make_target
    from ..visualization.figures import save_descent_plot, save_image_sequence

    scenario = scenario_with_flags(
        ClosedLoopScenario(),
        {"seed": args.seed, "pushes": args.pushes, "model": args.model, "target": args.target, "carrots": args.carrots},
    )
    check_outputs(args, folders=("out",))
    target = make_target(scenario)
    out = Path(args.out)
    print(
        f"pile-drake demo: {scenario.pile.count} carrots, target {scenario.target}, model {scenario.model}, "
        f"{scenario.pushes} pushes; writing {out}/"
    )
    meshcat = start_meshcat()
    run = run_closed_loop(
        scenario,
        progress=True,
        record_images=True,
        meshcat=meshcat,
        record_html=out / "demo.html",
        interactive=args.interactive,
    )
    write_result_json(out / "run.json", run.result)
    mask = target.mask(scenario.resolution)
    save_image_sequence(
        run.images, out / "sequence.png", mask, every=max(1, scenario.pushes // 15), title=summary_line(run.result)
    )
    save_descent_plot([run.result], out / "descent.png")
    print(summary_line(run.result))
    print(
        f"wrote {out / 'demo.html'} (open it in any browser, offline), {out / 'descent.png'}, "
        f"{out / 'sequence.png'}, {out / 'run.json'}"
    )
    if run.result.get("partial"):
        raise Interrupted(
            f"after {len(run.result['steps'])} of {scenario.pushes} pushes; wrote them, marked partial, to {out}/"
        )
    if args.keep_open:
        keep_open(meshcat)
    return 0


def parse_seeds(text: str) -> list[int]:
    """Seeds from "0-9", "0,3,5" or "0-2,7"; ValueError naming ``--seeds`` otherwise."""
    out = []
    try:
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            out.extend(range(int(lo), int(hi or lo) + 1))
    except ValueError:
        raise ValueError(f"--seeds: cannot read {text!r}; write seeds as 0-9, 0,3,5 or 0-2,7") from None
    if not out:
        raise ValueError(f"--seeds: {text!r} names no seed (a range is low-high, low <= high)")
    if len(out) > 100_000:
        raise ValueError(f"--seeds: {len(out)} seeds is more than a sweep may run (100,000)")
    return out


# The flags of ``sweep`` that set each run's scenario as they set ``run``'s.
SWEEP_FLAGS = (
    "pushes",
    "resolution",
    "plant",
    "camera",
    "target_fill",
    "horizon",
    "beam",
    "adapt",
    "carrots",
)


def names_of(text: str, flag_name: str, what: str) -> list[str]:
    """The comma-separated names of ``--flag_name``; ValueError when it names none."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ValueError(f"--{flag_name} {text!r} names no {what}; give one or more, separated by commas")
    return names


def check_beam(beam, horizon) -> None:
    """ValueError when ``--beam`` was given for a plan of one push, where it changes nothing."""
    if beam is not None and horizon == 1:
        raise ValueError("--beam does not apply with --horizon 1: a beam search needs a plan of two pushes or more")


def executor_from_args(args):
    from ..util.executor import make_executor

    return make_executor(args.workers, getattr(args, "ray_address", None))


def cmd_sweep(args) -> int:
    """Many closed loops (models x targets x seeds) on the executor; a summary table."""
    from ..loops.core_loop import run_scenario_job
    from ..loops.results import group_runs, summarize_runs
    from ..scenario import ClosedLoopScenario
    from ..scenario_parts import make_model, make_pile, make_target
    from ..util.executor import map_with_progress

    models, targets = names_of(args.models, "models", "model"), names_of(args.targets, "targets", "target")
    check_model_path(models, args.model_path)
    check_outputs(args, files=("json",))
    seeds = parse_seeds(args.seeds)
    check_beam(args.beam, args.horizon)

    def scenario(model, target, seed):
        flags = {name: getattr(args, name) for name in SWEEP_FLAGS}
        flags.update(model=model, target=target, seed=seed, model_path=args.model_path or "")
        return scenario_with_flags(ClosedLoopScenario(), flags)

    first = {model: scenario(model, targets[0], seeds[0]) for model in models}
    workers = sweep_workers(args.workers, args.ray_address, len(models) * len(targets) * len(seeds))
    cost_line = check_cost(sweep_cost(first, len(targets), len(seeds), workers), args.accept_cost)
    jobs = []
    for model in models:
        for target in targets:
            for seed in seeds:
                jobs.append(scenario(model, target, seed).to_dict())  # the flat form a worker rebuilds
        sc = first[model]
        sc.check_memory()
        make_model(sc, make_pile(sc)[0])  # a missing or mismatched model file stops here, not in a worker
    for target in targets:
        make_target(sc.replace(target=target))
    # Started before the work, outside it: an interrupt while Ray starts has kept nothing.
    executor = executor_from_args(args)
    announce(cost_line)
    results = []
    with interrupts.keep_finished():  # the runs that finished are summarised and written, marked partial
        for _, r in map_with_progress(run_scenario_job, jobs, executor, "sweep", not args.no_progress):
            results.append(r)
    partial = len(results) < len(jobs)
    results.sort(key=lambda r: (r["model"], r["target"], r["seed"]))
    print(f"{'model':>9} {'target':>8} {'runs':>4} {'final/initial V_true':>22} {'<= 20%':>7} {'control (ms)':>13}")
    summary = []
    for (model, target), runs in group_runs(results, "model", "target").items():
        s = summarize_runs(runs)
        print(
            f"{model:>9} {target:>8} {s['runs']:>4} {'n/a' if s['mean'] is None else format(s['mean'], '.3f'):>12} +- {s['std']:.3f} "
            f"{s['converged']:>4}/{s['runs']} {1e3 * s['median_control_seconds']:>12.2f}"
        )
        summary.append({"model": model, "target": target, **s})
    if args.json:
        write_result_json(args.json, {"summary": summary, "runs": results, **({"partial": True} if partial else {})})
    if partial:
        raise Interrupted(
            f"after {len(results)} of {len(jobs)} runs"
            + (f"; wrote them, marked partial, to {args.json}" if args.json else "")
        )
    return 0


def cmd_report(args) -> int:
    from ..report.build import build_report, render_report
    from ..report.config import ReportConfig
    from ..report.training import parse_train

    if args.render:
        reject(
            args,
            ("quick", "train", "work", "workers", "ray_address", "section", "plan"),
            "with --render (it reruns nothing)",
        )
        check_outputs(args, folders=("out",))
        print(f"wrote {render_report(args.render, args.out)}")
        return 0
    cfg = ReportConfig.quick() if args.quick else ReportConfig.full()
    train = parse_train(args.train)
    workers = args.workers or 2
    args.out, args.work = args.out or "docs", args.work or "report_work"
    check_outputs(args, folders=("out", "work"))
    if args.plan:
        from ..report.build import print_plan

        reject(args, ("no_progress",), "with --plan (it runs nothing)")
        print_plan(cfg, args.work, workers, args.ray_address, args.section, train)
        return 0
    command = (
        "pile-drake report"
        + (" --quick" if args.quick else "")
        + f" --workers {workers}"
        + (f" --ray-address {args.ray_address}" if args.ray_address else "")
        + (f" --train {','.join(train)}" if train else "")
    )
    if args.section:
        from ..report.build import build_section

        reject(args, ("train",), "with --section (it uses the models the report used)")
        path = build_section(
            cfg,
            args.section,
            args.out,
            args.work,
            workers=workers,
            progress=not args.no_progress,
            command=f"{command} --section {args.section}",
            ray_address=args.ray_address,
        )
        print(f"wrote {path}")
        return 0
    path = build_report(
        cfg,
        args.out,
        args.work,
        workers=workers,
        progress=not args.no_progress,
        command=command,
        train=train,
        ray_address=args.ray_address,
    )
    if path.suffix == ".json":  # interrupted: the sections that finished, marked partial
        raise Interrupted(f"wrote the finished sections, marked partial, to {path}; results.md was not changed")
    print(f"wrote {path}")
    return 0
