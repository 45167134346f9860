"""Runs every section of the report and writes ``results.md`` with its figures."""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from . import sections, training
from .config import ReportConfig


def _f(x, digits=3):
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{digits}f}"


class _Timer:
    def __init__(self):
        self.seconds = {}

    def run(self, name, fn, *args, **kwargs):
        t = time.perf_counter()
        out = fn(*args, **kwargs)
        self.seconds[name] = time.perf_counter() - t
        print(f"report: {name} done in {self.seconds[name]:.0f} s", flush=True)
        return out


def build_report(cfg: ReportConfig, out_dir, work_dir, workers: int = 2, progress: bool = True,
                 command: str = "pile-drake report", train: tuple[str, ...] = ()) -> Path:
    """Run the report's experiments with ``cfg`` (datasets in ``work_dir``) and write
    ``out_dir/results.md`` and ``out_dir/results/*.png``; returns the markdown's path.
    ``train`` names models (of :data:`training.TRAINABLE`) to fit on this run's data and
    evaluate instead of the shipped ones."""
    from ..core.executor import make_executor

    out_dir, work_dir = Path(out_dir), Path(work_dir)
    fig_dir = out_dir / "results"
    fig_dir.mkdir(parents=True, exist_ok=True)
    work_dir.mkdir(parents=True, exist_ok=True)
    executor = make_executor(workers)
    timer = _Timer()
    started = time.perf_counter()

    data = timer.run("datasets", sections.collect_data, cfg, work_dir, executor, progress)
    lstsq = timer.run("least squares", sections.lstsq_section, cfg, data["push-frame"], fig_dir, workers, progress)
    refit = timer.run("refit", sections.refit_models, data["push-frame"], work_dir, workers, progress, executor)
    trained = {"dir": None, "trained": {}}
    if train:
        trained = timer.run("training", training.train_models, train, cfg, data, refit, work_dir, executor, progress)
    with training.using_models(trained["dir"]):
        prediction = timer.run("prediction table", sections.prediction_section, data["random"], refit, fig_dir,
                               "linear" not in train)
        kernels = timer.run("kernels", sections.kernel_section, fig_dir)
        loops = timer.run("closed loops", sections.loop_section, cfg, fig_dir, executor, progress)
        targets = timer.run("targets", sections.target_section, cfg, work_dir, fig_dir, executor, progress)
        compute = timer.run("compute", sections.compute_section, cfg)
        arm = timer.run("arm", sections.arm_section, cfg, progress)
        general = timer.run("generalisation", sections.generalisation_section, cfg, executor, progress)
        ranking = timer.run("ranking", sections.ranking_section, cfg, fig_dir)
    total = time.perf_counter() - started

    results = {"config": {k: v for k, v in cfg.__dict__.items()}, "seconds": timer.seconds, "total_seconds": total,
               "datasets": {k: {kk: vv for kk, vv in v.items() if kk != "data"} for k, v in data.items()},
               "training": trained, "lstsq": lstsq, "prediction": prediction, "kernels": kernels,
               "loops": {str(k): v["summary"] for k, v in loops.items()}, "targets": targets, "compute": compute,
               "arm": arm, "generalisation": general, "ranking": ranking,
               "run": {"command": command, "workers": workers, "generated": _now()}}
    (fig_dir / "results.json").write_text(json.dumps(results, indent=1, default=str))
    return _write_markdown(out_dir, _markdown(cfg, results))


def render_report(results_json, out_dir=None) -> Path:
    """Write ``results.md`` again from a run's ``results/results.json`` (by default beside
    it, in the folder above ``results/``) without rerunning anything: for a change of the
    report's text or tables. The numbers, the run's command and its time are the run's."""
    results_json = Path(results_json)
    try:
        r = json.loads(results_json.read_text())
        known = {f.name for f in dataclasses.fields(ReportConfig)}  # options of older versions are dropped
        cfg = ReportConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in r["config"].items() if k in known})
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{str(results_json)!r} is not a report's results.json: {err}") from None
    # runs from before the run was recorded: the file's time, the command unknown
    r["run"] = {"command": "pile-drake report", "workers": "?", "generated": _now(results_json.stat().st_mtime),
                **r.get("run", {})}
    out_dir = Path(out_dir) if out_dir else results_json.parent.parent
    return _write_markdown(out_dir, _markdown(cfg, r))


def _oracle_subset(cfg) -> str:
    n = cfg.oracle_max_simulated
    if cfg.oracle_proposal == "random":
        return f"a random {n} of the candidates"
    model = "switched-linear" if cfg.oracle_proposal in ("auto", "linear") else cfg.oracle_proposal
    return f"the {n} candidates the {model} model predicts best"


def _now(timestamp: float | None = None) -> str:
    when = datetime.now(timezone.utc) if timestamp is None else datetime.fromtimestamp(timestamp, timezone.utc)
    return when.strftime("%Y-%m-%d %H:%M UTC")


def _write_markdown(out_dir: Path, md: str) -> Path:
    path = Path(out_dir) / "results.md"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(md)
    tmp.replace(path)
    return path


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
    return out


def _markdown(cfg, r) -> str:
    L = []
    run = r["run"]
    L += ["# Reproduction report", "",
          f"Generated by `{run['command']}` ({cfg.name} run) on {run['generated']}, {os.cpu_count()} CPU cores "
          f"({platform.processor() or platform.machine()}), {run['workers']} worker processes. Total wall time "
          f"**{r['total_seconds'] / 60:.1f} min** ({', '.join(f'{k} {v:.0f} s' for k, v in r['seconds'].items())}).",
          "Every number below was measured in this run; figures are in `results/`, raw numbers in "
          "`results/results.json`.", ""]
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

    L += ["## Beyond the paper: how well each model ranks the pushes", "",
          f"At {cfg.ranking_states} settled 100-carrot piles (seeds 1000+), {cfg.ranking_actions} random actions of "
          "the grid, each simulated to get its true `V`: the Spearman correlation between the model's predicted `V` "
          "and the true one, and the regret (true `V` of the model's choice minus the best true `V`).", "",
          "| model | Spearman (mean) | regret (mean, mm) |", "|---|---|---|"]
    for m, k in r["ranking"].items():
        L.append(f"| {m} | {_f(k['spearman_mean'])} | {1000 * k['regret_mean']:.2f} |")
    L += ["", "![ranking](results/ranking.png)", ""]
    return "\n".join(L) + "\n"
