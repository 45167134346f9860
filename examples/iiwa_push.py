"""The iiwa pushes the carrots and a rendered camera closes the loop, in one page.

    python examples/iiwa_push.py [--model linear] [--pushes 10] [--oblique] [--meshcat]

Builds the arm closed loop (pile plant <- iiwa station: push planner, inverse-dynamics
controller, MultibodyPlant sharing the SceneGraph <- Lyapunov-greedy controller <-
RgbToPileImage <- RgbdSensor), simulates it push by push and prints V, V_true, the
arm's worst pusher tracking error and how far the camera's image is from the raster one.
The models were trained on raster images only; nothing is retrained for the camera.
"""

import argparse

import numpy as np
from pydrake.systems.analysis import Simulator

from pile_drake.arm.config import oblique_camera
from pile_drake.diagrams import build_closed_loop
from pile_drake.scenario import ClosedLoopScenario, RenderedCamera, arm_scenario


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="linear")
    parser.add_argument("--pushes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--oblique", action="store_true", help="camera from the right of the board, 45 degrees down")
    parser.add_argument("--meshcat", action="store_true", help="show the arm, the pile and the camera image in Meshcat")
    args = parser.parse_args()

    scenario = arm_scenario(ClosedLoopScenario(model=args.model, seed=args.seed, pushes=args.pushes))
    if args.oblique:
        scenario = scenario.replace(camera=RenderedCamera.of(oblique_camera()))
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    loop = build_closed_loop(scenario, meshcat=meshcat)
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    out = loop.diagram

    for k in range(scenario.pushes + 1):
        simulator.AdvanceTo(k * scenario.push_cycle.period)
        image = out.GetOutputPort("image").Eval(context)
        m = loop.lyapunov.metrics(image, out.GetOutputPort("carrot_poses").Eval(context))
        camera_error = np.abs(image - out.GetOutputPort("raster_image").Eval(context)).mean()
        tracking, _, _, _ = out.GetOutputPort("arm_metrics").Eval(context)
        pushes, unreachable, _ = out.GetOutputPort("push_status").Eval(context)
        print(
            f"after push {k:2d}: V = {m['V']:.4f} m, V_true = {m['V_true']:.4f} m, coverage = {m['coverage']:.2f}, "
            f"tracking <= {1000 * tracking:.1f} mm, camera vs raster {camera_error:.4f}, "
            f"{int(unreachable)} of {int(pushes)} pushes unreachable"
        )


if __name__ == "__main__":
    main()
