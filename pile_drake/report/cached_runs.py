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


def cached_run_job(job) -> dict:
    """One closed loop (worker item ``(scenario dict, cache path)``): the cached result if
    that run finished before, else run it and keep it."""
    from ..loops.core_loop import run_scenario_job

    scenario, cache = job
    cache = Path(cache)
    key = run_key(scenario)
    if cache.is_file():
        try:
            result = json.loads(cache.read_text())
            if result.get("run_key") == key:
                return result
        except (OSError, json.JSONDecodeError):
            pass  # a damaged file is run again
    result = run_scenario_job(scenario)
    result["scenario"], result["run_key"] = scenario, key
    if result.get("fault") or not result.get("partial"):  # a run stopped by a pile fault is a result too
        atomic_write_json(cache, result)
    return result


def run_cached_loops(jobs: list[tuple], folder: Path, executor, what: str, progress: bool) -> dict:
    """Run ``jobs`` (``(key, name, scenario dict)``; ``name`` names the run's file in
    ``folder``) on ``executor``, each kept as it finishes; the results grouped by key, in
    the jobs' order."""
    from ..util.executor import map_with_progress

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    items, index = [], {}
    for key, name, scenario in jobs:
        path = str(folder / f"{slug(name)}.json")
        items.append((scenario, path))
        index[path] = key
    runs: dict = {}
    for job, result in map_with_progress(cached_run_job, items, executor, what, progress):
        runs.setdefault(index[job[1]], []).append(result)
    return runs


def loop_seconds(runs: dict) -> float:
    """The wall time of every closed loop in ``runs`` (key -> results), kept ones included:
    what a section cost, whichever run of the report did the work."""
    return float(sum(r.get("wall_seconds", 0.0) for rs in runs.values() for r in rs))


def slug(name: str) -> str:
    """A file name of a run's label: spaces to underscores, no commas or brackets."""
    return name.replace(" ", "_").replace(",", "").replace("(", "").replace(")", "")
