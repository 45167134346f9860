"""The report's planning study: the switched-linear model planning ``H`` pushes ahead
(:mod:`pile_drake.control.planning`) against the greedy step, other models' greedy step and
the oracle, on targets that fit the pile (a square sized so that the carrots cover
``planning_fill`` of it, at 100, 200 and 300 carrots: the fair large-pile benchmark) and
on the non-convex targets at 100 carrots. Every run is kept in the work
folder as it finishes (:mod:`.cached_runs`)."""

from __future__ import annotations

from pathlib import Path


from ..scenario import ClosedLoopScenario
from . import figures
from .cached_runs import loop_seconds, run_cached_loops
from .transfer import summary_row


def settings(cfg, work: Path) -> dict[str, dict]:
    """Each condition of the study by name: its piece count, target and fill."""
    from .sections import letter_mask

    out = {f"{n} carrots, sized square": {"carrots": n, "target": "square", "fill": cfg.planning_fill}
           for n in cfg.planning_sizes}
    for t in cfg.planning_targets:
        spec = str(letter_mask(work / "letter_S.png")) if t == "letter" else t
        out[f"target {t}, 100 carrots"] = {"carrots": 100, "target": spec, "fill": 0.0}
    return out


def _scenario(setting: dict, model: str, seed: int, horizon: int, cfg) -> dict:
    sc = ClosedLoopScenario(model=model, seed=seed, pushes=cfg.planning_pushes, target=setting["target"],
                            target_fill=setting["fill"], horizon=horizon, beam=cfg.planning_beam,
                            oracle_max_simulated=cfg.oracle_max_simulated, oracle_proposal=cfg.oracle_proposal)
    sc.pile.count = setting["carrots"]
    sc.validate()
    return sc.to_dict()


def planning_section(cfg, work, fig_dir: Path, executor, progress: bool) -> dict:
    """The planning table (condition x horizon, and the oracle) and a descent figure per
    condition."""
    work = Path(work) / "planning"
    conditions = settings(cfg, work)
    jobs = []
    # seed by seed: a study stopped part way has whole seeds of every row
    compare = [(m, tuple(hs), int(n), bool(sized)) for m, hs, n, sized in cfg.planning_compare]
    for seed in range(max([cfg.planning_seeds, cfg.planning_oracle_seeds] + [n for _, _, n, _ in compare])):
        for name, setting in conditions.items():
            rows = [(f"linear, H={h}", "linear", h) for h in cfg.planning_horizons if seed < cfg.planning_seeds]
            rows += [(f"{m} (H={h})", m, h) for m, hs, n, sized in compare for h in hs
                     if seed < n and (setting["fill"] or not sized)]
            rows += [("oracle (H=1)", "oracle", 1)] if seed < cfg.planning_oracle_seeds else []
            for label, model, h in rows:
                jobs.append(((name, label), f"{name}_{label}_{seed}", _scenario(setting, model, seed, h, cfg)))
    runs = run_cached_loops(jobs, work / "runs", executor, "planning loops", progress)
    table = {}
    for i, name in enumerate(conditions):
        by_label = {label: sorted(rs, key=lambda r: r["seed"]) for (n, label), rs in sorted(runs.items()) if n == name}
        figures.descent_curves(by_label, fig_dir / f"planning_{i}.png", name)
        table[name] = {label: summary_row(rs) for label, rs in by_label.items()}
    return {"seeds": cfg.planning_seeds, "oracle_seeds": cfg.planning_oracle_seeds, "pushes": cfg.planning_pushes,
            "compare": [{"model": m, "horizons": list(hs), "seeds": n, "sized_only": sized} for m, hs, n, sized in compare],
            "beam": cfg.planning_beam, "fill": cfg.planning_fill, "table": table, "loop_seconds": loop_seconds(runs),
            "figures": [f"planning_{i}.png" for i in range(len(conditions))]}
