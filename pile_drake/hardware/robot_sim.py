"""The simulated robot: what ``pile-drake robot-sim`` runs in its own process.

It plays the hardware behind LCM, and nothing else: the simulated station
(:func:`pile_drake.hardware.station.build_sim_station`: the iiwa behind Drake's
simulated driver, the pile pushed by the tool's actual pose) with the LCM bridges a real
iiwa driver and camera speak: ``IIWA_COMMAND`` in through ``IiwaCommandReceiver``, the
driver's status out through ``IiwaStatusSender`` at 200 Hz, an RGB camera whose images go
out as ``lcmt_image_array`` (zlib) and, for evaluation only, the carrots' true poses as
``lcmt_scope``. The board carries the four calibration markers, so the controller
calibrates this camera from its own image as it would a real one.

The camera renders in a diagram and a thread of its own
(:class:`~pile_drake.hardware.camera_renderer.CameraRenderer`), so that a frame never
stalls the status stream; :meth:`RobotSim.advance_to` hands it each frame when due.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.manipulation import (
    IiwaCommandReceiver,
    IiwaControlMode,
    IiwaStatusSender,
    kIiwaArmNumJoints,
    kIiwaLcmStatusPeriod,
)
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmScopeSystem, _Serializer_
from pydrake.systems.primitives import ZeroOrderHold

from ..arm.config import RenderedCameraSpec
from ..pile.params import PileParams
from ..scenario import ClosedLoopScenario, RenderedCamera, arm_scenario
from ..systems import PilePlant
from .camera_renderer import CameraRenderer, add_image_publisher
from .command_stream import raise_thread_priority
from .config import LcmChannels, RobotSimRates
from .lock_step import LockStep
from .message_decoding import decode_command
from .message_gate import LcmMessageGate, add_gated_subscriber
from .station import IIWA_STATUS_PORTS, SimStation, build_sim_station


def robot_sim_camera() -> RenderedCameraSpec:
    """The simulated robot's camera: 640 x 480, oblique from above the board's far edge
    (about 60 degrees down, looking back at the robot), the board and all four markers in
    view with the arm at home; the far edge at the top of the image."""
    return RenderedCameraSpec(eye=[0.0, 0.45, 0.85], fov_y=0.8, width=640, height=480)


def robot_sim_scenario(seed: int = 0, carrots: int = 100) -> ClosedLoopScenario:
    """The arm scenario the simulated robot plays: ``seed`` and ``carrots`` of the pile,
    its camera :func:`robot_sim_camera`."""
    base = ClosedLoopScenario(seed=seed, pile=PileParams(count=carrots))
    return arm_scenario(base).replace(camera=RenderedCamera.of(robot_sim_camera()))


@dataclass
class RobotSim:
    """The simulated robot's diagram and handles to its parts. ``camera`` renders the
    images off the status path (None when they are rendered inside ``diagram``:
    ``build_robot_sim(..., camera_in_diagram=True)``)."""

    diagram: Diagram
    plant: object  # the arm's MultibodyPlant
    pile: PilePlant
    driver: object
    command_gate: LcmMessageGate
    scenario: ClosedLoopScenario
    q_home: object
    X_WB: object
    station: SimStation
    camera: CameraRenderer | None

    def advance_to(self, simulator, t: float) -> None:
        """Advance ``simulator`` (of :attr:`diagram`) to robot time ``t``, stopping at each
        camera frame due on the way to hand the camera its snapshot (rendered by the
        camera thread once started, else here, before this returns)."""
        camera = self.camera
        if camera is not None:
            camera.skip_to(simulator.get_context().get_time())
            while camera.next_frame_time <= t:
                if simulator.get_context().get_time() < camera.next_frame_time:
                    simulator.AdvanceTo(camera.next_frame_time)
                camera.capture(simulator.get_context())
        if simulator.get_context().get_time() < t:
            simulator.AdvanceTo(t)


def build_robot_sim(
    scenario: ClosedLoopScenario,
    lcm,
    channels: LcmChannels = LcmChannels(),
    rates: RobotSimRates = RobotSimRates(),
    directives=None,
    camera_in_diagram: bool = False,
    pump_lcm: bool = True,
) -> RobotSim:
    """The simulated robot of ``scenario`` (its pile, arm cycle and rendered ``camera``),
    talking over ``lcm`` (a ``DrakeLcm``) on ``channels``. The arm starts at the push
    planner's home posture; until a command arrives, the driver holds it there.

    The station, then one step per bridge: the command input, the status output, the true
    poses. The camera is a :class:`CameraRenderer` beside the diagram; with
    ``camera_in_diagram`` it renders inside the diagram instead, in the status
    simulator's step, as it once did (for comparison: ``benchmarks/robot_sim_rate.py``).
    With ``pump_lcm=False`` the diagram never handles ``lcm`` itself (no
    ``LcmInterfaceSystem``): another thread does, as the controller's command stream does
    for a robot that shares its ``memq://`` DrakeLcm in a test."""
    channels.validate()
    rates.validate()
    station = build_sim_station(scenario, directives, camera=camera_in_diagram)
    builder = DiagramBuilder()
    bus = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm)) if pump_lcm else lcm
    station_system = builder.AddNamedSystem("station", station.diagram)
    command_gate = _add_command_input(builder, channels, bus, station_system)
    _add_status_output(builder, channels, bus, station_system)
    LcmScopeSystem.AddToBuilder(
        builder, lcm, station_system.GetOutputPort("pile.carrot_poses"), channels.truth, rates.truth_period
    )
    camera = _add_camera_output(builder, station, station_system, lcm, bus, channels.camera, rates, directives)
    diagram = builder.Build()
    diagram.set_name("robot_sim")
    return RobotSim(
        diagram,
        station.plant,
        station.pile,
        station.driver,
        command_gate,
        scenario,
        station.q_home,
        station.X_WB,
        station,
        camera,
    )


