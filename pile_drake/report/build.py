"""Runs every study of the report (:data:`.studies.STUDIES`, in order) and writes
``results.md`` with its figures."""

from __future__ import annotations

import dataclasses
import json
import time
from datetime import UTC, datetime
from pathlib import Path

from ..util import interrupts
from ..util.files import atomic_write_json, atomic_write_text
from .config import ReportConfig
from .markdown import markdown
from .studies import BY_KEY, STUDIES
from .study import Context


class _Timer:
    """Each study's wall seconds (``seconds``) and what it measurably cost (``measured``):
    the tasks it ran on the executor, their seconds and CPU seconds where they ran, and
    the head's own CPU seconds (less those of tasks that ran on the head)."""

    def __init__(self, executor=None):
        self.seconds, self.measured = {}, {}
        self.clock = getattr(executor, "clock", None)

    def run(self, name, fn, *args, **kwargs):
        before = self.clock.snapshot() if self.clock else None
        t, cpu = time.perf_counter(), time.process_time()
        try:
            out = fn(*args, **kwargs)
        finally:  # an interrupted study's cost too: what the partial results record
            self.seconds[name] = time.perf_counter() - t
            head = time.process_time() - cpu
            if before is not None:
                after = self.clock.snapshot()
                took = {k: after[k] - before[k] for k in after}
                self.measured[name] = {
                    "wall_seconds": self.seconds[name],
                    "tasks": took["tasks"],
                    "task_seconds": took["seconds"],
                    "cpu_seconds": took["cpu_seconds"] + head - took["cpu_here"],
                }
        print(f"report: {name} done in {self.seconds[name]:.0f} s", flush=True)
        return out

    def totals(self) -> dict:
        """The run's measured totals, and per study."""
        m = self.measured.values()
        return {
            "tasks": sum(x["tasks"] for x in m),
            "task_seconds": sum(x["task_seconds"] for x in m),
            "cpu_seconds": sum(x["cpu_seconds"] for x in m),
            "wall_seconds": sum(x["wall_seconds"] for x in m),
            "sections": dict(self.measured),
        }


def build_report(
    cfg: ReportConfig,
    out_dir,
    work_dir,
    workers: int = 2,
    progress: bool = True,
    command: str = "pile-drake report",
    train: tuple[str, ...] = (),
    ray_address: str | None = None,
) -> Path:
    """Run the report's experiments with ``cfg`` (datasets in ``work_dir``) and write
    ``out_dir/results.md`` and ``out_dir/results/*.png``; returns the markdown's path.
    ``train`` names models (of :data:`.training.TRAINABLE`) to fit on this run's data and
    evaluate instead of the shipped ones. ``ray_address`` runs the closed loops on Ray
    (:func:`~pile_drake.util.executor.make_executor`) instead of ``workers`` local ones;
    only this process reads and writes ``work_dir`` and ``out_dir``.

    Interrupted (Ctrl-C, SIGTERM), it writes the sections that finished, marked
    ``"partial": true``, to ``results/results.partial.json`` and returns that path; the
    last complete ``results.md`` and ``results.json`` stay as they were."""
    from ..util.executor import make_executor

    out_dir, work_dir = Path(out_dir), Path(work_dir)
    claim_work(work_dir, cfg)
    fig_dir = out_dir / "results"
    fig_dir.mkdir(parents=True, exist_ok=True)
    executor = make_executor(workers, ray_address)
    ctx = Context(cfg, work_dir, fig_dir, executor, workers, progress, tuple(train))
    plan = announce_plan(cfg, work_dir, executor, train=train)
    timer = _Timer(executor)
    started = time.perf_counter()
    done = {}

    def head():
        return {
            "config": {k: v for k, v in cfg.__dict__.items()},
            "seconds": timer.seconds,
            "total_seconds": time.perf_counter() - started,
            "run": {"command": command, "workers": workers, "generated": _now()},
            "plan": plan,
            "measured": timer.totals(),
        }

    with interrupts.keep_finished() as stop:
        results = _run_studies(ctx, timer, done)
    if stop:
        path = fig_dir / "results.partial.json"
        atomic_write_json(path, {**head(), **done, "partial": True}, indent=1, default=str)
        return path
    results = {**head(), **results}
    atomic_write_json(fig_dir / "results.json", results, indent=1, default=str)
    return _write_markdown(out_dir, markdown(cfg, results))


def executor_workers(executor) -> int:
    """The workers ``executor`` runs tasks on at once (a Ray cluster's CPUs)."""
    return max(1, int(executor.workers))


def _plans(cfg, work_dir, executor, keys=None, train=()) -> tuple[list, int, str]:
    """The cost model's plans (:mod:`.plan`) of a run of ``cfg`` on ``executor``, its
    workers, and the plans as a table."""
    from .plan import plan_report, render_plan

    n = executor_workers(executor)
    plans = plan_report(cfg, work_dir, n, keys=keys, train=train, threads=executor.threads_per_worker)
    return plans, n, render_plan(plans, n, work_where(executor))


def announce_plan(cfg, work_dir, executor, keys=None, train=()) -> dict:
    """The cost model's plan of this run, printed before any work, and its record for
    ``results.json``."""
    from .plan import plan_record

    plans, n, table = _plans(cfg, work_dir, executor, keys, train)
    print(f"report: the cost model's plan, {work_where(executor)}:\n{table}", flush=True)
    return plan_record(plans, n)


