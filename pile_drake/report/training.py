"""Training inside a report run: ``pile-drake report --train linear,dvf-affine,...``.

By default a report evaluates the shipped models (and refits the linear one beside them
for the prediction table). Asked to train, it fits the named models on this run's own
data and evaluates those everywhere instead: every section loads models through
:func:`pile_drake.foresight.make_model`, so the trained files go into one model folder
(the shipped files copied first, the trained ones written over them) and the rest of the
run points ``PILE_DRAKE_MODELS`` at it. Worker processes are spawned per map call and
inherit it.

What each model is trained on (the paper's protocol, sizes from :class:`ReportConfig`):

- ``linear``: local-support NNLS on the push-frame pairs (the shipped recipe: the
  report's refit, which every run makes for its prediction table);
- ``object-centric``: the front depth of every length bin from the same pairs;
- ``dvf-affine``: one network per length bin on the same push-frame pairs;
- ``dvf-original``: one action-conditioned network on random-action triples, a training
  set collected here (seed 102, ``train_random_pairs``), never the test pairs (seed 101).

The DVF schedule is the one the shipped weights used (Adam at 1e-3, rate /10 every
``train_step`` epochs, one round, float16 storage) for ``train_epochs`` epochs: the
paper's 2 x 500 epochs take hours a model on 2 CPU cores.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

from ..util.executor import map_unordered
from .common import BOARD, collect_pairs

TRAINABLE = ("linear", "object-centric", "dvf-affine", "dvf-original")


def parse_train(spec: str | None) -> tuple[str, ...]:
    """``"linear,dvf-affine"`` -> ``("linear", "dvf-affine")``; ``"all"`` -> every
    trainable model; empty or None -> none. Unknown names raise ValueError naming them."""
    if not spec:
        return ()
    names = TRAINABLE if spec.strip() == "all" else tuple(n.strip() for n in spec.split(",") if n.strip())
    unknown = [n for n in names if n not in TRAINABLE]
    if unknown:
        raise ValueError(
            f"cannot train {', '.join(map(repr, unknown))} in a report; trainable: {', '.join(TRAINABLE)}, or all"
        )
    return tuple(dict.fromkeys(names))


def train_models(names, cfg, data: dict, refit: dict, work: Path, executor, progress: bool) -> dict:
    """Train ``names`` on this run's data into ``work/models`` (over a copy of the shipped
    models). Returns ``{"dir": str, "trained": {name: {"pairs", "seconds", ...}}}``."""
    from ..foresight.registry import models_dir, shipped_model_path

    model_dir = Path(work) / "models"
    model_dir.mkdir(parents=True, exist_ok=True)
    shipped = models_dir()
    for f in shipped.iterdir():
        if f.is_file():
            shutil.copy2(f, model_dir / f.name)
    push = data["push-frame"]["data"]
    lengths = push.config.action_grid.lengths
    trained, jobs = {}, []
    for name in names:
        t = time.perf_counter()
        stem = model_dir / Path(shipped_model_path(name).name).stem
        if name == "linear":  # the report's refit: the same NNLS fit on the same pairs
            for suffix in (".npz", ".json"):
                shutil.copy2(Path(refit["linear_refit"]).with_suffix(suffix), stem.with_suffix(suffix))
            trained[name] = {"pairs": len(push), "seconds": time.perf_counter() - t}
        elif name == "object-centric":
            from ..foresight.object_centric import ObjectCentricModel

            ObjectCentricModel.fit(push.arrays(), lengths, BOARD).save(stem)
            trained[name] = {"pairs": len(push), "seconds": time.perf_counter() - t}
        else:
            if name == "dvf-original":
                arrays = collect_pairs("random", cfg.train_random_pairs, 102, work, executor, progress)["data"].arrays()
            else:
                arrays = push.arrays()
            trained[name] = None  # in the order asked for
            jobs.append(dvf_job(name, cfg, arrays, lengths, stem, executor, progress))
    # The DVF trainings, each a task (hours each in the full run): side by side
    for job, result in map_unordered(train_dvf_task, jobs, executor=executor):
        write_returned_files(model_dir, result["files"])
        trained[job["name"]] = {"pairs": job["pairs"], "epochs": cfg.train_epochs, "seconds": result["seconds"]}
    return {"dir": str(model_dir), "trained": trained}


def dvf_job(name: str, cfg, arrays: dict, lengths, stem: Path, executor, progress: bool) -> dict:
    """The task of one DVF training into ``stem`` with the report's schedule. On a disk the
    workers share, the worker trains there (its checkpoints, one an epoch, stay there); on
    Ray, the checkpoints the head holds go with the task, so that a training stopped before
    resumes where it stopped."""
    shares_disk = getattr(executor, "shares_disk", True)
    ckpt = stem.parent / (stem.name + ".ckpt")
    checkpoint = () if shares_disk or not ckpt.is_dir() else tuple(executor.share(p) for p in sorted(ckpt.iterdir()))
    return {
        "name": name,
        "arrays": arrays,
        "pairs": int(len(arrays["action"])),
        "lengths": [float(x) for x in lengths],
        "stem": str(stem),
        "shares_disk": shares_disk,
        "checkpoint": checkpoint,
        "epochs": cfg.train_epochs,
        "step": cfg.train_step,
        # one training at a time in this process shows its bar; side by side they would garble
        "progress": progress and getattr(executor, "workers", 1) == 1,
    }


def train_dvf_task(job: dict) -> dict:
    """Worker: the DVF training of a :func:`dvf_job`. On a shared disk it writes its files
    in place; elsewhere it trains in a temporary folder (its checkpoints copied in) and
    returns every file it wrote, by its path under the model folder, for the head to
    write. Returns ``{"files": {...}, "seconds": s}``."""
    import tempfile

    from ..foresight.dvf_training import train_dvf
    from ..util.shared_files import materialize

    def train(stem: Path) -> None:
        train_dvf(
            job["name"],
            job["arrays"],
            job["lengths"],
            BOARD,
            stem,
            epochs=job["epochs"],
            restarts=1,
            lr=1e-3,
            step=job["step"],
            progress=job["progress"],
            half=True,
        )

    t = time.perf_counter()
    if job["shares_disk"]:
        train(Path(job["stem"]))
        return {"files": {}, "seconds": time.perf_counter() - t}
    with tempfile.TemporaryDirectory() as d:
        stem = Path(d) / Path(job["stem"]).name
        if job["checkpoint"]:
            ckpt = stem.parent / (stem.name + ".ckpt")
            shutil.copytree(materialize(job["checkpoint"]), ckpt)
        train(stem)
        files = {str(p.relative_to(d)): p.read_bytes() for p in sorted(Path(d).rglob("*")) if p.is_file()}
    return {"files": files, "seconds": time.perf_counter() - t}


def write_returned_files(folder: Path, files: dict) -> None:
    """Write a task's returned ``files`` (path under ``folder``: bytes), each whole or not
    at all; a path that would leave ``folder`` is refused."""
    from ..util.files import atomic_write_bytes

    root = Path(folder).resolve()
    for rel, data in files.items():
        path = (root / rel).resolve()
        if root not in path.parents:
            raise ValueError(f"a training task returned a file outside the model folder: {rel!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, data)
