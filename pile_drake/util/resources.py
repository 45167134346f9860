"""What a request costs in memory, estimated before any work, so that an impossible one
(``--resolution 10000``) is refused with the numbers instead of allocating until the
kernel kills the process.

The estimates count the few arrays that dominate, as measured on this package (peak RSS
of ``pile-drake run --pushes 1``: identity at 512 x 512 +0.1 GB over the interpreter, the
switched-linear model at 32 x 32 +0.48 GB and at 64 x 64 +2.0 GB, in line with the terms
below); the rest of a run is a few hundred MB that does not grow with the request.
"""

from __future__ import annotations

import os

GB = 10**9
BASELINE = int(0.3 * GB)  # the interpreter, numpy, Drake and torch loaded, before any array

# Bytes per action per pixel of the push-frame operators (T, T^-1 and the splat as
# sparse matrices, about four float64 + int32 entries per row each, and the blend mask).
PUSH_FRAME_BYTES = 3 * 4 * 12 + 8
# The compiled switched-linear scorer: G and H side by side, float32.
SCORER_BYTES = 2 * 4
# An adapting scorer also keeps every action's u_d and u_1, float64.
ADAPT_BYTES = 2 * 8


def raster_bytes(resolution: int, supersample: int = 16) -> int:
    """The area-exact rasteriser's fine coverage grid and its two temporaries."""
    return 3 * resolution * supersample * (resolution + 1) * 8


def closed_loop_memory(
    resolution: int, actions: int, model: str, oracle_proposal: str = "auto", adapt: bool = False
) -> dict[str, int]:
    """Bytes of the dominant arrays of a closed loop, by what holds them."""
    pixels = resolution * resolution
    parts = {
        "interpreter and libraries": BASELINE,
        "rasteriser": raster_bytes(resolution),
        "distance map": 4 * pixels * 8,
    }
    linear = model in ("linear", "dvf-affine") or (model == "oracle" and oracle_proposal in ("auto", "linear"))
    if linear:
        parts["push-frame operators"] = actions * pixels * PUSH_FRAME_BYTES
    if model == "linear" or (model == "oracle" and oracle_proposal in ("auto", "linear")):
        parts["compiled scorer"] = actions * pixels * SCORER_BYTES
    if adapt:
        parts["back-projections for online adaptation"] = actions * pixels * ADAPT_BYTES
    if model == "object-centric":
        parts["push-rectangle membership"] = actions * pixels * (4 * 8 + 1)
    if model in ("dvf-original", "dvf-affine"):
        parts["networks and their batches"] = int(1.5 * GB)
    return parts


def collection_memory(resolution: int, chunk: int, workers: int) -> dict[str, int]:
    """Bytes of a data collection: each worker's interpreter and rasteriser, and two
    chunks of (before, after) float32 images in flight per worker."""
    n = resolution
    return {
        "interpreter and libraries": BASELINE * (1 + workers),
        "workers' rasterisers": workers * raster_bytes(n),
        "chunks in flight": 2 * workers * chunk * 2 * n * n * 4,
    }


def least_squares_memory(pairs: int, resolution: int, method: str) -> dict[str, int]:
    """Bytes of one least-squares fit of ``pairs`` push-frame pairs at ``resolution``."""
    p = resolution * resolution
    parts = {"interpreter and libraries": BASELINE, "pairs (X, Y)": 2 * pairs * p * 8}
    if method == "ols":
        parts["solution and workspace"] = 3 * p * p * 8
    elif method == "nnls":
        parts["matrix"] = 2 * p * p * 8
    else:  # the projected-gradient families hold Q, B, A, Z, G and a projection
        parts["Gram matrices and iterates"] = 7 * p * p * 8
    return parts


def available_memory() -> int:
    """Bytes of memory the system can give this process now (``MemAvailable``)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:  # pragma: no cover - not Linux
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def check_memory(parts: dict[str, int], what: str, hint: str, available: int | None = None) -> None:
    """Raise ValueError with the estimate when ``parts`` do not fit in the memory
    ``available`` (default: what the system has now), keeping a tenth in reserve."""
    available = available_memory() if available is None else available
    need = sum(parts.values())
    if need > 0.9 * available:
        biggest = sorted(parts.items(), key=lambda kv: -kv[1])[:3]
        detail = ", ".join(f"{name} {value / GB:.1f} GB" for name, value in biggest)
        raise ValueError(
            f"{what} needs about {need / GB:.1f} GB of memory ({detail}) but {available / GB:.1f} GB "
            f"is available; {hint}"
        )


def peak_memory_mb() -> float | None:
    """This process's peak resident memory (MB) since it started its program: Linux's
    VmHWM, which an exec resets (``getrusage``'s maxrss also counts what the parent held
    when it forked this process). None where /proc does not say."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None
