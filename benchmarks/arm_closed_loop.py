"""The arm experiment: the iiwa executes the pushes, a rendered camera closes the loop,
and the models trained on raster images only are run without retraining.

    python benchmarks/arm_closed_loop.py [--models linear,object-centric] [--seeds 0-4] [--pushes 30]
                                         [--oblique] [--workers 2] [--json out.json]

Per model and seed: final V_true / initial, the largest commanded-vs-actual pusher
distance while the bar is in contact range, the largest joint speed and position as a
fraction of their limits, unreachable pushes, the camera's mean absolute per-pixel
difference from the raster image (averaged over the pushes) and the wall time per push.
Aims (issue 6): tracking <= 5 mm with no limit violated over 30 pushes; camera difference
<= 0.05; final/initial V_true <= 30% on at least 4 of 5 seeds with the shipped linear
model.
"""

import argparse
import json
from concurrent.futures import ProcessPoolExecutor

from pile_drake.arm.config import oblique_camera
from pile_drake.cli import parse_seeds
from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.scenario import ClosedLoopScenario, RenderedCamera, arm_scenario


def run_one(job):
    model, seed, pushes, oblique = job
    import torch

    torch.set_num_threads(1)
    scenario = arm_scenario(ClosedLoopScenario(model=model, seed=seed, pushes=pushes))
    if oblique:
        scenario = scenario.replace(camera=RenderedCamera.of(oblique_camera()))
    return run_closed_loop(scenario, progress=False).result


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--models", default="linear")
    parser.add_argument("--seeds", default="0-4")
    parser.add_argument("--pushes", type=int, default=30)
    parser.add_argument("--oblique", action="store_true", help="the oblique camera instead of the top-down one")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json")
    args = parser.parse_args()
    jobs = [(m, s, args.pushes, args.oblique) for m in args.models.split(",") for s in parse_seeds(args.seeds)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run_one, jobs))
    print(
        f"arm + rendered camera ({'oblique' if args.oblique else 'top-down'}), 100 carrots, square target, "
        f"{args.pushes} pushes"
    )
    print(
        f"{'model':>15} {'seed':>4} {'ratio':>6} {'track (mm)':>10} {'speed/lim':>9} {'pos/lim':>7} "
        f"{'unreach':>7} {'cam diff':>8} {'s/push':>6}"
    )
    by_model = {}
    for r in results:
        v0, v1 = r["initial"]["V_true"], r["final"]["V_true"]
        a = r["arm_tracking"]
        by_model.setdefault(r["model"], []).append(v1 / v0)
        print(
            f"{r['model']:>15} {r['seed']:>4} {v1 / v0:>6.3f} {1000 * a['max_contact_tracking_error_m']:>10.2f} "
            f"{a['max_joint_speed_over_limit']:>9.2f} {a['max_joint_position_over_limit']:>7.2f} "
            f"{a['unreachable_pushes']:>7d} {r['camera_vs_raster_mean_abs']:>8.4f} {r['wall_seconds_per_push']:>6.1f}"
        )
    for model, ratios in by_model.items():
        print(f"{model}: {sum(x <= 0.3 for x in ratios)}/{len(ratios)} seeds end at <= 30% of their initial V_true")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
