"""The datasets every study after uses: push-frame pairs (seed 100) and random-action test
pairs (seed 101), at 32 x 32, collected in the work folder (resumed if there)."""

from __future__ import annotations

from pathlib import Path

from ..common import collect_pairs, pairs_store
from ..study import Context, Study


def collections(cfg) -> tuple:
    """``(kind, pairs, seed)`` of each dataset."""
    return (("push-frame", cfg.push_pairs, 100), ("random", cfg.test_pairs, 101))


def collect_data(cfg, work: Path, executor, progress: bool) -> dict:
    """Push-frame pairs (seed 100) and random-action test pairs (seed 101), at 32 x 32."""
    return {kind: collect_pairs(kind, n, seed, work, executor, progress) for kind, n, seed in collections(cfg)}


def plan(ctx: Context, costs) -> list:
    """A collection per dataset (the chunks its store holds are kept)."""
    return [
        costs.collection(f"collect {kind}", *pairs_store(kind, n, seed, ctx.work))
        for kind, n, seed in collections(ctx.cfg)
    ]


def run(ctx: Context) -> dict:
    """The datasets, left in ``ctx.data`` for the later studies; their numbers without the
    datasets themselves."""
    ctx.data = collect_data(ctx.cfg, ctx.work, ctx.executor, ctx.progress)
    return {k: {kk: vv for kk, vv in v.items() if kk != "data"} for k, v in ctx.data.items()}


def render(d: dict, cfg) -> str:
    """The page's Data section (its models line is :mod:`.models`')."""
    return "\n".join(
        [
            "## Data",
            "",
            f"- push-frame pairs: {d['push-frame']['pairs']} (`pile-drake collect --kind push-frame --seed 100`, "
            f"{d['push-frame']['seconds']:.0f} s); random-action test pairs: {d['random']['pairs']} (seed 101, "
            f"{d['random']['seconds']:.0f} s). 30-200 carrots, 32 x 32, the 3,240-action grid.",
            "",
        ]
    )


STUDY = Study("datasets", "datasets", run, render, plan=plan)
