"""Least squares: one matrix per method (OLS, NNLS, row-sum, column-sum) on one push
length's pairs, full rows as in the paper (``pile-drake evaluate lstsq``)."""

from __future__ import annotations

from ..common import BOARD, fmt, yes
from ..study import Context, Study


def run(ctx: Context) -> dict:
    """The four fits on the datasets study's push-frame pairs, block-averaged to
    ``lstsq_resolution``, and their figure."""
    from ...foresight.evaluation import lstsq_comparison
    from ...visualization.figures import save_lstsq_chart

    cfg = ctx.cfg
    data = ctx.data["push-frame"]["data"]
    lengths = data.config.action_grid.lengths
    length = lengths[len(lengths) // 2]
    arrays = data.arrays()
    n = arrays["before"].shape[-1]
    if cfg.lstsq_resolution != n:
        k = n // cfg.lstsq_resolution
        if k * cfg.lstsq_resolution != n:
            raise ValueError(f"lstsq_resolution {cfg.lstsq_resolution} must divide the data's {n}")
        m = cfg.lstsq_resolution
        arrays = {
            **arrays,
            **{key: arrays[key].reshape(-1, m, k, m, k).mean(axis=(2, 4)) for key in ("before", "after")},
        }
    result = lstsq_comparison(
        arrays, length, BOARD, cfg.lstsq_train, cfg.lstsq_test, seed=0, workers=ctx.workers, progress=ctx.progress
    )
    save_lstsq_chart(result, ctx.fig_dir / "lstsq.png")
    return {
        "length": length,
        "resolution": cfg.lstsq_resolution,
        **{k: v for k, v in result.items() if k != "matrices"},
    }


def plan(ctx: Context, costs) -> list:
    """The four fits, on the head."""
    from ..plan import UNIT_SECONDS

    cfg = ctx.cfg
    return [
        costs.head(
            "least squares",
            UNIT_SECONDS["lstsq start"] + UNIT_SECONDS["lstsq"] * cfg.lstsq_train * (cfg.lstsq_resolution / 32) ** 4,
        )
    ]


def render(ls: dict, cfg) -> str:
    """The section's table and figure."""
    L = [
        "## Least squares: OLS, NNLS, row-sum, column-sum",
        "",
        f"One matrix per method on the push length {ls['length']} m pairs, {cfg.lstsq_train}/{cfg.lstsq_test} "
        f"train/test split (seed 0), images at {ls['resolution']} x {ls['resolution']}, full rows as in the paper "
        "(`pile-drake evaluate lstsq`).",
        "",
        "| method | test mean | test std | fit (s) |",
        "|---|---|---|---|",
    ]
    for name, t in ls["results"].items():
        L.append(
            f"| {name} | {fmt(t['mean_frobenius'])} | {fmt(t['std_frobenius'])} | {fmt(t.get('fit_seconds'), 1)} |"
        )
    L += ["", "![least squares](results/lstsq.png)", ""]
    return "\n".join(L)


def claims(ls: dict) -> list[tuple[str, str, str]]:
    """Whether NNLS fits better than OLS and the row-sum constraint over-regularises."""
    res = ls["results"]
    if not all(k in res for k in ("ols", "nnls", "rowsum")):
        return []
    e = {k: res[k]["mean_frobenius"] for k in res}
    return [
        (
            "NNLS fits better than OLS; the row-sum constraint over-regularises",
            ", ".join(f"{k} {v:.3f}" for k, v in e.items()),
            yes(e["nnls"] < e["ols"] and e["rowsum"] > e["nnls"]),
        )
    ]


STUDY = Study("lstsq", "least squares", run, render, claims, plan=plan)
