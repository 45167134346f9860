"""The report's page: ``results.md`` written from a run's raw numbers (``results.json``),
the claims table first. Pure text; nothing is measured here."""

from __future__ import annotations

import os
import platform

import numpy as np

from . import training
from .beyond_greedy_markdown import adaptation_markdown, planning_markdown


# a piece of the default pile covers about this much board (m^2: 0.043 for 200 pieces by
# their own areas); the default square target is 0.2 m x 0.2 m
CARROT_AREA = 0.043 / 200
SQUARE_AREA = 0.04


def _too_small(count: int, consequence: str) -> str:
    return (f"The default square ({SQUARE_AREA:.3f} m^2) cannot hold {count} carrots (about "
            f"{count * CARROT_AREA:.3f} m^2 of carrot): {consequence}. The planning section below gives such piles a "
            "square sized to them (the carrots cover 60% of it), the models beside the oracle on the same piles.")


def _f(x, digits=3):
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{digits}f}"


def _oracle_subset(cfg) -> str:
    n = cfg.oracle_max_simulated
    if cfg.oracle_proposal == "random":
        return f"a random {n} of the candidates"
    model = "switched-linear" if cfg.oracle_proposal in ("auto", "linear") else cfg.oracle_proposal
    return f"the {n} candidates the {model} model predicts best"


def _yes(flag) -> str:
    return "n/a" if flag is None else ("yes" if flag else "no")


def _claims(r) -> list[tuple[str, str, str]]:
    """(claim, what this run measured, reproduced?) for the paper's main claims."""
    out = []
    t = r["prediction"]["table"]
    if all(k in t for k in ("linear", "dvf-original", "dvf-affine")):
        lin, orig, aff = (t[k]["mean_frobenius"] for k in ("linear", "dvf-original", "dvf-affine"))
        out.append(("the linear model predicts better than DVF-Original and DVF-Affine (Table 1)",
                    f"test error linear {lin:.3f}, DVF-Original {orig:.3f}, DVF-Affine {aff:.3f}",
                    _yes(lin < orig and lin < aff)))
    ls = r["lstsq"]["results"]
    if all(k in ls for k in ("ols", "nnls", "rowsum")):
        e = {k: ls[k]["mean_frobenius"] for k in ls}
        out.append(("NNLS fits better than OLS; the row-sum constraint over-regularises",
                    ", ".join(f"{k} {v:.3f}" for k, v in e.items()),
                    _yes(e["nnls"] < e["ols"] and e["rowsum"] > e["nnls"])))
    big = r["loops"][max(r["loops"], key=int)]
    if "linear" in big and "oracle" in big:
        out.append((f"the switched-linear loop drives the pile into the target ({max(r['loops'], key=int)} carrots)",
                    f"converged linear {big['linear']['converged']}/{big['linear']['runs']}, oracle "
                    f"{big['oracle']['converged']}/{big['oracle']['runs']}",
                    _yes(big["linear"]["converged"] >= 0.8 * big["linear"]["runs"])))
    rows = []
    for n, loops in r["loops"].items():
        learned = [m for m in loops if m not in ("oracle", "identity")]
        if "oracle" in loops and learned:
            best = min(learned, key=lambda m: loops[m]["mean"])
            rows.append((n, loops["oracle"]["mean"], best, loops[best]["mean"]))
    if rows:
        out.append(("(design) the oracle is the upper bound: no learned model ends lower on average",
                    "; ".join(f"{n} carrots: oracle {o:.3f}, best model {b} {v:.3f}" for n, o, b, v in rows),
                    _yes(all(o <= v for _, o, _, v in rows))))
    if "dvf-original" in big:
        out.append(("DVF-Original gets stuck repeating actions that do not change the scene",
                    f"longest streak {big['dvf-original']['max_repeats']} pushes",
                    _yes(big["dvf-original"]["max_repeats"] >= 3)))
    c = r["compute"]
    learned = {k: v["seconds"] for k, v in c.items() if k != "oracle"}
    if "linear" in learned:
        out.append(("the linear model's control step is the cheapest (paper: 1 s vs 27 s and 4 s)",
                    ", ".join(f"{k} {1000 * v:.0f} ms" for k, v in learned.items()),
                    _yes(min(learned, key=learned.get) == "linear")))
    if "linear" in r["arm"]:
        a = r["arm"]["linear"]
        out.append(("models trained on simulated 2D images work on the arm + camera setup without retraining",
                    f"linear with the arm: {a['converged']}/{a['runs']} seeds at <= 30% of the initial V_true",
                    _yes(a["converged"] >= 0.8 * a["runs"])))
    loops = r.get("transfer", {}).get("loops", {})
    if all("multibody" in loops.get(m, {}) for m in ("linear", "dvf-affine")):
        lin, aff = loops["linear"]["multibody"], loops["dvf-affine"]["multibody"]
        out.append(("sim-to-real: the linear model, trained in simulation, still works on another pile where "
                    "DVF-Affine does not (here: pymunk-trained, on Drake's multibody pile)",
                    f"final / initial V_true on the multibody pile: linear {lin['mean']:.3f} "
                    f"({lin['converged']}/{lin['runs']} converged), DVF-Affine {aff['mean']:.3f} "
                    f"({aff['converged']}/{aff['runs']})",
                    _yes(lin["converged"] >= 0.8 * lin["runs"] and aff["mean"] > lin["mean"])))
    return out


