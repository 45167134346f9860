"""DVF control steps against their GEMM floor, side by side in one process.

    python benchmarks/dvf_floor.py [--repeats 2] [--threads 2] [--precision auto] [--profile] [--json F]

One control step of each DVF model scores the 3,240-action grid at 32 x 32
(``lyapunov_values``: DVF-Original encodes the image once and decodes every action;
DVF-Affine warps the image into every action's push frame and runs the whole network on
each). Its floor: every layer the step ran, as the implicit GEMM it is (recorded by
forward hooks during the warm-up step, so batching and the last partial batch are as
scored):

- ``Conv2d``: M = batch x output pixels, N = output channels, K = input channels x kernel;
- ``ConvTranspose2d``: M = batch x input pixels, N = output channels x kernel, K = input
  channels (the scatter of its columns is left out);
- ``Linear``: M = batch, N = outputs, K = inputs;

each shape timed as a bare ``torch.matmul`` in the scoring dtype on the scoring device (a
shape of more than ``TILE_ROWS`` rows is timed on that many and scaled: a taller GEMM runs
no faster per row). Step and floor are timed in turn, ``--repeats`` times. Prints per
model the step's median, the floor, their ratio (step / floor, the median of the pairs'),
the GFLOP/s each achieves, the machine's peak (a square GEMM, timed with each pair) and the
step's ratio to all its FLOPs at that peak (/peak) and at the rate of its dominant layer
shape (/dominant), then each layer shape's multiply-adds and floor; ``--profile``
adds the step's top operators under torch's profiler, with their share of the step.
The device is the one the loaded model scores on (where its parameters are).
"""

import argparse
import json
import os
import statistics
import time
from collections import Counter

import torch
from timing import control_step_inputs, machine, median_seconds
from torch import nn

from pile_drake.foresight.dvf import load_dvf_model
from pile_drake.foresight.registry import shipped_model_path

TILE_ROWS = 16384  # rows of a timed GEMM: taller ones are scaled from this many
PEAK_SIZE = 2048  # the square GEMM that gives the machine's peak


def gemm_shape(module: nn.Module, x: torch.Tensor, y: torch.Tensor) -> tuple[str, int, int, int]:
    """(layer kind, M, N, K) of one call of a conv, transposed conv or linear layer as a GEMM."""
    if isinstance(module, nn.Conv2d):
        kh, kw = module.kernel_size
        return "conv", y.shape[0] * y.shape[2] * y.shape[3], y.shape[1], x.shape[1] * kh * kw // module.groups
    if isinstance(module, nn.ConvTranspose2d):
        kh, kw = module.kernel_size
        return "deconv", x.shape[0] * x.shape[2] * x.shape[3], y.shape[1] * kh * kw, x.shape[1] // module.groups
    return "linear", x.numel() // x.shape[-1], y.shape[-1], x.shape[-1]


def recorded_gemms(nets, step) -> Counter:
    """Run ``step()`` with every GEMM layer of ``nets`` hooked: Counter of (kind, M, N, K)."""
    shapes = Counter()

    def hook(module, inputs, output):
        shapes[gemm_shape(module, inputs[0], output)] += 1

    handles = [
        m.register_forward_hook(hook)
        for net in nets
        for m in net.modules()
        if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d, nn.Linear))
    ]
    try:
        step()
    finally:
        for h in handles:
            h.remove()
    return shapes


def synchronized(fn, dev: torch.device):
    """``fn`` followed by a wait for the device (a CUDA call returns before it is done)."""
    if dev.type != "cuda":
        return fn
    return lambda: (fn(), torch.cuda.synchronize(dev))


def matmul_seconds(m: int, n: int, k: int, dtype: torch.dtype, dev: torch.device, repeats: int) -> float:
    """Median time of one (m, k) @ (k, n) product, scaled from ``TILE_ROWS`` rows if taller."""
    rows = min(m, TILE_ROWS)
    a = torch.randn(rows, k, device=dev).to(dtype)
    b = torch.randn(k, n, device=dev).to(dtype)
    with torch.inference_mode():
        fn = synchronized(lambda: torch.matmul(a, b), dev)
        fn()  # warm-up: the BLAS's buffers and threads
        return median_seconds(fn, repeats) * m / rows


def layer_shapes(shapes: Counter) -> dict:
    """The recorded GEMMs by layer shape: {(kind, N, K): [(M, calls), ...]}."""
    by_layer = {}
    for (kind, m, n, k), calls in shapes.items():
        by_layer.setdefault((kind, n, k), []).append((m, calls))
    return dict(sorted(by_layer.items()))


def floor_seconds(layers: dict, dtype, dev) -> dict:
    """Each layer shape's GEMM floor (s) over one step: {(kind, N, K): seconds}."""
    return {
        (kind, n, k): sum(calls * matmul_seconds(m, n, k, dtype, dev, 3) for m, calls in uses)
        for (kind, n, k), uses in layers.items()
    }


def peak_gflops(dtype, dev, repeats: int) -> float:
    """The machine's GEMM peak: GFLOP/s of a ``PEAK_SIZE`` square product."""
    s = matmul_seconds(PEAK_SIZE, PEAK_SIZE, PEAK_SIZE, dtype, dev, repeats)
    return 2 * PEAK_SIZE**3 / s / 1e9


