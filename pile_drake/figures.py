"""Plots people would rather look at than read: image sequences and descent curves."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_image_sequence(images, path, target_mask=None, every: int = 1, columns: int = 8, title: str = ""):
    """Grid of pile images I_0, I_every, ... with the target outlined."""
    plt = _pyplot()
    idx = list(range(0, len(images), max(1, every)))
    if idx[-1] != len(images) - 1:
        idx.append(len(images) - 1)
    cols = min(columns, len(idx))
    rows = int(np.ceil(len(idx) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.6 * cols, 1.75 * rows + 0.3), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, k in zip(axes.ravel(), idx):
        ax.imshow(images[k], cmap="Oranges", vmin=0, vmax=1, interpolation="nearest")
        if target_mask is not None:
            ax.contour(target_mask.astype(float), levels=[0.5], colors="tab:blue", linewidths=1.0)
        ax.set_title(f"$I_{{{k}}}$", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def save_descent_plot(results: list[dict], path, title: str = "Lyapunov descent"):
    """V (image), V_true and predicted V per push for one or more runs."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for r in results:
        label = f"{r['model']} seed {r['seed']}"
        ks = [0] + [s["k"] + 1 for s in r["steps"]]
        v = [r["initial"]["V"]] + [s["V"] for s in r["steps"]]
        vt = [r["initial"]["V_true"]] + [s["V_true"] for s in r["steps"]]
        pred = [s["predicted_V"] for s in r["steps"]]
        line = axes[0].plot(ks, v, label=f"V, {label}")[0]
        axes[0].plot(ks[1:], pred, "--", color=line.get_color(), alpha=0.7, label=f"predicted V, {label}")
        axes[1].plot(ks, vt, color=line.get_color(), label=label)
    axes[0].set(xlabel="push k", ylabel="V(I_k)  [m]", title="image Lyapunov value")
    axes[1].set(xlabel="push k", ylabel="V_true  [m]", title="mean centroid distance to target")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    axes[0].legend(fontsize=7)
    if len(results) <= 6:
        axes[1].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
