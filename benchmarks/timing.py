"""Helpers shared by the benchmark scripts (run them from the repository root): timing,
the machine timed on, the inputs of one control step, and a result page."""

import statistics
import time


def median_seconds(fn, repeats: int) -> float:
    """Median wall time of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


SIMD_FLAGS = ("avx2", "fma", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16")  # what decides a GEMM's speed


def machine() -> dict:
    """The CPU the timings ran on (lscpu's model name, its core count and the SIMD flags of
    ``SIMD_FLAGS`` it has), from /proc/cpuinfo; empty fields where that cannot be read."""
    import os

    name, flags = "", set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and not name:
                    name = value.strip()
                elif key.strip() == "flags" and not flags:
                    flags = set(value.split())
    except OSError:
        pass
    return {"cpu": name, "cores": os.cpu_count(), "flags": [f for f in SIMD_FLAGS if f in flags]}


def control_step_inputs(resolution: int = 32):
    """``(image, grid, lyapunov)`` of one control step on the default pile (seed 0): its
    raster image, the default action grid and the square target's Lyapunov function."""
    from pile_drake.pile.actions import ActionGridSpec
    from pile_drake.pile.params import PileParams
    from pile_drake.pile.pymunk_engine import PilePhysics
    from pile_drake.task.lyapunov import LyapunovFunction
    from pile_drake.task.targets import make_target
    from pile_drake.vision.raster import PileRasterizer

    physics, state = PilePhysics.random(PileParams(), 0)
    board = physics.params.board
    image = PileRasterizer(physics.shapes, board, resolution).render(physics.layout.carrot_poses(state))
    return image, ActionGridSpec().build(board), LyapunovFunction(make_target("square", board), resolution)


def write_result_page(name: str, title: str, command: str, text: str):
    """``benchmarks/results/<name>.md``: ``title``, the ``command`` that measured it, the
    date, and ``text``; returns its path."""
    import os
    from pathlib import Path

    out = Path(__file__).resolve().parent / "results" / f"{name}.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(f"# {title}\n\n`{command}`, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores.\n\n{text}\n")
    return out
