"""The report's sections on planning and online adaptation, as markdown
(:mod:`.planning_study`, :mod:`.adaptation_study`)."""

from __future__ import annotations


def _f(x, digits=3):
    return "n/a" if x is None else f"{x:.{digits}f}"


def _row(label: str, c: dict) -> str:
    p20 = "-" if c["pushes_to_20"] is None else f"{c['pushes_to_20']:.0f} ({c['reached']}/{c['runs']})"
    return (f"| {label} | {_f(c['mean'])} +- {_f(c['std'])} | {c['converged']}/{c['runs']} | {p20} | "
            f"{c['ms_per_step']:.1f} |")


FLOOR = 0.01  # final / initial V_true below which a pile is in the target: ratios of such values mean nothing


def _within(table: dict, name: str, label: str) -> str:
    """The aim's check for one condition: the planner's final V_true and pushes to 20%
    within 1.3x of the oracle's (a final V_true under ``FLOOR`` of the initial counts as
    the oracle's when the oracle's is too)."""
    rows = table[name]
    if "oracle (H=1)" not in rows or label not in rows:
        return ""
    p, o = rows[label], rows["oracle (H=1)"]
    v_ok = p["mean"] <= max(1.3 * o["mean"], FLOOR)
    k_ok = p["pushes_to_20"] is not None and o["pushes_to_20"] is not None and p["pushes_to_20"] <= 1.3 * o["pushes_to_20"]
    pk = "never" if p["pushes_to_20"] is None else f"{p['pushes_to_20']:.0f}"
    ok = "never" if o["pushes_to_20"] is None else f"{o['pushes_to_20']:.0f}"
    return (f"{name}: the best linear row ({label}) ends at {p['mean']:.3f} of the initial `V_true` against the "
            f"oracle's {o['mean']:.3f}, and reaches 20% in {pk} pushes against {ok}: "
            f"{'within' if v_ok and k_ok else 'not within'} the aim of 1.3x the oracle's (below {FLOOR} of the "
            "initial `V_true` a pile is in the target, and ratios mean nothing).")


def planning_markdown(t: dict) -> list[str]:
    # the other models that planned beyond one push ("object-centric (H=2)")
    planners = sorted({lab.split(" (H=")[0] for rows in t["table"].values() for lab in rows
                       if " (H=" in lab and "(H=1)" not in lab})
    L = ["## Planning several pushes ahead", "",
         "The switched-linear model predicts images, so it can plan: a beam search keeps the "
         f"{t['beam']} best push sequences at each depth, scores every next push on each predicted image with the "
         "compiled scorer, and executes the first push of the best sequence after H pushes (`--horizon H --beam K`; "
         "H=1 is the paper's greedy step); any model that predicts images plans the same way"
         + (f" (here: {', '.join(planners)})" if planners else "")
         + ". The oracle simulates the true pile, one push ahead: planning with it would simulate its "
         "candidates again on each of the K kept piles at every depth, about K+1 times its seconds a step, hours "
         "for this study. Sized square: the "
         f"default square scaled so that the pile's carrots cover {t['fill']:.0%} of it (`--target-fill`): the "
         "default square cannot hold 200 carrots. "
         f"{t['pushes']} pushes, seeds 0-{t['seeds'] - 1} ("
         + "; ".join([f"the oracle: 0-{t['oracle_seeds'] - 1}"]
                     + [f"{c['model']}: 0-{c['seeds'] - 1}" + (", sized squares only" if c.get("sized_only") else "")
                        for c in t.get("compare", []) if c["seeds"] != t["seeds"] or c.get("sized_only")])
         + "); *converged*: final "
         "`V_true` <= 20% of initial; *pushes to 20%*: median over the runs that got there (how many); *ms per "
         "step*: median wall time of one decision.", ""]
    for i, (name, rows) in enumerate(t["table"].items()):
        L += [f"**{name}**", "", "| controller | final / initial V_true | converged | pushes to 20% | ms per step |",
              "|---|---|---|---|---|"]
        L += [_row(label, c) for label, c in rows.items()]
        best = min((lab for lab in rows if lab.startswith("linear")), key=lambda lab: rows[lab]["mean"], default=None)
        verdict = _within(t["table"], name, best) if best else ""
        L += ["", *([verdict, ""] if verdict else []), f"![{name}](results/{t['figures'][i]})", ""]
    return L + _planning_reading(t["table"])


def _planning_reading(table: dict) -> list[str]:
    """What planning ahead bought the linear model, read from the table: the conditions
    where its best H > 1 row ended lower than H=1 by more than the spread of H=1's runs
    (and above ``FLOOR``, where a difference means something), and what a decision cost."""
    better, compared, ms_greedy, ms_planned = [], 0, [], []
    for name, rows in table.items():
        greedy = rows.get("linear, H=1")
        planned = [c for lab, c in rows.items() if lab.startswith("linear, H=") and lab != "linear, H=1"]
        if not greedy or not planned:
            continue
        compared += 1
        best = min(planned, key=lambda c: c["mean"])
        if best["mean"] < greedy["mean"] - greedy["std"] and greedy["mean"] > FLOOR:
            better.append(name)
        ms_greedy.append(greedy["ms_per_step"])
        ms_planned += [c["ms_per_step"] for c in planned]
    if not compared:
        return []
    return [f"Planning ahead with the linear model ended lower than its greedy step, by more than the greedy runs' "
            f"spread, on {len(better)} of {compared} conditions" + (f" ({', '.join(better)})" if better else "")
            + f"; a planned decision took {min(ms_planned):.0f}-{max(ms_planned):.0f} ms against the greedy step's "
            f"{min(ms_greedy):.1f}-{max(ms_greedy):.1f} ms.", ""]