def _add_command_input(builder, channels: LcmChannels, bus, station) -> LcmMessageGate:
    """``IIWA_COMMAND`` through its gate into Drake's ``IiwaCommandReceiver``, whose commanded
    position goes to ``iiwa.position`` (the measured one until a command has passed)."""
    _, gate = add_gated_subscriber(
        builder,
        "command",
        channels.command,
        lcmt_iiwa_command,
        bus,
        decode=lambda d: decode_command(d, kIiwaArmNumJoints),
    )
    # A driver applies the newest command once per cycle, on its own clock. Sampled half a
    # period after each status, every command answering it has arrived, and the driver's
    # discrete derivative of the commanded position sees one new command per period, never
    # none and then two (a velocity spike) when commands arrive unevenly.
    cycle = builder.AddNamedSystem(
        "command_cycle",
        ZeroOrderHold(
            kIiwaLcmStatusPeriod,
            _Serializer_[lcmt_iiwa_command]().CreateDefaultValue(),
            offset_sec=kIiwaLcmStatusPeriod / 2,
        ),
    )
    receiver = builder.AddNamedSystem(
        "iiwa_command_receiver", IiwaCommandReceiver(kIiwaArmNumJoints, IiwaControlMode.kPositionOnly)
    )
    builder.Connect(gate.GetOutputPort("message"), cycle.get_input_port())
    builder.Connect(cycle.get_output_port(), receiver.get_message_input_port())
    builder.Connect(station.GetOutputPort("iiwa.position_measured"), receiver.get_position_measured_input_port())
    builder.Connect(receiver.get_commanded_position_output_port(), station.GetInputPort("iiwa.position"))
    return gate


def _add_status_output(builder, channels: LcmChannels, bus, station) -> None:
    """The station's status outputs as ``IIWA_STATUS``, at the real driver's 200 Hz."""
    status = builder.AddNamedSystem("iiwa_status_sender", IiwaStatusSender(kIiwaArmNumJoints))
    for port in IIWA_STATUS_PORTS:
        builder.Connect(station.GetOutputPort(f"iiwa.{port}"), status.GetInputPort(port))
    publisher = builder.AddNamedSystem(
        "status_publisher",
        LcmPublisherSystem.Make(
            channels.status, lcmt_iiwa_status, bus, publish_period=kIiwaLcmStatusPeriod, use_cpp_serializer=True
        ),
    )
    builder.Connect(status.get_output_port(), publisher.get_input_port())


def _add_camera_output(
    builder, station: SimStation, station_system, lcm, bus, channel: str, rates: RobotSimRates, directives
) -> CameraRenderer | None:
    """``PILE_CAMERA`` every ``rates.camera_period``: from the station's ``camera.rgb_image``
    when the station renders it (``camera_in_diagram``; returns None), else from a
    :class:`CameraRenderer` of its own (returned)."""
    if station_system.HasOutputPort("camera.rgb_image"):
        add_image_publisher(
            builder, station_system.GetOutputPort("camera.rgb_image"), channel, bus, rates.camera_period
        )
        return None
    return CameraRenderer(station, lcm, channel, rates.camera_period, directives)


def run_robot_sim(
    robot: RobotSim, simulator, lcm, end: float, lock_step: bool, channels: LcmChannels = LcmChannels()
) -> None:
    """Initialise ``simulator`` (of ``robot``, at the real-time rate it is set to) and run
    it to robot time ``end``; with ``lock_step``, as fast as the controller answers
    (:class:`LockStep`). The camera thread renders beside it: started first (its diagram
    is built in it, and the real-time clock starts after that), stopped on the way out,
    however the run ends (``end``, Ctrl-C, an error)."""
    step = None
    if lock_step:
        publisher = robot.diagram.GetSubsystemByName("status_publisher")

        def republish():
            publisher.ForcedPublish(publisher.GetMyContextFromRoot(simulator.get_context()))

        step = LockStep(lcm, channels, republish=republish)
    T = kIiwaLcmStatusPeriod
    try:
        if robot.camera is not None:
            robot.camera.restart()
            robot.camera.start()  # at normal priority: it renders when the statuses leave it time
        # the statuses as steady as a driver's: the scheduler's preference where allowed (in
        # real time only: lock-step runs flat out), and the interpreter's lock back from the
        # camera thread's Python within half a millisecond
        if not lock_step:
            raise_thread_priority()
        sys.setswitchinterval(0.0005)
        simulator.Initialize()
        # in slices, so that Ctrl-C (raised between slices by the handler) is seen promptly
        while simulator.get_context().get_time() < end:
            t = simulator.get_context().get_time()
            if step is None:
                robot.advance_to(simulator, min(end, t + 0.1))
            else:
                # a quarter period past each status: one status out per step, and its answer
                # in before the driver next applies commands, half a period after it
                robot.advance_to(simulator, min(end, (round((t - T / 4) / T) + 1) * T + T / 4))
                step.wait_for_answer(simulator.get_context().get_time())
        if robot.camera is not None:
            robot.camera.flush()
    finally:
        if robot.camera is not None:
            robot.camera.stop()
