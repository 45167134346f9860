"""The report's figures: one idea each, labelled axes with units, a legend."""

from __future__ import annotations

import numpy as np

from ..visualization import colormaps
from ..visualization.figures import _pyplot, _save

COLORS = {
    "oracle": "black",
    "linear": "tab:orange",
    "object-centric": "tab:green",
    "dvf-original": "tab:purple",
    "dvf-affine": "tab:red",
    "identity": "tab:gray",
    "linear (refit)": "tab:brown",
}


def descent_curves(runs_by_model: dict[str, list[dict]], path, title: str):
    """Mean and spread (min-max band) of V_true / initial per push, one line per model."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for model, runs in runs_by_model.items():
        curves = np.array([[1.0] + [s["V_true"] / r["initial"]["V_true"] for s in r["steps"]] for r in runs])
        k = np.arange(curves.shape[1])
        color = COLORS.get(model, COLORS["oracle"] if model.startswith("oracle") else None)
        ax.plot(k, curves.mean(0), color=color, label=f"{model} (mean of {len(runs)})")
        ax.fill_between(k, curves.min(0), curves.max(0), color=color, alpha=0.15)
    ax.set(xlabel="push k", ylabel="V_true(k) / V_true(0)", title=title)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path)


def adaptation_curves(adapting_runs: dict[str, list[dict]], path):
    """Per pile kind, the adapted model's next-push prediction error over the fixed model's
    on the same pushes (summed over the runs), per push: below 1, adapting helps."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for name, runs in adapting_runs.items():
        n = min(len(r["adaptation"]["errors"]) for r in runs)
        adapted = np.sum([r["adaptation"]["errors"][:n] for r in runs], axis=0)
        fixed = np.sum([r["adaptation"]["fixed_errors"][:n] for r in runs], axis=0)
        ax.plot(np.arange(1, n + 1), adapted / np.maximum(fixed, 1e-12), label=f"{name} ({len(runs)} runs)")
    ax.axhline(1.0, color="gray", lw=0.8)
    ax.set(
        xlabel="observed push",
        ylabel="adapted / fixed prediction error",
        title="online adaptation: the next push's prediction error",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path)


def delta_v_scatter(runs_by_model: dict[str, list[dict]], path):
    """Predicted against realised change of V per push, per model."""
    plt = _pyplot()
    models = [m for m in runs_by_model if m != "identity"]
    fig, axes = plt.subplots(1, len(models), figsize=(3.0 * len(models), 3.2), squeeze=False)
    for ax, model in zip(axes[0], models):
        pred, real = [], []
        for r in runs_by_model[model]:
            v_before = [r["initial"]["V"]] + [s["V"] for s in r["steps"][:-1]]
            for s, vb in zip(r["steps"], v_before):
                if s["predicted_V"] is not None and s["V"] is not None and vb is not None:
                    pred.append(s["predicted_V"] - vb)
                    real.append(s["V"] - vb)
        pred, real = np.array(pred), np.array(real)
        ax.scatter(1000 * real, 1000 * pred, s=6, alpha=0.5, color=COLORS.get(model))
        lim = 1000 * max(np.abs(np.concatenate([pred, real, [1e-4]])).max(), 1e-4)
        ax.plot([-lim, lim], [-lim, lim], "k--", lw=0.8, label="predicted = realised")
        corr = np.corrcoef(real, pred)[0, 1] if len(pred) > 2 and real.std() > 0 and pred.std() > 0 else float("nan")
        ax.set(xlabel="realised dV per push [mm]", ylabel="predicted dV [mm]", title=f"{model} (r = {corr:.2f})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)


def ranking_bars(ranking: dict, path):
    """Spearman correlation of predicted vs true V over the grid, and the regret of the
    chosen action, per model."""
    plt = _pyplot()
    models = list(ranking)
    rho = [ranking[m]["spearman_mean"] for m in models]
    regret = [1000 * ranking[m]["regret_mean"] for m in models]
    colors = [COLORS.get(m, "tab:blue") for m in models]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    axes[0].bar(models, rho, color=colors)
    axes[0].set(ylabel="Spearman rank correlation", title="ranking of the grid's pushes", ylim=(min(0, min(rho)), 1))
    axes[1].bar(models, regret, color=colors)
    axes[1].set(ylabel="true V(chosen) - best true V [mm]", title="cost of the chosen push")
    for ax in axes:
        ax.tick_params(axis="x", rotation=30, labelsize=8)
        ax.grid(alpha=0.3, axis="y")
    _save(fig, path)


def step_response(predictions: dict[str, np.ndarray], image: np.ndarray, action, path):
    """What each model predicts for one push into a uniform layer of carrots."""
    plt = _pyplot()
    names = list(predictions)
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(2.3 * (len(names) + 1), 2.7), squeeze=False)
    axes = axes[0]
    panels = [("input (uniform 0.3)", image)] + [(n, predictions[n]) for n in names]
    for ax, (name, img) in zip(axes, panels):
        ax.imshow(img, cmap=colormaps.IMAGE, vmin=0, vmax=1, interpolation="nearest")
        ax.set_title(name, fontsize=8)
        ax.axis("off")
    fig.suptitle(
        f"step response (coverage 0 white - 1 dark orange): push from ({action[0]:+.2f}, "
        f"{action[1]:+.2f}) m along {np.degrees(action[2]):.0f} deg for {action[3]:.2f} m",
        fontsize=9,
    )
    _save(fig, path)


def prediction_bars(table: dict, path):
    """Mean test prediction error per model, with its standard deviation."""
    plt = _pyplot()
    models = list(table)
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    ax.bar(
        models,
        [table[m]["mean_frobenius"] for m in models],
        yerr=[table[m]["std_frobenius"] for m in models],
        color=[COLORS.get(m, "tab:blue") for m in models],
        capsize=3,
    )
    ax.set(ylabel="mean ||f(I, u) - I'||_F", title="prediction error on random-action test pairs")
    ax.tick_params(axis="x", rotation=30, labelsize=8)
    ax.grid(alpha=0.3, axis="y")
    _save(fig, path)
