"""DVF-Original's control step with the image's skip features convolved once for all the
actions (``dvf_nets._skip_level``) against once an action (the concatenation every level
did before), side by side in one process, alternating.

    python benchmarks/dvf_shared_skips.py [--repeats 3] [--threads 2]

Prints both medians, their ratio, and the largest difference of the predicted V over the
3,240-push grid (the two are the same convolution to rounding).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args(argv)
    import numpy as np
    import torch

    from benchmarks.timing import control_step_inputs
    from pile_drake.foresight import dvf_nets, make_model

    torch.set_num_threads(a.threads)
    image, grid, lyap = control_step_inputs()
    model = make_model("dvf-original")
    model.prepare(grid, lyap)
    shared_level = dvf_nets._skip_level

    def repeated_level(dec, up, skip):
        return dec(torch.cat([up, skip.expand(len(up), -1, -1, -1)], 1))

    times = {"shared": [], "repeated": []}
    values = {}
    model.lyapunov_values(image, grid[:256], lyap)  # warm-up
    try:
        for _ in range(a.repeats):
            for name, level in (("shared", shared_level), ("repeated", repeated_level)):
                dvf_nets._skip_level = level
                t = time.perf_counter()
                values[name] = np.asarray(model.lyapunov_values(image, grid, lyap))
                times[name].append(time.perf_counter() - t)
    finally:
        dvf_nets._skip_level = shared_level
    med = {k: statistics.median(v) for k, v in times.items()}
    diff = float(np.max(np.abs(values["shared"] - values["repeated"])))
    same = int(np.argmin(values["shared"])) == int(np.argmin(values["repeated"]))
    print(
        f"DVF-Original control step ({len(grid)} pushes, {a.threads} threads, {model.dtype}): "
        f"shared skips {med['shared']:.2f} s, repeated {med['repeated']:.2f} s, "
        f"ratio {med['shared'] / med['repeated']:.2f}; max |dV| {diff:.1e}; same push: {same}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
