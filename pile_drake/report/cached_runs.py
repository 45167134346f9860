"""Closed loops of the report kept in its work folder: each run is written as soon as it
finishes, under a key of what its result depends on, so an interrupted section resumes
where it stopped and a changed setting runs again."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..util.files import atomic_write_json

#: scenario fields that change nothing while they are off (field: its value when off),
#: and the fields that then mean nothing: a run keeps its key when a feature is added
OFF = {"horizon": 1, "adapt": False, "target_fill": 0.0, "adapt_reference": ""}
MEANINGLESS_WHEN_OFF = {"horizon": ("beam",), "adapt": ("adapt_forgetting", "adapt_prior", "adapt_reference")}


def run_key(scenario: dict) -> dict:
    """What a closed loop's result depends on: the scenario, less the multibody pile's
    settings when it runs on pymunk (so a new multibody option does not run the pymunk
    loops again), less the settings of features that are off (planning, adaptation, a
    sized target, an adaptation reference), and the contents of its model files (a model
    fitted again at the same path is another model)."""
    drop = {"multibody"} if scenario.get("plant") == "pymunk" else set()
    for name, off in OFF.items():
        if scenario.get(name, off) == off:
            drop |= {name, *MEANINGLESS_WHEN_OFF.get(name, ())}
    key = {k: v for k, v in scenario.items() if k not in drop}
    for field, digest in (("model_path", "model_sha256"), ("adapt_reference", "reference_sha256")):
        if key.get(field):
            key[digest] = hashlib.sha256(Path(key[field]).read_bytes()).hexdigest()
    return key


#: what every push of a kept run records now: a run kept before one of these was recorded
#: lacks a number the page reads (the stuck streaks need how far each push moved the
#: pile), so it is run again rather than shown as n/a
STEP_FIELDS = ("max_piece_displacement",)


def kept_run(cache: Path, key: dict) -> dict | None:
    """The result kept at ``cache`` for a run of ``key``, or None (none kept, another
    run's, one kept before its pushes recorded :data:`STEP_FIELDS`, or a damaged file:
    run again)."""
    if cache.is_file():
        try:
            result = json.loads(cache.read_text())
            steps = result.get("steps")
            if (
                result.get("run_key") == key
                and isinstance(steps, list)
                and all(isinstance(s, dict) and all(f in s for f in STEP_FIELDS) for s in steps)
            ):
                return result
        except (OSError, json.JSONDecodeError, AttributeError):
            pass
    return None


def keep_run(cache: Path, result: dict, scenario: dict, key: dict) -> dict:
    """``result`` with its scenario and key, written to ``cache`` unless it was interrupted
    (a run stopped by a pile fault is a result too)."""
    result["scenario"], result["run_key"] = scenario, key
    if result.get("fault") or not result.get("partial"):
        atomic_write_json(cache, result)
    return result


def shipped_loop(scenario: dict, executor) -> tuple:
    """The task of one closed loop for a worker that may not share this disk: the scenario
    and the files it reads, shared through ``executor`` (:mod:`pile_drake.util.shared_files`):
    the files its fields name (a model, an adaptation's reference, a target mask), and the models it loads by their shipped names when
    ``PILE_DRAKE_MODELS`` points this process at another folder (the models ``--train``
    made), which a worker elsewhere would not see."""
    import os

    from ..foresight.registry import model_files, models_a_run_loads

    files = {}
    if scenario.get("model_path"):
        files["model_path"] = tuple(executor.share(p) for p in model_files(scenario["model"], scenario["model_path"]))
    if scenario.get("adapt_reference"):  # a switched-linear model, scored beside the adapting one
        files["adapt_reference"] = tuple(executor.share(p) for p in model_files("linear", scenario["adapt_reference"]))
    if scenario.get("target") and Path(scenario["target"]).is_file():  # a mask image, not a shape's name
        files["target"] = (executor.share(scenario["target"]),)
    models = ()
    if os.environ.get("PILE_DRAKE_MODELS"):
        loads = models_a_run_loads(scenario["model"], scenario["resolution"], scenario.get("oracle_proposal", "auto"))
        models = tuple(executor.share(p) for p in loads)
    return scenario, files, models


def run_shipped_loop(task) -> dict:
    """Worker: one closed loop of a :func:`shipped_loop` task, its files first put on this
    node (:func:`~pile_drake.util.shared_files.materialize`) and the scenario pointed at
    them. Its result comes back as a value: the head keeps it."""
    from ..foresight.registry import using_models
    from ..loops.core_loop import run_scenario_job
    from ..util.shared_files import materialize

    given, files, models = task
    scenario = dict(given)
    for field, shared in files.items():  # the name as the scenario gives it: a loader adds the suffix
        scenario[field] = str(materialize(shared) / Path(given[field]).name)
    with using_models(str(materialize(models)) if models else None):
        result = run_scenario_job(scenario)
    for field in files:  # the result names the files as the head's scenario does, wherever they lay here
        if result.get(field) == scenario[field]:
            result[field] = given[field]
    return result


def _shipped_results(scenarios: list[dict], executor, what: str, progress: bool):
    """``(index, result)`` of each of ``scenarios``' closed loops as it finishes on
    ``executor``, each sent with the files it reads (:func:`shipped_loop`)."""
    from ..util.executor import map_with_progress

    tasks = [shipped_loop(scenario, executor) for scenario in scenarios]
    where = {id(task): i for i, task in enumerate(tasks)}
    for task, result in map_with_progress(run_shipped_loop, tasks, executor, what, progress):
        yield where[id(task)], result


def run_shipped_loops(scenarios: list[dict], executor, what: str, progress: bool) -> list[dict]:
    """The closed loops of ``scenarios`` on ``executor`` (not kept), each with the files it
    reads (:func:`shipped_loop`), their results in the scenarios' order."""
    results = [None] * len(scenarios)
    for i, result in _shipped_results(scenarios, executor, what, progress):
        results[i] = result
    return results


def kept_in(folder: Path, name: str, scenario: dict) -> tuple[Path, dict, dict | None]:
    """Where the run ``name`` of ``scenario`` is kept in ``folder``, its key, and its kept
    result (None: it must run)."""
    cache = Path(folder) / f"{slug(name)}.json"
    key = run_key(scenario)
    return cache, key, kept_run(cache, key)


def run_cached_loops(jobs: list[tuple], folder: Path, executor, what: str, progress: bool) -> dict:
    """Run ``jobs`` (``(key, name, scenario dict)``; ``name`` names the run's file in
    ``folder``) on ``executor``, the results grouped by key, in the jobs' order. Only this
    process reads and writes ``folder``: a kept run is taken from it here, the others go
    to the executor with the files they read (:func:`shipped_loop`) and are kept here as
    each result comes back, so the workers need no disk of this machine."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    results, todo = {}, []
    for i, (_, name, scenario) in enumerate(jobs):
        cache, key, kept = kept_in(folder, name, scenario)
        if kept is not None:
            results[i] = kept
        else:
            todo.append((i, cache, key, scenario))
    for t, result in _shipped_results([scenario for *_, scenario in todo], executor, what, progress):
        i, cache, key, scenario = todo[t]
        results[i] = keep_run(cache, result, scenario, key)
    runs: dict = {}
    for i, (key, _, _) in enumerate(jobs):
        runs.setdefault(key, []).append(results[i])
    return runs


def loop_seconds(runs: dict) -> float:
    """The wall time of every closed loop in ``runs`` (key -> results), kept ones included:
    what a section cost, whichever run of the report did the work."""
    return float(sum(r.get("wall_seconds", 0.0) for rs in runs.values() for r in rs))


def slug(name: str) -> str:
    """A file name of a run's label: spaces to underscores, no commas or brackets."""
    return name.replace(" ", "_").replace(",", "").replace("(", "").replace(")", "")