def markdown(cfg, r) -> str:
    """The whole page for config ``cfg`` and results ``r`` (as in ``results.json``)."""
    L = []
    run = r["run"]
    L += ["# Reproduction report", "",
          f"Generated by `{run['command']}` ({cfg.name} run) on {run['generated']}, {os.cpu_count()} CPU cores "
          f"({platform.processor() or platform.machine()}), {run['workers']} worker processes. Total wall time "
          f"**{r['total_seconds'] / 60:.1f} min** ({', '.join(f'{k} {v:.0f} s' for k, v in r['seconds'].items())}).",
          "Every number below was measured in this run; figures are in `results/`, raw numbers in "
          "`results/results.json`.", ""]
    later = [name for name in r.get("sections_run_later", {}) if "loop_seconds" in r.get(name, {})]
    if later:
        L += ["Sections added later (`pile-drake report --section NAME`) from closed loops kept as they finished, "
              "in parts: " + "; ".join(f"{name}, {r[name]['loop_seconds'] / 3600:.1f} h of closed loops on the "
                                      "workers" for name in later)
              + ". Their times above are those of the last run, which found most loops kept.", ""]
    L += ["## The paper's claims, checked by this run", "", "| claim (paper) | here | reproduced? |", "|---|---|---|"]
    L += [f"| {c} | {h} | {ok} |" for c, h, ok in _claims(r)]
    L += [""]
    d = r["datasets"]
    L += ["## Data", "",
          f"- push-frame pairs: {d['push-frame']['pairs']} (`pile-drake collect --kind push-frame --seed 100`, "
          f"{d['push-frame']['seconds']:.0f} s); random-action test pairs: {d['random']['pairs']} (seed 101, "
          f"{d['random']['seconds']:.0f} s). 30-200 carrots, 32 x 32, the 3,240-action grid.", ""]
    trained = r.get("training", {}).get("trained", {})
    if trained:
        L += ["- models trained in this run and evaluated in every section instead of the shipped ones (`--train`): "
              + "; ".join(f"{k} on {v['pairs']} pairs" + (f", {v['epochs']} epochs" if "epochs" in v else "")
                          + f" ({v['seconds']:.0f} s)" for k, v in trained.items())
              + (". DVF-Original trained on random-action triples collected with seed 102" if "dvf-original" in trained else "")
              + (f". Shipped: {', '.join(m for m in training.TRAINABLE if m not in trained)}."
                 if set(training.TRAINABLE) - set(trained) else "."), ""]
    else:
        L += ["- models: the shipped ones (`models/foresight/`); `pile-drake report --train all` trains them on "
              "this run's data first.", ""]

    p = r["prediction"]
    L += ["## Prediction error (the paper's Table 1)", "",
          f"Mean and standard deviation of `||f(I, u) - I'||_F` over the {p['pairs']} random-action test pairs "
          "(`pile-drake evaluate prediction`). Models as listed under Data; *refit*: the linear model fitted in "
          "this run on its push-frame pairs (local-support NNLS) beside the shipped one.", "",
          "| model | mean | std | parameters | training pairs | paper (its own data) |", "|---|---|---|---|---|---|"]
    for name, t in p["table"].items():
        L.append(f"| {name} | {_f(t['mean_frobenius'])} | {_f(t['std_frobenius'])} | {t['parameters']} | "
                 f"{t['training_pairs']} | {_f(t['paper']) if t['paper'] else '-'} |")
    L += ["", "![prediction error](results/prediction_error.png)", ""]

    ls = r["lstsq"]
    L += ["## Least squares: OLS, NNLS, row-sum, column-sum", "",
          f"One matrix per method on the push length {ls['length']} m pairs, {cfg.lstsq_train}/{cfg.lstsq_test} "
          f"train/test split (seed 0), images at {ls['resolution']} x {ls['resolution']}, full rows as in the paper "
          "(`pile-drake evaluate lstsq`).", "",
          "| method | test mean | test std | fit (s) |", "|---|---|---|---|"]
    for name, t in ls["results"].items():
        L.append(f"| {name} | {_f(t['mean_frobenius'])} | {_f(t['std_frobenius'])} | {_f(t.get('fit_seconds'), 1)} |")
    L += ["", "![least squares](results/lstsq.png)", ""]

    L += ["## Kernels and step response", "",
          "Rows of the shipped linear model's 0.12 m matrix, in the push frame (where each output pixel's mass "
          "comes from), and what each model predicts for one push into a uniform layer of carrots "
          f"(mass before {r['kernels']['mass_before']:.1f}; after: "
          + ", ".join(f"{k} {v:.1f}" for k, v in r["kernels"]["mass_after"].items()) + ").", "",
          "![kernels](results/kernels.png)", "", "![step response](results/step_response.png)", ""]

    L += ["## Closed loop: descent curves", "",
          f"Square target, {cfg.pushes} pushes, seeds 0-{cfg.seeds - 1} (the pile's initial condition), the core loop "
          f"of `pile-drake sweep` (identical to the Drake diagram); the oracle simulates "
          f"{_oracle_subset(cfg)} at each step. *Converged*: final `V_true` <= 20% of initial. "
          "*Stuck*: the longest run of one action repeated with `V_true` unchanged before the pile converged.", ""]
    for count, summary in r["loops"].items():
        L += [f"### {count} carrots", "", "| model | final / initial V_true (mean +- std) | converged | stuck (pushes) "
              "| control step (median) |", "|---|---|---|---|---|"]
        for m, s in summary.items():
            L.append(f"| {m} | {_f(s['mean'])} +- {_f(s['std'])} | {s['converged']}/{s['runs']} | {s['max_repeats']} "
                     f"| {1000 * s['median_control_seconds']:.0f} ms |")
        L += ["", f"![descent {count}](results/descent_{count}.png)", ""]
        if int(count) * CARROT_AREA > SQUARE_AREA:
            L += [_too_small(int(count), "these rows measure the target as much as the controller"), ""]
    L += ["Predicted against realised change of `V` per push (largest pile):", "", "![dV](results/delta_v.png)", ""]

    L += ["## Non-convex targets", "", f"{cfg.target_pushes} pushes, seeds 0-{cfg.target_seeds - 1}, 100 carrots; "
          "`letter` is an `S` mask image written by the report (any square mask image works as a target).", "",
          "| target | model | final / initial V_true | converged (<= 20%) |", "|---|---|---|---|"]
    for t, by_model in r["targets"].items():
        for m, s in by_model.items():
            L.append(f"| {t} | {m} | {_f(s['mean'])} +- {_f(s['std'])} | {s['converged']}/{s['runs']} |")
    L += [""] + [f"![{t}](results/target_{t}.png)" for t in r["targets"]] + [""]

    L += ["## Compute per control step", "", "One decision over the whole 3,240-action grid, 100 carrots, this "
          f"machine's CPU (median of {cfg.timing_repeats} after a warm-up), beside the paper's figures.", "",
          "| model | this run | paper |", "|---|---|---|"]
    for m, c in r["compute"].items():
        L.append(f"| {m} | {1000 * c['seconds']:.1f} ms | {c['paper']} |")
    L += [""]

    L += ["## The experiment: arm and rendered camera", "",
          f"The iiwa executes the pushes, a rendered RGB camera and `RgbToPileImage` give the image; the models "
          f"were trained on raster images only (docs/arm.md). {cfg.arm_pushes} pushes, seeds 0-{cfg.arm_seeds - 1}; "
          "*converged*: final `V_true` <= 30% of initial.", "",
          "| model | final / initial V_true | converged | max tracking (mm) | max joint speed / limit | unreachable "
          "| camera vs raster | s / push |", "|---|---|---|---|---|---|---|---|"]
    for m, a in r["arm"].items():
        L.append(f"| {m} | {_f(a['mean'])} +- {_f(a['std'])} | {a['converged']}/{a['runs']} | {a['max_tracking_mm']:.2f} "
                 f"| {a['max_speed_ratio']:.2f} | {a['unreachable']} | {a['camera_diff']:.4f} | {a['seconds_per_push']:.1f} |")
    L += [""]

    L += ["## Generalisation", "", f"The shipped linear model (trained on 30-200 pieces of radius 10 mm, friction "
          f"0.6) on piles outside that range; square target, {cfg.pushes} pushes, seeds 0-{cfg.generalisation_seeds - 1}.",
          "", "| pile | final / initial V_true | converged (<= 20%) |", "|---|---|---|"]
    for name, s in r["generalisation"].items():
        L.append(f"| {name} | {_f(s['mean'])} +- {_f(s['std'])} | {s['converged']}/{s['runs']} |")
    L += [""]
    if any(name.endswith("pieces") and int(name.split()[0]) * CARROT_AREA > SQUARE_AREA for name in r["generalisation"]):
        L += [_too_small(300, "its row measures the target, not the model"), ""]

    L += ["## Beyond the paper: how well each model ranks the pushes", "",
          f"At {cfg.ranking_states} settled 100-carrot piles (seeds 1000+), {cfg.ranking_actions} random actions of "
          "the grid, each simulated to get its true `V`: the Spearman correlation between the model's predicted `V` "
          "and the true one, and the regret (true `V` of the model's choice minus the best true `V`).", "",
          "| model | Spearman (mean) | regret (mean, mm) |", "|---|---|---|"]
    for m, k in r["ranking"].items():
        L.append(f"| {m} | {_f(k['spearman_mean'])} | {1000 * k['regret_mean']:.2f} |")
    L += ["", "![ranking](results/ranking.png)", ""]
    if "transfer" in r:
        L += transfer_markdown(r["transfer"])
    if "planning" in r:
        L += planning_markdown(r["planning"])
    if "adaptation" in r:
        L += adaptation_markdown(r["adaptation"])
    return "\n".join(L) + "\n"


