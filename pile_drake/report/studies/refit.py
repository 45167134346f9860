"""The linear model refitted on this run's push-frame pairs (local-support NNLS, the
shipped recipe): a row of the prediction table and, with ``--train linear``, the run's
linear model. It keeps no numbers of its own."""

from __future__ import annotations

from ..common import refit_models
from ..study import Context, Study


def run(ctx: Context) -> None:
    """The fit, saved in the work folder and left in ``ctx.refit``."""
    ctx.refit = refit_models(ctx.data["push-frame"], ctx.work, ctx.workers, ctx.progress, ctx.executor)


def plan(ctx: Context, costs) -> list:
    """The fit's row blocks (fitted again every run)."""
    return costs.fit("refit", ctx.cfg.push_pairs)


STUDY = Study(None, "refit", run, plan=plan)
