"""What a study of the report is: a :class:`Study` (how it runs, how its text reads) and
the :class:`Context` every study runs in. The studies themselves are in :mod:`.studies`,
in the order the report runs them."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .config import ReportConfig


@dataclass
class Context:
    """What a study runs with: the report's sizes (``cfg``), the work folder (datasets,
    fits, kept closed loops), the figure folder (``out/results``), the worker pool and its
    size, whether to show progress, and the models ``--train`` names.

    The studies that make something later ones use leave it here: ``data`` (the datasets
    study's pairs, with their :class:`~pile_drake.data.dataset.PushDataset`), ``refit``
    (the linear model refitted on them), and ``models``, the contexts that stay in effect
    for the rest of the run (the trained models' folder)."""

    cfg: ReportConfig
    work: Path
    fig_dir: Path
    executor: Any
    workers: int = 2
    progress: bool = True
    train: tuple[str, ...] = ()
    data: dict | None = None
    refit: dict | None = None
    models: contextlib.ExitStack = field(default_factory=contextlib.ExitStack)


def _always(context: Context) -> bool:
    return True


@dataclass(frozen=True)
class Study:
    """One study of the report: ``run(context)`` computes, writes its figures and returns
    its numbers (JSON-ready: what goes into ``results.json`` under ``key``);
    ``render(numbers, cfg)`` is its text in ``results.md``, from those numbers and the run's
    sizes alone (so ``--render`` rewrites it without rerunning anything); ``claims(numbers)``
    its rows of the page's claims table, ``(claim, what this run measured, reproduced?)``;
    ``stuck(numbers)`` the stuck streaks of its closed loops, ``(setup, model, summary)``
    with the setup the pile's engine (and camera, arm) and the summary one of
    :func:`~pile_drake.loops.results.summarize_runs` (the page's stuck claim pools them).

    ``key`` None: a step that keeps no numbers and has no text (the refit the later studies
    use). ``optional``: a run's results may lack its numbers (runs older than the study, a
    study added with ``--section``); ``render`` and ``claims`` then get None. ``alone``:
    ``pile-drake report --section KEY`` reruns it alone into the last report. ``wanted``
    false: the study has nothing to do in this run; it is neither run nor timed, and its
    numbers are ``idle`` (kept from its start on, so a run stopped while it works records
    them too). ``plan(context, costs)``: its work before it runs, as the report's cost
    model counts it (:mod:`pile_drake.report.plan`): :class:`~.plan.Batch` es in the order
    it runs them, priced by ``costs`` (a :class:`~.plan.Costs`)."""

    key: str | None
    title: str  # its name in the run's timings ("least squares")
    run: Callable[[Context], dict | None]
    render: Callable[[dict | None, ReportConfig], str] | None = None
    claims: Callable[[dict | None], list[tuple[str, str, str]]] | None = None
    stuck: Callable[[dict | None], list[tuple[str, str, dict]]] | None = None
    optional: bool = False
    alone: bool = False
    wanted: Callable[[Context], bool] = _always
    idle: dict | None = None
    plan: Callable[[Context, Any], list] | None = None
