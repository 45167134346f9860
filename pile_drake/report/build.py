"""Runs every section of the report and writes ``results.md`` with its figures."""

from __future__ import annotations

import dataclasses
import json
import time
from datetime import datetime, timezone
from pathlib import Path

from ..util import interrupts
from ..util.files import atomic_write_json, atomic_write_text
from . import adaptation_study, planning_study, sections, training, transfer
from .config import ReportConfig
from .markdown import markdown


class _Timer:
    def __init__(self):
        self.seconds = {}

    def run(self, name, fn, *args, **kwargs):
        t = time.perf_counter()
        out = fn(*args, **kwargs)
        self.seconds[name] = time.perf_counter() - t
        print(f"report: {name} done in {self.seconds[name]:.0f} s", flush=True)
        return out


def build_report(cfg: ReportConfig, out_dir, work_dir, workers: int = 2, progress: bool = True,
                 command: str = "pile-drake report", train: tuple[str, ...] = ()) -> Path:
    """Run the report's experiments with ``cfg`` (datasets in ``work_dir``) and write
    ``out_dir/results.md`` and ``out_dir/results/*.png``; returns the markdown's path.
    ``train`` names models (of :data:`training.TRAINABLE`) to fit on this run's data and
    evaluate instead of the shipped ones.

    Interrupted (Ctrl-C, SIGTERM), it writes the sections that finished, marked
    ``"partial": true``, to ``results/results.partial.json`` and returns that path; the
    last complete ``results.md`` and ``results.json`` stay as they were."""
    from ..util.executor import make_executor

    out_dir, work_dir = Path(out_dir), Path(work_dir)
    fig_dir = out_dir / "results"
    fig_dir.mkdir(parents=True, exist_ok=True)
    work_dir.mkdir(parents=True, exist_ok=True)
    executor = make_executor(workers)
    timer = _Timer()
    started = time.perf_counter()
    done = {}

    def head():
        return {"config": {k: v for k, v in cfg.__dict__.items()}, "seconds": timer.seconds,
                "total_seconds": time.perf_counter() - started,
                "run": {"command": command, "workers": workers, "generated": _now()}}

    try:
        results = _run_sections(cfg, fig_dir, work_dir, workers, progress, train, executor, timer, done)
    except BaseException as err:
        if not interrupts.is_interrupt(err):
            raise
        path = fig_dir / "results.partial.json"
        atomic_write_json(path, {**head(), **done, "partial": True}, indent=1, default=str)
        return path
    results = {**head(), **results}
    atomic_write_json(fig_dir / "results.json", results, indent=1, default=str)
    return _write_markdown(out_dir, markdown(cfg, results))


def _run_sections(cfg, fig_dir, work_dir, workers, progress, train, executor, timer, done: dict) -> dict:
    """Every section in order; each one's JSON-ready numbers go into ``done`` as soon as it
    finishes (what an interrupted run keeps)."""
    def keep(key, value, shown=None):
        done[key] = value if shown is None else shown
        return value

    data = timer.run("datasets", sections.collect_data, cfg, work_dir, executor, progress)
    keep("datasets", None, {k: {kk: vv for kk, vv in v.items() if kk != "data"} for k, v in data.items()})
    keep("lstsq", timer.run("least squares", sections.lstsq_section, cfg, data["push-frame"], fig_dir, workers,
                            progress))
    refit = timer.run("refit", sections.refit_models, data["push-frame"], work_dir, workers, progress, executor)
    trained = keep("training", {"dir": None, "trained": {}})
    if train:
        trained = keep("training", timer.run("training", training.train_models, train, cfg, data, refit, work_dir,
                                             executor, progress))
    with training.using_models(trained["dir"]):
        keep("prediction", timer.run("prediction table", sections.prediction_section, data["random"], refit,
                                     fig_dir, "linear" not in train))
        keep("kernels", timer.run("kernels", sections.kernel_section, fig_dir))
        loops = timer.run("closed loops", sections.loop_section, cfg, fig_dir, executor, progress)
        keep("loops", None, {str(k): v["summary"] for k, v in loops.items()})
        keep("targets", timer.run("targets", sections.target_section, cfg, work_dir, fig_dir, executor, progress))
        keep("compute", timer.run("compute", sections.compute_section, cfg))
        keep("arm", timer.run("arm", sections.arm_section, cfg, progress))
        keep("generalisation", timer.run("generalisation", sections.generalisation_section, cfg, executor, progress))
        keep("ranking", timer.run("ranking", sections.ranking_section, cfg, fig_dir))
        keep("transfer", timer.run("transfer", transfer.transfer_section, cfg, work_dir, fig_dir, workers, executor,
                                   progress))
        keep("planning", timer.run("planning", planning_study.planning_section, cfg, work_dir, fig_dir, executor,
                                   progress))
        keep("adaptation", timer.run("adaptation", adaptation_study.adaptation_section, cfg, work_dir, fig_dir,
                                     executor, progress, workers))
    return dict(done)