def top_operators(step, count: int = 6) -> list[dict]:
    """The step's ``count`` costliest torch operators (self time, summed over threads) and
    their share of the profiled step's wall time (which the profiler lengthens)."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU]) as prof:
        started = time.perf_counter()
        step()
        seconds = time.perf_counter() - started
    events = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)[:count]
    return [
        {
            "op": e.key,
            "calls": e.count,
            "self_s": e.self_cpu_time_total / 1e6,
            "share": e.self_cpu_time_total / 1e6 / seconds,
        }
        for e in events
    ]


def model_nets(model) -> list[nn.Module]:
    return model.nets if hasattr(model, "nets") else [model.net]


def measure(kind: str, image, grid, lyap, repeats: int, profile: bool) -> dict:
    """One model's control step and its GEMM floor, timed in turn ``repeats`` times (so a
    change of load on a shared machine falls on both); the ratio is the median of the
    pairs' ratios."""
    model = load_dvf_model(kind, shipped_model_path(kind))
    nets = model_nets(model)
    dev = next(nets[0].parameters()).device

    def step():
        return model.lyapunov_values(image, grid, lyap)

    layers = layer_shapes(recorded_gemms(nets, step))  # also the warm-up: push-frame operators, allocator
    macs = {shape: sum(calls * m for m, calls in uses) * shape[1] * shape[2] for shape, uses in layers.items()}
    dominant = max(macs, key=macs.get)
    flops = 2 * sum(macs.values())
    steps, floors, dominant_floors, peaks = [], [], [], []
    for _ in range(repeats):
        steps.append(median_seconds(synchronized(step, dev), 1))
        per_layer = floor_seconds(layers, model.dtype, dev)
        floors.append(per_layer)
        dominant_floors.append(flops / (2 * macs[dominant] / per_layer[dominant]))
        peaks.append(peak_gflops(model.dtype, dev, 3))
    seconds = statistics.median(steps)
    floor = statistics.median(sum(f.values()) for f in floors)
    row = {
        "model": kind,
        "device": str(dev),
        "dtype": str(model.dtype).replace("torch.", ""),
        "actions": len(grid),
        "gflop_per_step": flops / 1e9,
        "step_s": seconds,
        "floor_s": floor,
        "ratio": statistics.median(s / sum(f.values()) for s, f in zip(steps, floors)),
        "step_gflops": flops / seconds / 1e9,
        "floor_gflops": flops / floor / 1e9,
        "dominant_layer": "{} N={} K={}".format(*dominant),
        "dominant_floor_s": statistics.median(dominant_floors),
        "dominant_ratio": statistics.median(s / d for s, d in zip(steps, dominant_floors)),
        "peak_gflops": statistics.median(peaks),
        "peak_ratio": statistics.median(s * p * 1e9 / flops for s, p in zip(steps, peaks)),
        "layers": [
            {
                "layer": kind_,
                "N": n,
                "K": k,
                "gmac": macs[(kind_, n, k)] / 1e9,
                "floor_s": statistics.median(f[(kind_, n, k)] for f in floors),
            }
            for kind_, n, k in layers
        ],
    }
    if profile:
        row["top_operators"] = top_operators(step)
    return row


def print_row(row: dict) -> None:
    print(
        f"{row['model']:>13} {row['device']:>6} {row['dtype']:>8} {row['gflop_per_step']:>8.0f} "
        f"{row['step_s']:>8.2f} {row['floor_s']:>8.2f} {row['ratio']:>6.2f}x {row['step_gflops']:>10.1f} "
        f"{row['floor_gflops']:>11.1f} {row['peak_gflops']:>6.0f} {row['peak_ratio']:>6.2f}x "
        f"{row['dominant_ratio']:>6.2f}x ({row['dominant_layer']})"
    )
    for layer in row["layers"]:
        print(
            f"{'':>15} {layer['layer']:>6} N={layer['N']:<5} K={layer['K']:<5} {layer['gmac']:>7.2f} GMAC "
            f"floor {layer['floor_s']:.3f} s ({2 * layer['gmac'] / layer['floor_s']:.0f} GFLOP/s)"
        )
    for op in row.get("top_operators", []):
        print(f"{'':>15} {op['op']:<32} {op['calls']:>6} calls {op['self_s']:>7.2f} s {100 * op['share']:>5.1f}%")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument(
        "--precision", choices=("auto", "float32", "bfloat16"), help="default: $PILE_DRAKE_DVF_PRECISION"
    )
    parser.add_argument("--profile", action="store_true", help="the step's top operators under torch's profiler")
    parser.add_argument("--json")
    args = parser.parse_args()
    if args.precision:
        os.environ["PILE_DRAKE_DVF_PRECISION"] = args.precision
    torch.set_num_threads(args.threads)
    image, grid, lyap = control_step_inputs()
    out = {**machine(), "torch_threads": torch.get_num_threads(), "rows": []}
    print(f"{out['cpu']}, {out['cores']} cores, flags {' '.join(out['flags'])}; torch threads {out['torch_threads']}")
    print(
        f"{'model':>13} {'device':>6} {'dtype':>8} {'GFLOP':>8} {'step (s)':>8} {'floor (s)':>8} {'ratio':>7} "
        f"{'step GFLOP/s':>10} {'floor GFLOP/s':>11} {'peak':>6} {'/peak':>7} {'/dominant':>7}"
    )
    for kind in ("dvf-original", "dvf-affine"):
        row = measure(kind, image, grid, lyap, args.repeats, args.profile)
        out["rows"].append(row)
        print_row(row)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
