"""Closed loop in one page: a bar pushes 100 carrots into the square target.

    python examples/closed_loop.py [--model oracle|identity] [--pushes 10] [--meshcat]

Builds the diagram (pile plant <- scripted pusher <- Lyapunov-greedy controller <- raster
camera), simulates it push by push and prints V and V_true after each push.
"""

import argparse

from pydrake.systems.analysis import Simulator

from pile_drake.diagrams import build_closed_loop
from pile_drake.scenario import ClosedLoopScenario


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="oracle")
    parser.add_argument("--pushes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--meshcat", action="store_true", help="show the scene in Meshcat")
    args = parser.parse_args()

    scenario = ClosedLoopScenario(model=args.model, seed=args.seed, pushes=args.pushes)
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    loop = build_closed_loop(scenario, meshcat=meshcat)
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    period = scenario.push_cycle.period

    for k in range(scenario.pushes + 1):
        simulator.AdvanceTo(k * period)
        image = loop.diagram.GetOutputPort("image").Eval(context)
        poses = loop.diagram.GetOutputPort("carrot_poses").Eval(context)
        m = loop.lyapunov.metrics(image, poses)
        print(f"after push {k:2d}: V = {m['V']:.4f} m, V_true = {m['V_true']:.4f} m, coverage = {m['coverage']:.2f}")


if __name__ == "__main__":
    main()
