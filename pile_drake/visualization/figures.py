"""Plots people would rather look at than read: image sequences, descent curves, kernels,
the least-squares chart and training curves (matplotlib, no Drake; the colour maps of
:mod:`~pile_drake.visualization.colormaps`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..util.files import atomic_path
from . import colormaps


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path) -> None:
    """Lay out, write (atomically, creating the folder) and close a figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)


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
        ax.imshow(images[k], cmap=colormaps.IMAGE, vmin=0, vmax=1, interpolation="nearest")
        if target_mask is not None:
            ax.contour(target_mask.astype(float), levels=[0.5], colors="tab:blue", linewidths=1.0)
        ax.set_title(f"$I_{{{k}}}$", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    _save(fig, path)


def save_descent_plot(results: list[dict], path, title: str = "Lyapunov descent"):
    """V (image), V_true and predicted V per push for one or more runs."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for r in results:
        label = f"{r['model']} seed {r['seed']}"
        ks = [0] + [s["k"] + 1 for s in r["steps"]]
        v = [r["initial"]["V"]] + [s["V"] for s in r["steps"]]
        # V_true is null where nobody knew the true pile (a real robot)
        vt = [float("nan") if x is None else x for x in [r["initial"]["V_true"]] + [s["V_true"] for s in r["steps"]]]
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
    _save(fig, path)


def save_kernel_figure(model, path, bar_width: float, length_bin: int | None = None):
    """The paper's kernel figure: kernels A[i, j, :, :] of push-frame pixels outside,
    inside and at the front edge of the push rectangle (of a bar ``bar_width`` m wide),
    and the step response from an all-0.5 image, for one push-length bin (default: the
    longest)."""
    plt = _pyplot()
    b = len(model.lengths) - 1 if length_bin is None else int(length_bin)
    n = model.resolution
    px = model.board.side / n
    length = model.lengths[b]
    # Push frame: the rectangle is centred on the image centre, pushing towards +column.
    centre = n / 2.0
    half_len = 0.5 * length / px
    pixels = {
        "outside (far behind)": (int(centre), int(max(0, centre - half_len - 6))),
        "inside (rectangle middle)": (int(centre), int(centre)),
        "front edge (ahead of the bar)": (int(centre), int(min(n - 1, centre + half_len + 1))),
        "beside the rectangle": (int(min(n - 1, centre + (0.5 * bar_width + 0.02) / px + 2)), int(centre + half_len)),
    }
    fig, axes = plt.subplots(1, len(pixels) + 1, figsize=(3.0 * (len(pixels) + 1), 3.3))
    rect = dict(
        xy=(centre - half_len - 0.5, centre - 0.5 * bar_width / px - 0.5), width=2 * half_len, height=bar_width / px
    )
    for ax, (label, (r, c)) in zip(axes, pixels.items()):
        k = model.kernel(b, r, c)
        vmax = max(float(np.abs(k).max()), 1e-6)
        im = ax.imshow(k, cmap=colormaps.KERNEL, vmin=0, vmax=vmax, interpolation="nearest")
        ax.plot([c], [r], "c+", ms=10, mew=2)
        ax.add_patch(plt.Rectangle(**rect, fill=False, ec="tab:cyan", lw=1, ls="--"))
        ax.set_title(f"kernel of ({r}, {c})\n{label}", fontsize=9)
        ax.axis("off")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)
    step = (model.matrices[b] @ np.full(n * n, 0.5)).reshape(n, n)
    im = axes[-1].imshow(step, cmap=colormaps.KERNEL, interpolation="nearest")
    axes[-1].add_patch(plt.Rectangle(**rect, fill=False, ec="tab:cyan", lw=1, ls="--"))
    axes[-1].set_title("step response A·0.5\n(push frame, push → +col)", fontsize=9)
    axes[-1].axis("off")
    fig.colorbar(im, ax=axes[-1], fraction=0.046, pad=0.02)
    fig.suptitle(
        f"switched-linear kernels, push length {length:.2f} m ({model.metadata.get('method', '?')})", fontsize=10
    )
    _save(fig, path)


def save_lstsq_chart(comparison: dict, path):
    """Bar chart of test prediction error per least-squares family, identity beside."""
    plt = _pyplot()
    names = list(comparison["results"])
    means = [comparison["results"][k]["mean_frobenius"] for k in names]
    stds = [comparison["results"][k]["std_frobenius"] for k in names]
    fig, ax = plt.subplots(figsize=(6, 3.4))
    colors = ["tab:gray"] + ["tab:blue"] * (len(names) - 1)
    ax.bar(names, means, yerr=stds, capsize=4, color=colors)
    for i, m in enumerate(means):
        ax.text(i, m, f"{m:.3f}", ha="center", va="bottom", fontsize=8)
    ax.set_ylabel("test ||I_{k+1} - f(I_k, u)||_F")
    ax.set_title(
        f"least-squares families, push length {comparison['length']:.2f} m, "
        f"{comparison['train']}/{comparison['test']} split",
        fontsize=9,
    )
    ax.grid(axis="y", alpha=0.3)
    _save(fig, path)


def save_training_curves(histories: list[dict], path, title: str = "training"):
    """Train and validation Frobenius loss per epoch, one line pair per network."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.4))
    for i, h in enumerate(histories):
        label = f"net {i}: " if len(histories) > 1 else ""
        line = ax.plot(h["train"], label=f"{label}train")[0]
        ax.plot(h["validation"], "--", color=line.get_color(), label=f"{label}validation")
    ax.set(xlabel="epoch", ylabel="mean ||prediction - I_{k+1}||_F", title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    _save(fig, path)
