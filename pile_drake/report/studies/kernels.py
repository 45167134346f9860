"""Kernels and step response: rows of the shipped linear model's matrix, and what each
model predicts for one push into a uniform layer of carrots."""

from __future__ import annotations

import numpy as np

from ...pile.params import PileParams
from .. import figures
from ..common import BOARD
from ..study import Context, Study


def run(ctx: Context) -> dict:
    """The kernel figure, and each model's prediction of one push into a uniform layer."""
    from ...foresight import make_model
    from ...visualization.figures import save_kernel_figure

    fig_dir = ctx.fig_dir
    linear = make_model("linear", board=BOARD)
    save_kernel_figure(linear, fig_dir / "kernels.png", PileParams().bar_width, 2)
    image = np.full((32, 32), 0.3, np.float32)
    action = np.array([0.0, -0.1, np.pi / 2, 0.12])
    preds = {
        name: make_model(name, board=BOARD).predict(image[None], action[None])[0]
        for name in ("linear", "object-centric", "dvf-affine", "dvf-original")
    }
    figures.step_response(preds, image, action, fig_dir / "step_response.png")
    return {"mass_after": {k: float(v.sum()) for k, v in preds.items()}, "mass_before": float(image.sum())}


def plan(ctx: Context, costs) -> list:
    """Figures, on the head."""
    from ..plan import UNIT_SECONDS

    return [costs.head("kernels", UNIT_SECONDS["kernels"])]


def render(k: dict, cfg) -> str:
    """The section's text and figures."""
    return "\n".join(
        [
            "## Kernels and step response",
            "",
            "Rows of the shipped linear model's 0.12 m matrix, in the push frame (where each output pixel's mass "
            "comes from), and what each model predicts for one push into a uniform layer of carrots "
            f"(mass before {k['mass_before']:.1f}; after: "
            + ", ".join(f"{name} {v:.1f}" for name, v in k["mass_after"].items())
            + ").",
            "",
            "![kernels](results/kernels.png)",
            "",
            "![step response](results/step_response.png)",
            "",
        ]
    )


STUDY = Study("kernels", "kernels", run, render, plan=plan)
