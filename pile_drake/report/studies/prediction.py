"""The paper's Table 1: the prediction error ``||f(I, u) - I'||_F`` of every model on the
random-action test pairs (``pile-drake evaluate prediction``)."""

from __future__ import annotations

import time

from .. import figures
from ..common import BOARD, fmt, yes
from ..study import Context, Study

PAPER_TABLE1 = {"identity": None, "linear": 1.858, "dvf-original": 2.062, "dvf-affine": 2.537}


def _parameters(name: str, model) -> tuple[str, str]:
    """(parameter count, training samples) as the table shows them."""
    meta = getattr(model, "metadata", {}) or {}
    if name.startswith("linear"):
        nnz = sum(int(m.nnz) for m in model.matrices)
        n = model.resolution**2
        return f"{len(model.matrices) * n * n:,} ({nnz:,} non-zero)", str(
            meta.get("training_pairs", meta.get("pairs", ""))
        )
    if name == "object-centric":
        return f"{len(model.lengths)} front depths", str(meta.get("fitted_from", meta.get("training_pairs", "")))
    if name.startswith("dvf"):
        from ...foresight.dvf_nets import parameter_count

        nets = getattr(model, "nets", None) or [model.net]
        return f"{sum(parameter_count(n) for n in nets):,}", str(meta.get("training_pairs", ""))
    return "0", "-"


def run(ctx: Context) -> dict:
    """Table 1 on the random-action test pairs, with the linear model refitted on this
    run's pairs beside the shipped one (not when the run trained it: then the ``linear``
    row is the refit)."""
    from ...foresight import make_model
    from ...foresight.evaluation import prediction_errors, summarize

    arrays = ctx.data["random"]["data"].arrays()
    models = {
        name: make_model(name, board=BOARD)
        for name in ("identity", "linear", "object-centric", "dvf-original", "dvf-affine")
    }
    if "linear" not in ctx.train:
        models["linear (refit)"] = make_model("linear", board=BOARD, model_path=ctx.refit["linear_refit"])
    table = {}
    for name, model in models.items():
        t = time.perf_counter()
        s = summarize(prediction_errors(model, arrays))
        params, samples = _parameters(name, model)
        table[name] = {
            "mean_frobenius": s["mean_frobenius"],
            "std_frobenius": s["std_frobenius"],
            "parameters": params,
            "training_pairs": samples,
            "paper": PAPER_TABLE1.get(name),
            "seconds": time.perf_counter() - t,
        }
    figures.prediction_bars(table, ctx.fig_dir / "prediction_error.png")
    return {"pairs": int(len(arrays["action"])), "table": table}


def plan(ctx: Context, costs) -> list:
    """Every model's predictions of the test pairs, on the head."""
    from ..plan import UNIT_SECONDS

    return [
        costs.head(
            "prediction table", UNIT_SECONDS["prediction"] + UNIT_SECONDS["prediction pair"] * ctx.cfg.test_pairs
        )
    ]


def render(p: dict, cfg) -> str:
    """Table 1 as the page shows it."""
    L = [
        "## Prediction error (the paper's Table 1)",
        "",
        f"Mean and standard deviation of `||f(I, u) - I'||_F` over the {p['pairs']} random-action test pairs "
        "(`pile-drake evaluate prediction`). Models as listed under Data; *refit*: the linear model fitted in "
        "this run on its push-frame pairs (local-support NNLS) beside the shipped one.",
        "",
        "| model | mean | std | parameters | training pairs | paper (its own data) |",
        "|---|---|---|---|---|---|",
    ]
    for name, t in p["table"].items():
        L.append(
            f"| {name} | {fmt(t['mean_frobenius'])} | {fmt(t['std_frobenius'])} | {t['parameters']} | "
            f"{t['training_pairs']} | {fmt(t['paper']) if t['paper'] else '-'} |"
        )
    L += ["", "![prediction error](results/prediction_error.png)", ""]
    return "\n".join(L)


def claims(p: dict) -> list[tuple[str, str, str]]:
    """Whether the linear model predicts better than both DVF models."""
    t = p["table"]
    if not all(k in t for k in ("linear", "dvf-original", "dvf-affine")):
        return []
    lin, orig, aff = (t[k]["mean_frobenius"] for k in ("linear", "dvf-original", "dvf-affine"))
    return [
        (
            "the linear model predicts better than DVF-Original and DVF-Affine (Table 1)",
            f"test error linear {lin:.3f}, DVF-Original {orig:.3f}, DVF-Affine {aff:.3f}",
            yes(lin < orig and lin < aff),
        )
    ]


STUDY = Study("prediction", "prediction table", run, render, claims, plan=plan)