def _fewer_seeds(t: dict) -> str:
    """The rows run on fewer seeds than the study's, as a parenthesis ('' if none)."""
    fewer = [f"0-{n - 1} for {what}" for n, what in ((t.get("dvf_seeds", t["seeds"]), "the DVF models, whose "
                                                      "decisions take seconds on a CPU"),
                                                     (t.get("refit_seeds", t["seeds"]), "the multibody fit"))
             if 0 < n != t["seeds"]]
    return f" ({'; '.join(fewer)})" if fewer else ""


def _paper_question(loops: dict, engines: list) -> list[str]:
    """The paper's question, answered from the table: on the second engine, does DVF-Affine
    fail where the linear model succeeds?"""
    if "linear" not in loops or "dvf-affine" not in loops or len(engines) < 2:
        return []
    other = engines[-1]

    def said(label):
        c = loops[label][other]
        return f"{label} converged in {c['converged']} of {c['runs']} runs (final / initial `V_true` {_f(c['mean'])})"

    lin, aff = loops["linear"][other], loops["dvf-affine"][other]
    verdict = ("DVF-Affine fails where the linear model succeeds, as on the paper's real pile"
               if lin["converged"] / lin["runs"] >= 0.8 and aff["converged"] / aff["runs"] <= 0.5 else
               "unlike the paper's real pile, DVF-Affine does not fail where the linear model succeeds"
               if aff["converged"] / aff["runs"] >= lin["converged"] / lin["runs"] - 0.2 else
               "DVF-Affine does worse than the linear model, though it does not fail outright")
    return [f"**The paper's question, on the {other} pile:** {said('linear')}; {said('dvf-affine')}: {verdict}.", ""]


