"""``pile-drake robot-sim`` (the simulated robot, in its own process) and ``pile-drake run
--hardware lcm`` (the closed loop against a robot and a camera over LCM)."""

from __future__ import annotations

import math

from .checks import Interrupted, check_outputs, reject, write_result_json


def make_lcm(url: str | None):
    """A ``DrakeLcm`` on ``url`` (default: ``$LCM_DEFAULT_URL`` or LCM's own default),
    or a one-line error naming ``--lcm-url``."""
    from pydrake.lcm import DrakeLcm

    if url is None:
        return DrakeLcm()
    from ..hardware.lcm_url import check_lcm_url

    check_lcm_url(url)
    try:
        return DrakeLcm(url)
    except RuntimeError as err:
        raise ValueError(f"--lcm-url {url!r}: {' '.join(str(err).split())}") from None


def cmd_robot_sim(args) -> int:
    """The simulated robot: the iiwa behind its driver's messages, the pile, the camera."""
    from pydrake.systems.analysis import Simulator

    from ..hardware.config import RobotSimRates
    from ..hardware.robot_sim import build_robot_sim, robot_sim_scenario, run_robot_sim
    from ..scenario import load_scenario
    from ..util import interrupts
    from .scenario_flags import scenario_with_flags

    if args.realtime < 0 or not math.isfinite(args.realtime):
        raise ValueError(
            f"--realtime must be 0 (lock-step with the controller) or a positive rate, got {args.realtime}"
        )
    if args.duration is not None and not args.duration > 0:
        raise ValueError(f"--duration must be positive seconds, got {args.duration}")
    if args.scenario:
        scenario = load_scenario(args.scenario)
        if not scenario.uses_arm:
            raise ValueError(
                f"--scenario {args.scenario!r}: the simulated robot needs an arm scenario (pusher: !Iiwa {{}})"
            )
        scenario = scenario_with_flags(scenario, {"seed": args.seed, "carrots": args.carrots})
    else:
        scenario = robot_sim_scenario(
            args.seed if args.seed is not None else 0, args.carrots if args.carrots is not None else 100
        )
    rates = RobotSimRates(camera_period=args.camera_period)
    rates.validate()
    lcm = make_lcm(args.lcm_url)
    robot = build_robot_sim(scenario, lcm, rates=rates)
    simulator = Simulator(robot.diagram)
    if args.realtime > 0:
        simulator.set_target_realtime_rate(args.realtime)
    end = args.duration if args.duration is not None else math.inf
    print(
        f"pile-drake robot-sim: {scenario.pile.count} carrots (seed {scenario.seed}), iiwa on "
        f"{lcm.get_lcm_url()}; status at 200 Hz, camera every {rates.camera_period} s, "
        + (f"real time x{args.realtime:g}" if args.realtime > 0 else "as fast as the controller answers"),
        flush=True,
    )
    with interrupts.keep_finished(
        lambda: Interrupted(f"the simulated robot stopped at t = {simulator.get_context().get_time():.2f} s")
    ):
        run_robot_sim(robot, simulator, lcm, end, lock_step=args.realtime == 0)
    return 0


def stream_line(result: dict) -> str:
    """One line on the command stream and the rates of a hardware result."""
    s, rates, lat = result["command_stream"], result["rates_hz"], result["latency_image_to_push_s"]
    line = (
        f"status {rates['status']:.0f} Hz, {100 * (s['fraction_answered'] or 0):.1f}% answered; largest step "
        f"{s['largest_step_rad']:.4f} rad ({100 * (s['largest_step_fraction_of_bound'] or 0):.0f}% of the bound), "
        f"longest command gap {1000 * s['longest_command_gap_s']:.1f} ms; images {rates['images']:.2f} Hz"
    )
    if lat["count"]:
        line += f"; image to push {1000 * lat['median']:.0f} ms median, {1000 * lat['max']:.0f} ms max"
    return line


def cmd_run_hardware(args, scenario) -> int:
    """The closed loop against a robot and a camera over LCM."""
    from ..hardware.config import HardwareSafety
    from ..hardware.controller import build_hardware_controller
    from ..loops.hardware_loop import HardwareLoop
    from ..loops.results import summary_line
    from ..util.faults import HardwareFault
    from ..util.files import read_json
    from ..vision.calibration import BoardCalibration

    reject(
        args,
        ("meshcat", "record", "interactive", "images", "camera", "keep_open"),
        "with --hardware lcm (the camera is the real one; watch the robot)",
    )
    reject(args, ("plant",), "with --hardware lcm (the pile is the real one, not simulated)")
    if not args.calibration:
        raise ValueError("--hardware lcm needs --calibration (pile-drake calibrate --out)")
    check_outputs(args, files=("json", "plot"))
    calibration = BoardCalibration.from_dict(read_json(args.calibration, "--calibration"))
    safety = HardwareSafety(
        status_timeout=args.status_timeout, command_timeout=args.command_timeout, image_timeout=args.image_timeout
    )
    safety.validate()
    from ..scenario_parts import make_target

    make_target(scenario)
    controller = build_hardware_controller(scenario, calibration, safety=safety)
    lcm = make_lcm(args.lcm_url)
    url = lcm.get_lcm_url()
    # on a network the command stream gets a process of its own; memq:// lives in this one
    loop = HardwareLoop(controller, lcm) if url.startswith("memq://") else HardwareLoop(controller, url=url)
    try:
        result = loop.run(progress=not args.no_progress)
    except HardwareFault as fault:
        if args.json and getattr(fault, "result", None):
            write_result_json(args.json, fault.result)
            fault.args = (
                f"{fault}; wrote the {len(fault.result['steps'])} pushes finished, marked partial, to {args.json}",
            )
        raise
    if args.json:
        write_result_json(args.json, result)
    if args.plot and result["steps"]:
        from ..visualization.figures import save_descent_plot

        save_descent_plot([result], args.plot)
    print(summary_line(result))
    print(stream_line(result))
    if result.get("partial"):
        raise Interrupted(
            f"after {len(result['steps'])} of {scenario.pushes} pushes; the arm was told to hold"
            + (f"; wrote them, marked partial, to {args.json}" if args.json else "")
        )
    return 0
