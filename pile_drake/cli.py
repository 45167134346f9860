"""The ``pile-drake`` command."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _scenario_from_args(args):
    from .scenario import ClosedLoopScenario, arm_scenario, load_scenario, norm_from_cli

    scenario = load_scenario(args.scenario) if args.scenario else ClosedLoopScenario()
    if getattr(args, "arm", False) and not scenario.arm:
        # The arm's push cycle (slower approach, retreat) unless the YAML set the arm up.
        scenario = arm_scenario(scenario, scenario.camera)
    if getattr(args, "camera", None):
        scenario.camera = args.camera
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
    if getattr(args, "oracle_proposal", None):
        scenario.oracle_proposal = args.oracle_proposal
    if getattr(args, "model_path", None):
        scenario.model_path = args.model_path
    scenario.validate()
    return scenario


def _write_json(path, data):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False))
    tmp.replace(path)  # a crash mid-write never leaves a truncated result file


def _start_meshcat():
    from pydrake.geometry import StartMeshcat

    meshcat = StartMeshcat()
    print(f"Meshcat: open {meshcat.web_url()} in a browser", flush=True)
    return meshcat


def _keep_open(meshcat):
    import time

    print(f"Meshcat stays open at {meshcat.web_url()}; press Ctrl+C to exit.", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass


def cmd_run(args) -> int:
    from .closed_loop import run_closed_loop, summary_line
    from .figures import save_descent_plot, save_image_sequence

    scenario = _scenario_from_args(args)
    meshcat = _start_meshcat() if (args.meshcat or args.record or args.interactive) else None
    run = run_closed_loop(scenario, progress=not args.no_progress, record_images=bool(args.images),
                          meshcat=meshcat, record_html=args.record, interactive=args.interactive)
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
    if args.record:
        print(f"wrote {args.record}")
    if meshcat is not None and args.keep_open:
        _keep_open(meshcat)
    return 0


def cmd_demo(args) -> int:
    """The main job: the closed loop with the shipped switched-linear model in Meshcat,
    recorded to a replay page, with the descent plot and image sequence written."""
    from .closed_loop import run_closed_loop, summary_line
    from .core.targets import make_target
    from .figures import save_descent_plot, save_image_sequence
    from .scenario import ClosedLoopScenario

    scenario = ClosedLoopScenario(seed=args.seed, pushes=args.pushes, model=args.model, target=args.target)
    scenario.pile.count = args.carrots
    scenario.validate()
    out = Path(args.out)
    print(f"pile-drake demo: {scenario.pile.count} carrots, target {scenario.target}, model {scenario.model}, "
          f"{scenario.pushes} pushes; writing {out}/")
    meshcat = _start_meshcat()
    run = run_closed_loop(scenario, progress=True, record_images=True, meshcat=meshcat,
                          record_html=out / "demo.html", interactive=args.interactive)
    _write_json(out / "run.json", run.result)
    mask = make_target(scenario.target, scenario.pile.board, scenario.target_scale).mask(scenario.resolution)
    save_image_sequence(run.images, out / "sequence.png", mask, every=max(1, scenario.pushes // 15),
                        title=summary_line(run.result))
    save_descent_plot([run.result], out / "descent.png")
    print(summary_line(run.result))
    print(f"wrote {out / 'demo.html'} (open it in any browser, offline), {out / 'descent.png'}, "
          f"{out / 'sequence.png'}, {out / 'run.json'}")
    if args.keep_open:
        _keep_open(meshcat)
    return 0


def cmd_collect(args) -> int:
    from .core.collect import CollectConfig
    from .core.dataset import PushDataset, collect

    config = CollectConfig(kind=args.kind, samples=args.samples, seed=args.seed, resolution=args.resolution,
                           chunk=args.chunk)
    if args.carrots:
        lo, _, hi = args.carrots.partition("-")
        config.carrots_min, config.carrots_max = int(lo), int(hi or lo)
        config.validate()
    path = collect(config, args.out, workers=args.workers, progress=not args.no_progress, executor=_executor(args))
    data = PushDataset(path)
    print(f"{args.out}: {len(data)} {config.kind} pairs at {config.resolution}x{config.resolution}"
          f"{'' if data.complete else ' (incomplete)'}")
    return 0


def _executor(args):
    from .core.executor import make_executor

    return make_executor(args.workers, getattr(args, "ray_address", None))


def cmd_fit(args) -> int:
    from .core.dataset import PushDataset
    from .foresight.fit_linear import fit_switched_linear

    data = PushDataset(args.data)
    arrays = data.arrays()
    support = args.support or ("local" if args.method == "nnls" else "full")
    print(f"fitting {args.method} ({support} support) switched-linear model on {len(arrays['action'])} pairs of {args.data}")
    model = fit_switched_linear(arrays, data.config.action_grid.lengths, args.method, data.config.pile.board,
                                workers=args.workers, progress=not args.no_progress,
                                training_set=f"{Path(args.data).name} (kind {data.config.kind}, seed {data.config.seed})",
                                support=support, executor=_executor(args), bar_width=data.config.pile.bar_width)
    if args.test:
        from .foresight.evaluation import prediction_errors, summarize

        model.metadata["test"] = {"set": Path(args.test).name, **summarize(prediction_errors(model, PushDataset(args.test).arrays()))}
    npz, sidecar = model.save(args.out)
    print(f"wrote {npz} and {sidecar} ({model.metadata['fit_seconds']:.1f} s of fitting)")
    return 0


def _load_models(names, resolution, board):
    from .foresight import make_model

    if "oracle" in names:
        raise ValueError("the oracle needs the true pile, not a test image: it cannot be evaluated on a dataset")
    return {name: make_model(name, board=board, resolution=resolution) for name in names}


def cmd_evaluate(args) -> int:
    from .core.dataset import PushDataset
    from .foresight.evaluation import lstsq_comparison, prediction_errors, summarize

    if args.what == "prediction":
        test = PushDataset(args.test)
        arrays = test.arrays()
        models = _load_models([m.strip() for m in args.models.split(",") if m.strip()], test.resolution,
                              test.config.pile.board)
        result = {"n": int(len(arrays["action"])), "test": str(args.test), "models": {}}
        for name, model in models.items():
            result["models"][name] = {k: v for k, v in summarize(prediction_errors(model, arrays)).items() if k != "n"}
        print(f"{'model':>10} {'mean ||.||_F':>13} {'std':>8}   ({result['n']} pairs of {args.test})")
        for name, r in result["models"].items():
            print(f"{name:>10} {r['mean_frobenius']:>13.4f} {r['std_frobenius']:>8.4f}")
    else:
        from .figures import save_lstsq_chart

        data = PushDataset(args.data)
        lengths = data.config.action_grid.lengths
        length = lengths[len(lengths) // 2] if args.length is None else args.length
        result = lstsq_comparison(data.arrays(), length, data.config.pile.board, args.train, args.test_pairs,
                                  seed=args.seed, workers=args.workers, progress=not args.no_progress)
        print(f"least squares, push length {length} m, {args.train}/{args.test_pairs} split")
        print(f"{'method':>9} {'test mean':>10} {'test std':>9} {'train rms':>10} {'KKT res.':>9} {'fit (s)':>8}")
        for name, r in result["results"].items():
            print(f"{name:>9} {r['mean_frobenius']:>10.4f} {r['std_frobenius']:>9.4f} {r.get('train_frobenius', float('nan')):>10.4f} "
                  f"{r.get('kkt_residual', float('nan')):>9.1e} {r.get('fit_seconds', 0.0):>8.1f}")
        if args.plot:
            save_lstsq_chart(result, args.plot)
            print(f"wrote {args.plot}")
    if args.json:
        _write_json(args.json, result)
    return 0


def cmd_inspect(args) -> int:
    from .figures import save_kernel_figure
    from .foresight.registry import shipped_model_path
    from .foresight.switched_linear import SwitchedLinearModel

    model = SwitchedLinearModel.load(args.model_path or shipped_model_path("linear"))
    out = Path(args.out)
    bins = range(len(model.lengths)) if args.bin is None else [args.bin]
    for b in bins:
        path = out / f"kernels_l{model.lengths[b]:.2f}.png"
        save_kernel_figure(model, path, b)
        print(f"wrote {path}")
    return 0


def parse_seeds(text: str) -> list[int]:
    """Seeds from "0-9", "0,3,5" or "0-2,7"."""
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def cmd_sweep(args) -> int:
    """Many closed loops (models x targets x seeds) on the executor; a summary table."""
    import dataclasses
    import statistics

    from .core.executor import map_with_progress
    from .core.loop import run_scenario_job
    from .scenario import ClosedLoopScenario

    jobs = []
    for model in args.models.split(","):
        for target in args.targets.split(","):
            for seed in parse_seeds(args.seeds):
                sc = ClosedLoopScenario(model=model.strip(), target=target.strip(), seed=seed, pushes=args.pushes,
                                        resolution=args.resolution, model_path=args.model_path or "")
                sc.pile.count = args.carrots
                sc.validate()
                jobs.append(dataclasses.asdict(sc))
    results = [r for _, r in map_with_progress(run_scenario_job, jobs, _executor(args), "sweep", not args.no_progress)]
    results.sort(key=lambda r: (r["model"], r["target"], r["seed"]))
    print(f"{'model':>9} {'target':>8} {'runs':>4} {'final/initial V_true':>22} {'<= 20%':>7} {'control (ms)':>13}")
    groups = {}
    for r in results:
        groups.setdefault((r["model"], r["target"]), []).append(r)
    summary = []
    for (model, target), rs in groups.items():
        ratios = [r["final"]["V_true"] / r["initial"]["V_true"] for r in rs]
        ctrl = statistics.median(s["control_seconds"] for r in rs for s in r["steps"]) if rs[0]["steps"] else 0.0
        ok = sum(x <= 0.2 for x in ratios)
        spread = statistics.pstdev(ratios) if len(ratios) > 1 else 0.0
        print(f"{model:>9} {target:>8} {len(rs):>4} {statistics.mean(ratios):>12.3f} +- {spread:.3f} {ok:>4}/{len(rs)} {1e3 * ctrl:>12.2f}")
        summary.append({"model": model, "target": target, "runs": len(rs), "ratios": ratios, "converged": ok,
                        "median_control_seconds": ctrl})
    if args.json:
        _write_json(args.json, {"summary": summary, "runs": results})
    return 0


def cmd_train(args) -> int:
    from .core.dataset import PushDataset
    from .figures import save_training_curves
    from .foresight.dvf import train_dvf

    data = PushDataset(args.data)
    arrays = data.arrays()
    if args.max_samples:
        arrays = {k: v[: args.max_samples] for k, v in arrays.items()}
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    meta = train_dvf(args.kind, arrays, data.config.action_grid.lengths, data.config.pile.board, args.out,
                     epochs=args.epochs, restarts=args.restarts, lr=args.lr, step=args.step, batch_size=args.batch_size,
                     seed=args.seed, progress=not args.no_progress, half=args.half)
    curves = Path(args.out).parent / f"{Path(args.out).name}_training.png"
    histories = meta.get("histories") or [meta["history"]]
    save_training_curves(histories, curves, title=f"{args.kind}: {meta['training_pairs']} pairs")
    print(f"wrote {args.out} and {curves}")
    return 0


def cmd_report(args) -> int:
    from .report.build import build_report, render_report
    from .report.config import ReportConfig
    from .report.training import parse_train

    if args.render:
        print(f"wrote {render_report(args.render, args.out)}")
        return 0
    cfg = ReportConfig.quick() if args.quick else ReportConfig.full()
    train = parse_train(args.train)
    command = "pile-drake report" + (" --quick" if args.quick else "") + (f" --train {','.join(train)}" if train else "")
    path = build_report(cfg, args.out or "docs", args.work, workers=args.workers, progress=not args.no_progress,
                        command=command, train=train)
    print(f"wrote {path}")
    return 0


def _add_executor_args(parser, what: str) -> None:
    parser.add_argument("--workers", type=int, default=1, help="local worker processes")
    parser.add_argument("--ray-address", help=f"{what} on Ray: 'auto' (running cluster), 'local' (start one) or an address")


def build_parser() -> argparse.ArgumentParser:
    from .foresight.registry import ORACLE_PROPOSALS

    parser = argparse.ArgumentParser(prog="pile-drake", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run the closed loop and report per-push figures")
    run.add_argument("--scenario", help="scenario YAML (fields of ClosedLoopScenario); flags override it")
    run.add_argument("--model", help="foresight model: linear, object-centric, oracle, identity")
    run.add_argument("--model-path", help="file of a learned model (default: the shipped one)")
    run.add_argument("--target", help="square, circle, pentagon, L, ring, or a mask image path")
    run.add_argument("--carrots", type=int, help="number of carrot pieces (default 100)")
    run.add_argument("--pushes", type=int, help="number of pushes (default 30)")
    run.add_argument("--seed", type=int, help="pile seed (default 0)")
    run.add_argument("--resolution", type=int, help="image resolution N (default 32)")
    run.add_argument("--norm", help="distance p-norm: 1, 2 or inf (default 2)")
    run.add_argument("--oracle-subset", type=int, help="max candidate pushes the oracle simulates per step")
    run.add_argument("--oracle-proposal", choices=ORACLE_PROPOSALS,
                     help="which candidates the oracle simulates: those this shipped model predicts best, random, "
                          "or auto (default: linear where a shipped model fits the board and resolution)")
    run.add_argument("--arm", action="store_true",
                     help="the iiwa arm executes the pushes (push period 6 s; see docs/arm.md)")
    run.add_argument("--camera", choices=["raster", "rendered"],
                     help="pile image from the raster camera (default) or a rendered RGB camera + colour threshold")
    run.add_argument("--json", help="write the run's figures to this JSON file")
    run.add_argument("--images", help="write the image sequence to this PNG")
    run.add_argument("--plot", help="write the descent curve to this PNG")
    run.add_argument("--meshcat", action="store_true", help="show the loop in Meshcat (prints the URL)")
    run.add_argument("--record", help="record the run to this self-contained HTML replay (implies --meshcat)")
    run.add_argument("--interactive", action="store_true",
                     help="pause before every push for the Meshcat controls (step, run, stop, action sliders)")
    run.add_argument("--keep-open", action="store_true", help="keep Meshcat serving after the run, until Ctrl+C")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    col = sub.add_parser("collect", help="collect (image, action, image) pairs into a zarr store")
    col.add_argument("--kind", choices=["push-frame", "random"], required=True,
                     help="push-frame: per push-length bin, aimed at the pile; random: uniform over the grid")
    col.add_argument("--samples", type=int, required=True)
    col.add_argument("--seed", type=int, default=0)
    col.add_argument("--out", required=True, help="zarr store path (resumed if it exists with the same arguments)")
    _add_executor_args(col, "collect")
    col.add_argument("--resolution", type=int, default=32)
    col.add_argument("--chunk", type=int, default=50, help="samples per chunk (the unit of writing and resuming)")
    col.add_argument("--carrots", help="piece count range, e.g. 30-200 (the default)")
    col.add_argument("--no-progress", action="store_true")
    col.set_defaults(func=cmd_collect)

    fit = sub.add_parser("fit", help="fit a switched-linear model on a push-frame dataset")
    fit.add_argument("--data", required=True, help="push-frame zarr store (pile-drake collect --kind push-frame)")
    fit.add_argument("--method", default="nnls", choices=["ols", "nnls", "rowsum", "colsum"])
    fit.add_argument("--out", required=True, help="model path (.npz; a .json sidecar is written beside it)")
    fit.add_argument("--test", help="random-action zarr store to record the model's test error in its metadata")
    fit.add_argument("--support", choices=["local", "full"],
                     help="nnls row support: local (default for nnls: the push-frame neighbourhood a pixel's mass "
                          "can come from) or full (every entry, as in the paper; the only choice for other methods)")
    _add_executor_args(fit, "fit the rows")
    fit.add_argument("--no-progress", action="store_true")
    fit.set_defaults(func=cmd_fit)

    ev = sub.add_parser("evaluate", help="prediction error of models, or the least-squares comparison")
    ev.add_argument("what", choices=["prediction", "lstsq"])
    ev.add_argument("--models", default="identity,linear", help="comma-separated model names (prediction)")
    ev.add_argument("--test", help="random-action zarr store (prediction)")
    ev.add_argument("--data", help="push-frame zarr store (lstsq)")
    ev.add_argument("--length", type=float, help="push length whose pairs are compared (lstsq; default the middle bin)")
    ev.add_argument("--train", type=int, default=800)
    ev.add_argument("--test-pairs", type=int, default=200)
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--workers", type=int, default=1)
    ev.add_argument("--plot", help="bar chart PNG (lstsq)")
    ev.add_argument("--json")
    ev.add_argument("--no-progress", action="store_true")
    ev.set_defaults(func=cmd_evaluate)

    ins = sub.add_parser("inspect", help="figures of a model's internals")
    ins.add_argument("what", choices=["kernels"])
    ins.add_argument("--model-path", help="switched-linear .npz (default: the shipped model)")
    ins.add_argument("--bin", type=int, help="push-length bin (default: all)")
    ins.add_argument("--out", default="kernels", help="output folder")
    ins.set_defaults(func=cmd_inspect)

    tr = sub.add_parser("train", help="train DVF-Original or DVF-Affine (resumable)")
    tr.add_argument("kind", choices=["dvf-original", "dvf-affine"])
    tr.add_argument("--data", required=True, help="random-action store (dvf-original) or push-frame store (dvf-affine)")
    tr.add_argument("--out", required=True, help="model path (no suffix); checkpoints go to <out>.ckpt/")
    tr.add_argument("--epochs", type=int, default=500, help="epochs per round (the paper: 500)")
    tr.add_argument("--restarts", type=int, default=2, help="rounds, each restarting the StepLR schedule (the paper: 2)")
    tr.add_argument("--lr", type=float, default=0.01)
    tr.add_argument("--step", type=int, default=100, help="StepLR: multiply the rate by 0.1 every this many epochs")
    tr.add_argument("--batch-size", type=int, default=64)
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--max-samples", type=int, help="use only the first N pairs")
    tr.add_argument("--threads", type=int, help="torch CPU threads")
    tr.add_argument("--half", action="store_true", help="store the final weights as float16 (half the size)")
    tr.add_argument("--no-progress", action="store_true")
    tr.set_defaults(func=cmd_train)

    sw = sub.add_parser("sweep", help="closed loops over models x targets x seeds, in parallel (local pool or Ray)")
    sw.add_argument("--models", default="linear")
    sw.add_argument("--targets", default="square")
    sw.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,3,5")
    sw.add_argument("--pushes", type=int, default=30)
    sw.add_argument("--carrots", type=int, default=100)
    sw.add_argument("--resolution", type=int, default=32)
    sw.add_argument("--model-path", help="a learned model's file (default: the shipped one)")
    _add_executor_args(sw, "run")
    sw.add_argument("--json")
    sw.add_argument("--no-progress", action="store_true")
    sw.set_defaults(func=cmd_sweep)

    demo = sub.add_parser("demo", help="the main job: the closed loop in Meshcat, demo.html and figures in --out")
    demo.add_argument("--out", default="demo_out", help="output folder (default demo_out)")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--carrots", type=int, default=100)
    demo.add_argument("--pushes", type=int, default=30)
    demo.add_argument("--model", default="linear", help="foresight model (default: the shipped switched-linear one)")
    demo.add_argument("--target", default="square")
    demo.add_argument("--interactive", action="store_true", help="pause before every push for the Meshcat controls")
    demo.add_argument("--keep-open", action="store_true", help="keep Meshcat serving after the run, until Ctrl+C")
    demo.set_defaults(func=cmd_demo)

    rep = sub.add_parser("report", help="regenerate docs/results.md: the paper's tables and figures, and more")
    rep.add_argument("--quick", action="store_true", help="the reduced run (under 30 minutes on 2 cores)")
    rep.add_argument("--out", help="folder of results.md and results/ (default docs)")
    rep.add_argument("--work", default="report_work", help="datasets and refitted models (default report_work)")
    rep.add_argument("--workers", type=int, default=2, help="local worker processes")
    rep.add_argument("--train", help="models to train on this run's data and evaluate instead of the shipped ones: "
                                     "a comma list of linear, object-centric, dvf-affine, dvf-original, or all "
                                     "(DVF: hours on 2 cores in the full run)")
    rep.add_argument("--render", metavar="RESULTS_JSON",
                     help="only rewrite results.md from a run's results/results.json (no experiment is rerun)")
    rep.add_argument("--no-progress", action="store_true")
    rep.set_defaults(func=cmd_report)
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