#: sections ``pile-drake report --section NAME`` reruns alone
SECTIONS = ("transfer", "planning", "adaptation")


def build_section(cfg: ReportConfig, name: str, out_dir, work_dir, workers: int = 2, progress: bool = True,
                  command: str = "pile-drake report") -> Path:
    """Run one section (of :data:`SECTIONS`) and put its numbers into the last complete
    run's ``results/results.json`` (the other sections stay as they were), then write
    ``results.md`` again. An interrupted section changes neither file (its finished runs
    stay in ``work_dir`` and are not run again)."""
    from ..util.executor import make_executor

    if name not in SECTIONS:
        raise ValueError(f"--section: unknown section {name!r}; sections that run alone: {', '.join(SECTIONS)}")
    out_dir, work_dir = Path(out_dir), Path(work_dir)
    path = out_dir / "results" / "results.json"
    try:
        results = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"--section needs a complete report's {str(path)!r} to add to ({err}); run "
                         "'pile-drake report' first") from None
    work_dir.mkdir(parents=True, exist_ok=True)
    timer = _Timer()
    executor = make_executor(workers)
    if name == "transfer":
        results["transfer"] = timer.run("transfer", transfer.transfer_section, cfg, work_dir, path.parent, workers,
                                        executor, progress)
    elif name == "planning":
        results["planning"] = timer.run("planning", planning_study.planning_section, cfg, work_dir, path.parent,
                                        executor, progress)
    else:
        results["adaptation"] = timer.run("adaptation", adaptation_study.adaptation_section, cfg, work_dir,
                                          path.parent, executor, progress, workers)
    results["seconds"] = {**results.get("seconds", {}), **timer.seconds}
    results.setdefault("sections_run_later", {})[name] = {"command": command, "workers": workers,
                                                          "generated": _now(), "config": cfg.name}
    atomic_write_json(path, results, indent=1, default=str)
    return _write_markdown(out_dir, markdown(cfg, results))


def render_report(results_json, out_dir=None) -> Path:
    """Write ``results.md`` again from a run's ``results/results.json`` (by default beside
    it, in the folder above ``results/``) without rerunning anything: for a change of the
    report's text or tables. The numbers, the run's command and its time are the run's."""
    results_json = Path(results_json)
    try:
        r = json.loads(results_json.read_text())
        known = {f.name for f in dataclasses.fields(ReportConfig)}  # options of older versions are dropped
        cfg = ReportConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in r["config"].items() if k in known})
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{str(results_json)!r} is not a report's results.json: {err}") from None
    # runs from before the run was recorded: the file's time, the command unknown
    r["run"] = {"command": "pile-drake report", "workers": "?", "generated": _now(results_json.stat().st_mtime),
                **r.get("run", {})}
    out_dir = Path(out_dir) if out_dir else results_json.parent.parent
    return _write_markdown(out_dir, markdown(cfg, r))


def _now(timestamp: float | None = None) -> str:
    when = datetime.now(timezone.utc) if timestamp is None else datetime.fromtimestamp(timestamp, timezone.utc)
    return when.strftime("%Y-%m-%d %H:%M UTC")


def _write_markdown(out_dir: Path, md: str) -> Path:
    return atomic_write_text(Path(out_dir) / "results.md", md)