def transfer_markdown(t: dict) -> list[str]:
    """The transfer study's section (:mod:`.transfer`)."""
    engines = list(next(iter(t["prediction"].values())))
    L = ["## Across physics engines: the paper's sim-to-real test with Drake's multibody pile", "",
         "The paper trains in simulation and tests on the real pile. Here the second pile is Drake's: the same piece "
         "shapes and initial piles as pymunk's, as free bodies in a `MultibodyPlant` pushed by a PD-driven bar "
         f"(docs/multibody.md), seen by the rendered camera. {t['carrots']} carrots, square target, "
         f"{t['pushes']} pushes, seeds 0-{t['seeds'] - 1}{_fewer_seeds(t)}; "
         "*converged*: final `V_true` <= 20% of initial; "
         "*pushes to 20%*: median over the runs that got there. "
         + ("Every model but the last row was trained on pymunk data only." if t.get("refit_seeds", 1)
            else "Every model was trained on pymunk data only."), "",
         "| model | " + " | ".join(f"{e}: final / initial V_true | {e}: converged | {e}: pushes to 20%" for e in engines)
         + " |", "|---|" + "---|---|---|" * len(engines)]
    for label, per in t["loops"].items():
        cells = []
        for e in engines:
            c = per[e]
            p20 = "-" if c["pushes_to_20"] is None else f"{c['pushes_to_20']:.0f}"
            cells.append(f"{_f(c['mean'])} +- {_f(c['std'])} | {c['converged']}/{c['runs']} | {p20}")
        L.append(f"| {label} | " + " | ".join(cells) + " |")
    L += ["", *_paper_question(t["loops"], engines), *[f"![{e} descent](results/transfer_descent_{e}.png)" for e in engines], ""]
    mb = [c["multibody"] for c in t["loops"].values() if "multibody" in c]
    if mb:
        L += [f"Multibody physics over these runs: {sum(c['faults'] for c in mb)} runs stopped by a pile fault, "
              f"{sum(c['off_board'] for c in mb)} pieces off the board at the end, fastest piece at image time "
              f"{1000 * max(c['max_piece_speed'] for c in mb):.2f} mm/s, at most {max(c['max_layers'] for c in mb)} "
              f"layer(s); {sum(c['seconds_per_push'] for c in mb) / len(mb):.1f} s of wall time per push "
              "(camera and model included).", ""]
    d = t["datasets"]
    L += ["Prediction error `||f(I, u) - I'||_F` (mean) of the linear model fitted on each engine's push-frame pairs "
          "(local-support NNLS, as shipped), tested on each engine's random-action pairs: "
          + "; ".join(f"{e}: {d[e]['push-frame']['pairs']} training pairs (seed {d[e]['push-frame']['seed']}), "
                      f"{d[e]['random']['pairs']} test pairs (seed {d[e]['random']['seed']})" for e in engines) + ".",
          "", "| trained on \\ tested on | " + " | ".join(engines) + " |", "|---|" + "---|" * len(engines)]
    for name, per in t["prediction"].items():
        L.append(f"| {name} | " + " | ".join(_f(per[e]) for e in engines) + " |")
    L += [""]
    return L
