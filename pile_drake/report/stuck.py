"""The paper's stuck claim, read from every study's closed loops: DVF-Original "gets stuck
in a loop" of pushes that do not change the scene. Each study names the setup of its loops
(the pile's engine, the camera, the arm) and its summaries (:attr:`Study.stuck
<pile_drake.report.study.Study>`); here they are pooled per setup and model, and the claims
table's row says, per setup, how often DVF-Original's runs end stuck and where they end."""

from __future__ import annotations

from ..loops.results import stuck_statistics
from .common import fmt, yes

#: the models whose streaks say nothing about a learned model: the oracle simulates the
#: true pile, and the identity model predicts no change, so that every push ties
NOT_LEARNED = ("oracle", "identity")


def pooled(rows: list[tuple[str, str, dict]]) -> dict[str, dict[str, dict]]:
    """Stuck statistics (:func:`~pile_drake.loops.results.stuck_statistics`) per setup and
    model over ``rows`` ``(setup, model, summary)``, in first-seen order; summaries
    without per-run streaks (results written before they were) count as runs not known."""
    runs: dict[str, dict[str, tuple[list, list, list]]] = {}
    for setup, model, s in rows:
        streaks, ends, ratios = runs.setdefault(setup, {}).setdefault(model, ([], [], []))
        n = len(s.get("ratios", []))
        streaks += s.get("stuck_streaks", [None] * n)
        ends += s.get("ends_stuck", [None] * n)
        ratios += s.get("ratios", [])
    return {setup: {m: stuck_statistics(*lists) for m, lists in models.items()} for setup, models in runs.items()}


def _said(st: dict, others: list[dict]) -> str:
    out = f"{st['end_stuck']}/{st['known']} runs end stuck"
    if st["end_stuck"]:
        out += f" (final / initial V_true {fmt(st['ratio_stuck'])} against {fmt(st['ratio_rest'])} for the rest)"
    out += f", longest streak {st['longest']}"
    known = [o["longest"] for o in others if o["known"]]
    return out + (f" (other learned models: {max(known)})" if known else "")


def claim(rows: list[tuple[str, str, dict]], model: str = "dvf-original") -> list[tuple[str, str, str]]:
    """The claims table's row for ``model`` (none where no study ran it): per setup, its
    runs ending stuck, their final / initial ``V_true`` against the rest, its longest
    streak beside the other learned models'; reproduced where any of its runs ends
    stuck, n/a where none records how far a push moved the pile."""
    table = pooled(rows)
    mine = {setup: models[model] for setup, models in table.items() if model in models}
    if not mine:
        return []
    known = {setup: st for setup, st in mine.items() if st["known"]}
    here = "; ".join(
        f"{setup}: " + _said(st, [o for m, o in table[setup].items() if m != model and m not in NOT_LEARNED])
        for setup, st in known.items()
    )
    return [
        (
            "DVF-Original gets stuck repeating actions that do not change the scene",
            here or "not measured: these runs do not record how far each push moved the pile",
            yes(any(st["end_stuck"] for st in known.values()) if known else None),
        )
    ]
