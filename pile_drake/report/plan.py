"""The report's cost model: before any work, the tasks each section runs, the CPU-seconds
they are expected to take, and the wall time that makes on N workers.

Every study lists its work (its ``plan``) as :class:`Batch` es, in the order it runs
them: a map of tasks on the executor (every task of one finishes before the next batch
starts) or work on the head alone. What a task is expected to take comes from what this
work folder holds, else from the per-unit costs measured once on the project's machine:

- a closed loop: the seconds per push that kept loops of its kind (model, engine, camera,
  horizon, pieces) took in this work folder, else :func:`pile_drake.loops.costs.push_seconds`,
  and its start;
- a collection chunk, a fit, a study's work on the head: :data:`UNIT_SECONDS`.

A task the folder already holds (a kept closed loop, a collected chunk, a fitted model)
is counted as kept and costs nothing: a resumed report is planned as what is left.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from ..loops.costs import duration, flat_run_seconds

# Measured (December 2026) on the project's machine (2 x86 cores; benchmarks/unit_costs.py
# and the quick report's sections), seconds of:
UNIT_SECONDS = {
    "pair": {"pymunk": 0.07, "multibody": 5.0},  # collecting one pair of 30-200 pieces (a pile, a push, two images)
    "fit pair": 0.006,  # the local-support NNLS fit at 32 x 32, per training pair
    "lstsq": 0.58,  # the four least-squares fits, per training pair at 32 x 32 (x (N / 32)^4)
    "lstsq start": 5.5,
    "prediction": 3.0,  # the prediction table: loading the models
    "prediction pair": 0.007,  # and every model's prediction of one test pair
    "kernels": 1.0,
    "compute": 3.0,  # the compute study: loading the models
    "compute repeat": 12.5,  # and one greedy step of every model (the DVF models' 12 s)
    "ranking": 2.0,  # the ranking study: loading the models
    "ranking push": 0.03,  # and one simulated push with every model's score of it
    "train pair epoch": 0.004,  # a DVF network's epoch, per training pair
    "object-centric pair": 0.001,  # the object-centric fit, per training pair
}
# Starting a map's worker processes on the local pool (spawned, importing the cores: each
# map starts its own); Ray keeps its workers, but a task's first import there costs the same
POOL_START_SECONDS = 1.5


@dataclass(frozen=True)
class Batch:
    """A step of a section: ``seconds``, what each task still to run is expected to take
    (in the order they are submitted), and ``kept``, the tasks the work folder already
    holds. ``head``: the work runs on the head, one task after the other."""

    what: str
    seconds: tuple[float, ...] = ()
    kept: int = 0
    head: bool = False

    def wall(self, workers: int) -> float:
        """Expected wall seconds on ``workers`` workers: the tasks taken in order by the
        first free worker (as the local pool and Ray hand them out)."""
        if not self.seconds:
            return 0.0
        if self.head or workers <= 1:
            return float(sum(self.seconds))
        free = [0.0] * min(workers, len(self.seconds))
        for s in self.seconds:
            i = min(range(len(free)), key=free.__getitem__)
            free[i] += s
        return POOL_START_SECONDS + max(free)


@dataclass
class SectionPlan:
    """A section's batches, and their totals."""

    key: str
    title: str
    batches: list[Batch] = field(default_factory=list)

    @property
    def tasks(self) -> int:
        """The executor's tasks still to run (the head's own work is none)."""
        return sum(len(b.seconds) for b in self.batches if not b.head)

    @property
    def kept(self) -> int:
        return sum(b.kept for b in self.batches)

    @property
    def cpu_seconds(self) -> float:
        return float(sum(sum(b.seconds) for b in self.batches))

    def wall(self, workers: int) -> float:
        return float(sum(b.wall(workers) for b in self.batches))

    def to_dict(self, workers: int) -> dict:
        return {
            "workers": workers,
            "tasks": self.tasks,
            "kept": self.kept,
            "cpu_seconds": self.cpu_seconds,
            "wall_seconds": self.wall(workers),
        }


