"""DVF control steps in float32 against bfloat16 autocast, side by side in one process.

    python benchmarks/dvf_precision.py [--repeats 2] [--threads 2]

For each DVF model: the median time of one control step over the 3,240-action grid in
each precision, their ratio, the largest difference of the predicted V, and whether both
choose the same push. bfloat16 is the default (``auto``) where the CPU has native BF16.
"""

import argparse
import statistics
import time

import numpy as np
import torch
from timing import control_step_inputs

from pile_drake.foresight.dvf import load_dvf_model
from pile_drake.foresight.registry import shipped_model_path


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    image, grid, lyap = control_step_inputs()
    print(
        f"{'model':>13} {'float32 (s)':>11} {'bfloat16 (s)':>12} {'speed-up':>8} {'max |dV| (m)':>12} {'same push':>9}"
    )
    for kind in ("dvf-original", "dvf-affine"):
        scores, times = {}, {}
        for precision in ("float32", "bfloat16"):
            import os

            os.environ["PILE_DRAKE_DVF_PRECISION"] = precision
            model = load_dvf_model(kind, shipped_model_path(kind))
            model.lyapunov_values(image, grid, lyap)  # warm-up: push-frame operators, allocator
            ts = []
            for _ in range(args.repeats):
                t = time.perf_counter()
                scores[precision] = model.lyapunov_values(image, grid, lyap)
                ts.append(time.perf_counter() - t)
            times[precision] = statistics.median(ts)
        d = np.abs(scores["float32"] - scores["bfloat16"]).max()
        same = np.argmin(scores["float32"]) == np.argmin(scores["bfloat16"])
        print(
            f"{kind:>13} {times['float32']:>11.2f} {times['bfloat16']:>12.2f} "
            f"{times['float32'] / times['bfloat16']:>7.2f}x {d:>12.2e} {str(bool(same)):>9}"
        )


if __name__ == "__main__":
    main()
