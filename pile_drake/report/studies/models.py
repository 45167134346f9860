"""Which models the run evaluates: the shipped ones, or those ``--train`` names fitted on
this run's data (:mod:`pile_drake.report.training`), then used by every later study."""

from __future__ import annotations

from ...foresight.registry import using_models
from .. import training
from ..study import Context, Study


def run(ctx: Context) -> dict:
    """Train ``ctx.train`` and point the rest of the run at the trained models' folder."""
    trained = training.train_models(ctx.train, ctx.cfg, ctx.data, ctx.refit, ctx.work, ctx.executor, ctx.progress)
    ctx.models.enter_context(using_models(trained["dir"]))
    return trained


def plan(ctx: Context, costs) -> list:
    """DVF-Original's triples collected, the object-centric fit on the head, then the DVF
    trainings, a task each."""
    from ..common import pairs_store
    from ..plan import UNIT_SECONDS, Batch

    cfg, out, dvf = ctx.cfg, [], []
    for name in ctx.train:
        if name == "dvf-original":
            store = pairs_store("random", cfg.train_random_pairs, 102, ctx.work)
            out.append(costs.collection("collect random", *store))
        if name == "object-centric":
            out.append(costs.head("fit object-centric", UNIT_SECONDS["object-centric pair"] * cfg.push_pairs))
        if name.startswith("dvf"):
            pairs = cfg.train_random_pairs if name == "dvf-original" else cfg.push_pairs
            dvf.append(UNIT_SECONDS["train pair epoch"] * pairs * cfg.train_epochs)
    return out + ([Batch("DVF trainings", tuple(dvf))] if dvf else [])


def render(t: dict | None, cfg) -> str:
    """The Data section's line on the models (runs older than ``--train`` have no numbers)."""
    trained = (t or {}).get("trained", {})
    if not trained:
        return "\n".join(
            [
                "- models: the shipped ones (`models/foresight/`); `pile-drake report --train all` trains "
                "them on this run's data first.",
                "",
            ]
        )
    return "\n".join(
        [
            "- models trained in this run and evaluated in every section instead of the shipped ones (`--train`): "
            + "; ".join(
                f"{k} on {v['pairs']} pairs"
                + (f", {v['epochs']} epochs" if "epochs" in v else "")
                + f" ({v['seconds']:.0f} s)"
                for k, v in trained.items()
            )
            + (
                ". DVF-Original trained on random-action triples collected with seed 102"
                if "dvf-original" in trained
                else ""
            )
            + (
                f". Shipped: {', '.join(m for m in training.TRAINABLE if m not in trained)}."
                if set(training.TRAINABLE) - set(trained)
                else "."
            ),
            "",
        ]
    )


# Nothing to train: the shipped models, untimed (as before --train existed)
STUDY = Study(
    "training",
    "training",
    run,
    render,
    optional=True,
    wanted=lambda ctx: bool(ctx.train),
    idle={"dir": None, "trained": {}},
    plan=plan,
)