def loop_kind(scenario: dict) -> tuple:
    """What a closed loop's seconds per push depend on, from its scenario dict."""
    horizon = int(scenario.get("horizon", 1))
    return (
        scenario.get("model"),
        scenario.get("plant", "pymunk"),
        scenario.get("camera", "raster"),
        bool(scenario.get("arm")),
        horizon,
        int(scenario.get("beam", 1)) if horizon > 1 else 1,
        int((scenario.get("pile") or {}).get("count", 0)),
    )


def kept_push_seconds(work: Path) -> dict[tuple, float]:
    """The seconds per push of every kind of closed loop (:func:`loop_kind`) kept under
    ``work`` (the median over its runs): what such loops took on this machine."""
    per_kind = defaultdict(list)
    for path in Path(work).glob("**/runs/*.json"):
        try:
            run = json.loads(path.read_text())
            pushes = len(run["steps"])
            if pushes:
                per_kind[loop_kind(run["scenario"])].append(run["wall_seconds"] / pushes)
        except (OSError, ValueError, KeyError, TypeError):
            continue  # a damaged kept run is run again: it says nothing of the cost here
    return {k: sorted(v)[len(v) // 2] for k, v in per_kind.items()}


class Costs:
    """Expected seconds of the report's units of work, for the studies' plans: measured
    here (the kept loops of ``work``) where it can, else :data:`UNIT_SECONDS`."""

    def __init__(self, work: Path, workers: int = 2, threads: int = 2):
        self.workers = max(1, int(workers))
        self.threads = max(1, int(threads))  # each worker's (a DVF decision on one is slower)
        self.measured = kept_push_seconds(work)
        self.planned: set[Path] = set()  # the stores and fits an earlier step makes: a later one finds them

    def loop(self, scenario: dict) -> float:
        """Expected seconds of one closed loop of ``scenario`` (a flat scenario dict)."""
        return flat_run_seconds(scenario, self.measured.get(loop_kind(scenario)), self.threads)

    def loops(self, what: str, scenarios) -> Batch:
        """A map of closed loops (scenario dicts), none kept."""
        return Batch(what, tuple(self.loop(s) for s in scenarios))

    def cached_loops(self, what: str, jobs, folder: Path) -> Batch:
        """A map of closed loops that :func:`~.cached_runs.run_cached_loops` keeps in
        ``folder`` (``jobs``: its ``(key, name, scenario)``): a run kept there is not run
        again."""
        from .cached_runs import kept_in

        todo, kept = [], 0
        for _, name, scenario in jobs:
            try:
                found = kept_in(folder, name, scenario)[2]
            except OSError:  # its model is not fitted yet: nothing of it can be kept
                found = None
            if found is None:
                todo.append(self.loop(scenario))
            else:
                kept += 1
        return Batch(what, tuple(todo), kept)

    def collection(self, what: str, config, path: Path) -> Batch:
        """A collection's chunks (:func:`~pile_drake.data.dataset.collect`): those the store
        at ``path`` holds are kept."""
        path = Path(path).resolve()
        done = set(range(config.chunks)) if path in self.planned else _collected_chunks(path, config)
        self.planned.add(path)
        per_pair = UNIT_SECONDS["pair"][config.plant] * (config.carrots_min + config.carrots_max) / 230
        chunks = [
            per_pair * (min((k + 1) * config.chunk, config.samples) - k * config.chunk)
            for k in range(config.chunks)
            if k not in done
        ]
        return Batch(what, tuple(chunks), len(done))

    def fit(self, what: str, pairs: int, lengths: int = 5, path: Path | None = None) -> list[Batch]:
        """A local-support NNLS fit of ``pairs`` pairs: per length bin, a map of row blocks
        (8 a worker); kept when its model is at ``path``."""
        if path is not None:
            path = Path(path).resolve()
            if path.is_file() or path in self.planned:
                return [Batch(what, (), 1)]
            self.planned.add(path)
        blocks = 8 * self.workers
        per_bin = UNIT_SECONDS["fit pair"] * pairs / lengths
        return [Batch(what, (per_bin / blocks,) * blocks) for _ in range(lengths)]

    @staticmethod
    def head(what: str, seconds: float) -> Batch:
        """Work on the head alone."""
        return Batch(what, (float(seconds),), head=True)


def _collected_chunks(path: Path, config) -> set[int]:
    """The chunks of the store at ``path`` flagged done (none when it is absent, of
    another configuration, or unreadable: it is collected again)."""
    if not path.exists():
        return set()
    try:
        from ..data.dataset import PushDataset

        data = PushDataset(path)
        if data.config.to_dict() != config.to_dict():
            return set()
        return {int(k) for k in range(config.chunks) if data._done[k]}
    except Exception:  # noqa: BLE001 - any damage means the collection starts again
        return set()


def plan_report(cfg, work, workers: int = 2, keys=None, train=(), threads: int | None = None) -> list[SectionPlan]:
    """Every study's plan (those of ``keys`` only, when given) for a report of ``cfg``
    in ``work``, on ``workers`` workers (the fits' blocks depend on it) of ``threads``
    threads each (default: the local pool's, this machine's cores shared among them)."""
    import os

    from .studies import STUDIES
    from .study import Context

    if threads is None:
        threads = max(1, (os.cpu_count() or 1) // max(1, int(workers)))
    costs = Costs(work, workers, threads)
    ctx = Context(cfg, Path(work), Path(work), None, workers, False, tuple(train))
    plans = []
    for study in STUDIES:
        if study.plan is None or (keys is not None and study.key not in keys) or not study.wanted(ctx):
            continue
        plans.append(SectionPlan(study.key or study.title, study.title, list(study.plan(ctx, costs))))
    return plans


def plan_record(plans: list[SectionPlan], workers: int) -> dict:
    """The plan as ``results.json`` records it: per section, its tasks, kept tasks,
    CPU-seconds and wall seconds on ``workers`` workers."""
    return {
        "workers": workers,
        "sections": {p.title: p.to_dict(workers) for p in plans},
        "cpu_seconds": sum(p.cpu_seconds for p in plans),
        "wall_seconds": sum(p.wall(workers) for p in plans),
    }


def render_plan(plans: list[SectionPlan], workers: int, where: str, cluster: tuple[int, ...] = (8, 64)) -> str:
    """The plan as a table: per section, its tasks (and kept ones), CPU time and wall time
    on ``workers`` workers (``where`` names them) and on each size of ``cluster``; then
    the whole report's, when there are several sections."""
    sizes = [workers, *[n for n in cluster if n != workers]]
    width = max(12, len(where) + 7)
    titles = [f"wall, {where}" if n == workers else f"wall, {n} CPUs" for n in sizes]
    head = f"{'section':<20} {'tasks':>7} {'kept':>6} {'CPU':>9} " + " ".join(f"{t:>{width}}" for t in titles)

    def row(name, tasks, kept, cpu, walls):
        return f"{name:<20} {tasks:>7} {kept:>6} {duration(cpu):>9} " + " ".join(
            f"{duration(w):>{width}}" for w in walls
        )

    lines = [head, "-" * len(head)]
    lines += [row(p.title, p.tasks, p.kept, p.cpu_seconds, [p.wall(n) for n in sizes]) for p in plans]
    if len(plans) > 1:
        lines += [
            "-" * len(head),
            row(
                "whole report",
                sum(p.tasks for p in plans),
                sum(p.kept for p in plans),
                sum(p.cpu_seconds for p in plans),
                [sum(p.wall(n) for p in plans) for n in sizes],
            ),
        ]
    return "\n".join(lines)


def speedup_bound(plans: list[SectionPlan]) -> float:
    """How many workers ``plans`` keep busy on average at most: their CPU seconds over
    their longest chain (each map's longest task, the head's work whole, one after
    another). More workers than this shorten the run little."""
    cpu = sum(p.cpu_seconds for p in plans)
    critical = sum(max(b.seconds, default=0.0) if not b.head else sum(b.seconds) for p in plans for b in p.batches)
    return cpu / critical if critical else math.inf
