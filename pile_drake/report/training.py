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
    trained = {}
    for name in names:
        t = time.perf_counter()
        stem = model_dir / Path(shipped_model_path(name).name).stem
        if name == "linear":  # the report's refit: the same NNLS fit on the same pairs
            for suffix in (".npz", ".json"):
                shutil.copy2(Path(refit["linear_refit"]).with_suffix(suffix), stem.with_suffix(suffix))
            info = {"pairs": len(push)}
        elif name == "object-centric":
            from ..foresight.object_centric import ObjectCentricModel

            ObjectCentricModel.fit(push.arrays(), lengths, BOARD).save(stem)
            info = {"pairs": len(push)}
        else:
            from ..foresight.dvf_training import train_dvf

            if name == "dvf-original":
                arrays = collect_pairs("random", cfg.train_random_pairs, 102, work, executor, progress)["data"].arrays()
            else:
                arrays = push.arrays()
            train_dvf(
                name,
                arrays,
                lengths,
                BOARD,
                stem,
                epochs=cfg.train_epochs,
                restarts=1,
                lr=1e-3,
                step=cfg.train_step,
                progress=progress,
                half=True,
            )
            info = {"pairs": int(len(arrays["action"])), "epochs": cfg.train_epochs}
        trained[name] = {**info, "seconds": time.perf_counter() - t}
    return {"dir": str(model_dir), "trained": trained}