def print_plan(cfg, work_dir, workers: int = 2, ray_address=None, section=None, train=()) -> None:
    """``pile-drake report --plan``: the plan of a report (or of ``section``) of ``cfg`` in
    ``work_dir`` on ``workers`` local workers or the Ray cluster at ``ray_address``, and
    the most CPUs it can use; nothing is run or written."""
    from ..util.executor import make_executor
    from .plan import speedup_bound

    if section is not None:
        _check_section(section)
    claim_work(work_dir, cfg, write=False)
    plans, _, table = _plans(
        cfg, work_dir, make_executor(workers, ray_address), None if section is None else (section,), train
    )
    print(f"{cfg.name} report{f', section {section}' if section else ''} in {str(work_dir)!r}:")
    print(table)
    bound = speedup_bound(plans)
    print(
        f"CPU time is the tasks' expected seconds; a kept task (a closed loop, a collected chunk, a fit the work "
        f"folder holds) costs none. It keeps at most {bound:.0f} CPUs busy on average (its CPU time over its "
        "longest chain of tasks, one after another): more CPUs than that shorten it little."
    )


def work_where(executor) -> str:
    """The workers of ``executor`` in words: ``2 workers``, ``Ray, 64 CPUs``."""
    n = executor_workers(executor)
    return f"Ray, {n} CPUs" if hasattr(executor, "ray") else f"{n} worker{'s' if n > 1 else ''}"


WORK_CONFIG = "report_config.json"


def claim_work(work_dir: Path, cfg: ReportConfig, write: bool = True) -> None:
    """Make ``work_dir`` the work folder of reports of ``cfg``, or refuse it, before any
    work, when it holds the work of a report of another configuration: its datasets,
    fits and training checkpoints would be resumed as if they were this run's. Without
    ``write``, only the refusal."""
    path = Path(work_dir) / WORK_CONFIG
    wanted = json.loads(json.dumps(dataclasses.asdict(cfg)))
    if path.is_file():
        try:
            found = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            found = None
        if not isinstance(found, dict):
            raise ValueError(f"--work {str(work_dir)!r} has a damaged {WORK_CONFIG}; delete the folder to start afresh")
        differ = [k for k in {**wanted, **found} if k != "name" and found.get(k) != wanted.get(k)]  # field order
        if differ or found.get("name") != cfg.name:
            shown = ", ".join(differ[:4]) + (f" and {len(differ) - 4} more" if len(differ) > 4 else "") or "name"
            raise ValueError(
                f"--work {str(work_dir)!r} holds the work of a {found.get('name')!r} report, not of this "
                f"{cfg.name!r} one ({shown} differ): run that report to resume it, or give another --work "
                f"(or delete {str(work_dir)!r}) to start afresh"
            )
        return
    if write:
        atomic_write_json(path, wanted)


def _run_studies(ctx: Context, timer: _Timer, done: dict) -> dict:
    """Every study in order; each one's JSON-ready numbers go into ``done`` as soon as it
    finishes (what an interrupted run keeps). What a study leaves in effect for the rest
    of the run (the trained models) ends with the run."""
    with ctx.models:
        for study in STUDIES:
            if study.idle is not None:
                done[study.key] = study.idle
            if not study.wanted(ctx):
                continue
            numbers = timer.run(study.title, study.run, ctx)
            if study.key:
                done[study.key] = numbers
    return dict(done)


#: sections ``pile-drake report --section NAME`` reruns alone
SECTIONS = tuple(s.key for s in STUDIES if s.alone)


def _check_section(name: str) -> None:
    if name not in SECTIONS:
        raise ValueError(f"--section: unknown section {name!r}; sections that run alone: {', '.join(SECTIONS)}")


def build_section(
    cfg: ReportConfig,
    name: str,
    out_dir,
    work_dir,
    workers: int = 2,
    progress: bool = True,
    command: str = "pile-drake report",
    ray_address: str | None = None,
) -> Path:
    """Run one section (of :data:`SECTIONS`) and put its numbers into the last complete
    run's ``results/results.json`` (the other sections stay as they were), then write
    ``results.md`` again. An interrupted section changes neither file (its finished runs
    stay in ``work_dir`` and are not run again)."""
    from ..util.executor import make_executor

    _check_section(name)
    study = BY_KEY[name]
    out_dir, work_dir = Path(out_dir), Path(work_dir)
    path = out_dir / "results" / "results.json"
    try:
        results = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(
            f"--section needs a complete report's {str(path)!r} to add to ({err}); run 'pile-drake report' first"
        ) from None
    claim_work(work_dir, cfg)
    executor = make_executor(workers, ray_address)
    plan = announce_plan(cfg, work_dir, executor, keys=(name,))
    timer = _Timer(executor)
    ctx = Context(cfg, work_dir, path.parent, executor, workers, progress)
    results[name] = timer.run(study.title, study.run, ctx)
    results["seconds"] = {**results.get("seconds", {}), **timer.seconds}
    results.setdefault("plan", {}).setdefault("sections", {}).update(plan["sections"])
    results.setdefault("measured", {}).setdefault("sections", {}).update(timer.measured)
    results.setdefault("sections_run_later", {})[name] = {
        "command": command,
        "workers": workers,
        "generated": _now(),
        "config": cfg.name,
    }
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
    r["run"] = {
        "command": "pile-drake report",
        "workers": "?",
        "generated": _now(results_json.stat().st_mtime),
        **r.get("run", {}),
    }
    out_dir = Path(out_dir) if out_dir else results_json.parent.parent
    return _write_markdown(out_dir, markdown(cfg, r))


def _now(timestamp: float | None = None) -> str:
    when = datetime.now(UTC) if timestamp is None else datetime.fromtimestamp(timestamp, UTC)
    return when.strftime("%Y-%m-%d %H:%M UTC")


def _write_markdown(out_dir: Path, md: str) -> Path:
    return atomic_write_text(Path(out_dir) / "results.md", md)