def _change(value, base) -> str:
    """``value`` against ``base`` as a signed percentage."""
    return f"{100 * (value / base - 1):+.0f}%" if base else "n/a"


def adaptation_markdown(t: dict) -> list[str]:
    referenced = any(c.get(f"reference_{c['late'][0]}_{c['late'][1]}") is not None for c in t["table"].values())
    L = ["## Online adaptation", "",
         "Every executed push is one more push-frame pair: with `--adapt`, the rows of the push's bin that the push "
         "touched are updated by recursive least squares from the fitted row (prior covariance "
         f"{t['prior']:g} I, forgetting factor {t['forgetting']:g}), projected onto non-negative weights, and the "
         "compiled scorer follows without a recompile. On piles outside the training range (30-200 pieces of radius "
         "10 mm, friction 0.6, pymunk): the next push's prediction error `||f(I, u) - I'||_F`, before the model "
         "learns from that push, of the adapted and the fixed model on the same pushes of the adapting loops; and the "
         f"closed loops with and without adaptation. {t['pushes']} pushes, seeds 0-{t['seeds'] - 1} "
         f"(the multibody pile: 0-{t['multibody_seeds'] - 1})."
         + (" *Reference*: the same fit made on the pile's own push-frame pairs (how many: in brackets; the multibody "
            "pile's is the transfer study's fit), scored on the same pushes and learning nothing: what a "
            "switched-linear model can reach on that pile, and so a bound on what adaptation can gain."
            if referenced else ""), "",
         "| pile | error, pushes 1-10: fixed / adapted | error, last 10 pushes: fixed / adapted (change) | "
         + ("reference, last 10 pushes (change) | " if referenced else "")
         + "fixed loop: final / initial V_true, converged | adapted loop |",
         "|---|---|---|---|---|" + ("---|" if referenced else "")]
    for name, c in t["table"].items():
        a, b = c["early"]
        x, y = c["late"]
        fe, ae, fl, al = (c[f"fixed_{a}_{b}"], c[f"adapted_{a}_{b}"], c[f"fixed_{x}_{y}"], c[f"adapted_{x}_{y}"])
        rl = c.get(f"reference_{x}_{y}")
        f, d = c["closed_loop"]["fixed"], c["closed_loop"]["adapted"]
        reference = f"{_f(rl)} ({_change(rl, fl)}; {c.get('reference_pairs', '?')} pairs)" if rl is not None else "n/a"
        L.append(f"| {name} | {_f(fe)} / {_f(ae)} | {_f(fl)} / {_f(al)} ({_change(al, fl)}) | "
                 + (f"{reference} | " if referenced else "") +
                 f"{_f(f['mean'])}, {f['converged']}/{f['runs']} | {_f(d['mean'])}, {d['converged']}/{d['runs']} |")
    L += ["", *_adaptation_reading(t["table"]), "![adaptation](results/adaptation.png)", ""]
    return L


def _adaptation_reading(table: dict) -> list[str]:
    """What the adaptation table says, read from it: the range of the last-10-push error
    change of the adapted model and of the reference, and the piles whose adapted loop
    ended worse than the fixed one (above ``FLOOR``, where a difference means something;
    or with fewer runs converged)."""
    change, ref, worse, as_good = [], [], [], 0
    for name, c in table.items():
        a, b = c["late"]
        fixed, adapted, reference = c[f"fixed_{a}_{b}"], c[f"adapted_{a}_{b}"], c.get(f"reference_{a}_{b}")
        if fixed and adapted is not None:
            change.append(adapted / fixed - 1)
        if fixed and reference is not None:
            ref.append(reference / fixed - 1)
            as_good += adapted is not None and adapted <= reference
        f, d = c["closed_loop"]["fixed"], c["closed_loop"]["adapted"]
        if max(d["mean"], FLOOR) > max(f["mean"], FLOOR) or d["converged"] < f["converged"]:
            worse.append(name)
    if not change:
        return []

    def span(xs):
        return f"{100 * min(xs):+.0f}% to {100 * max(xs):+.0f}%"

    out = f"Over the last 10 pushes, adapting changes the next push's prediction error by {span(change)}"
    if ref:
        out += (f"; the fit made on the pile's own pairs changes it by {span(ref)}, and the adapted model predicts "
                f"as well as or better than that fit on {as_good} of {len(ref)} piles: the rest of the error is out of "
                "reach of a switched-linear model of the pile (it is where each piece lands)")
    out += (". The adapted loop ends worse than the fixed one on " + (", ".join(worse) if worse else "no pile")
            + f" (final / initial `V_true` below {FLOOR} counts as in the target, or fewer runs converged).")
    return [out, ""]
