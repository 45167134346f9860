"""The simulated robot's camera, rendered off the status path.

A software (VTK) render and its zlib compression take 25-100+ ms a frame. Inside the
Simulator step that publishes ``IIWA_STATUS`` at 200 Hz, each frame stalled the status
stream by that long; a real iiwa driver's 200 Hz is steady. So the camera is a small
diagram of its own (its own SceneGraph holding the same geometry: the arm plant, the pile
with its markers; the ``RgbdSensor``; ``ImageToLcmImageArrayT``; an ``LcmPublisherSystem``
publishing every camera period) run by its own Simulator, in a thread of its own.

When a frame is due (every ``camera_period`` of robot time), the status loop copies what
the camera sees, the arm plant's positions and the pile's state (a
:class:`CameraSnapshot`), into a slot (:meth:`CameraRenderer.capture`). The thread sets
the snapshot into its context at just before the publish time, re-initialises its
Simulator (so that no update due at the previous frame's time runs) and advances to the
publish time: the render, the compression and the publish all happen inside
``Simulator.AdvanceTo``, which releases the GIL, and no update of the copied state
happens before the publish, so the image shows exactly the snapshot, timed (header
``utime``) at its robot time. A snapshot not yet rendered when the next one comes is
dropped (counted), as a camera driver drops frames it cannot keep up with.

Rendering needs its OpenGL (EGL) context in the thread that made it, so the camera
diagram is built in the thread that renders it: the camera thread's own, or, while no
thread is started (in-process tests), the caller's, where :meth:`CameraRenderer.capture`
renders synchronously.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
from drake import lcmt_image_array
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmPublisherSystem
from pydrake.systems.sensors import ImageToLcmImageArrayT, PixelType

from ..arm.camera import add_camera_sensor
from ..arm.station import add_arm_plant
from ..diagram_steps import add_scene_graph
from .station import SimStation, add_board_pile

# How long before its publish time a snapshot is set into the camera's context: less
# than any update period of the camera diagram (the arm plant's step, the pile's), so
# that no update falls between the snapshot and the publish.
_LEAD = 1e-6


@dataclass(frozen=True)
class CameraSnapshot:
    """What the camera sees at robot time ``time`` (s): the arm plant's positions and the
    pile's discrete state."""

    time: float
    positions: np.ndarray
    pile_state: np.ndarray


def add_image_publisher(builder, image_port, channel: str, lcm, period: float):
    """``image_port``'s colour image (RGBA8), compressed, as ``lcmt_image_array`` on
    ``channel`` every ``period`` s (header ``utime``: the publish time)."""
    to_lcm = builder.AddNamedSystem("camera_to_lcm", ImageToLcmImageArrayT(do_compress=True))
    color = to_lcm.DeclareImageInputPort[PixelType.kRgba8U]("color")
    builder.Connect(image_port, color)
    publisher = builder.AddNamedSystem(
        "camera_publisher",
        LcmPublisherSystem.Make(channel, lcmt_image_array, lcm, publish_period=period, use_cpp_serializer=True),
    )
    builder.Connect(to_lcm.image_array_t_msg_output_port(), publisher.get_input_port())
    return publisher


@dataclass
class CameraDiagram:
    """The camera's own diagram, its Simulator and the parts a snapshot is set into."""

    simulator: Simulator
    plant: object
    pile: object
    sensor: object

    def render(self, snapshot: CameraSnapshot) -> None:
        """Publish the image of ``snapshot`` (its time on the publisher's period)."""
        context = self.simulator.get_mutable_context()
        context.SetTime(snapshot.time - _LEAD)
        self.plant.SetPositions(self.plant.GetMyMutableContextFromRoot(context), snapshot.positions)
        self.pile.set_pile_state(self.pile.GetMyMutableContextFromRoot(context), snapshot.pile_state)
        # Forget the events due at the previous frame's time (the plant's and the pile's
        # updates would change the state just set): the next event now is the publish.
        self.simulator.Initialize()
        self.simulator.AdvanceTo(snapshot.time)  # render, compress, publish: in C++, GIL released


def build_camera_diagram(station: SimStation, directives, lcm, channel: str, period: float) -> CameraDiagram:
    """The camera of ``station`` in a diagram of its own: the same geometry (the arm plant,
    only its geometry used; the pile with its markers), the sensor and the publisher."""
    scenario = station.scenario
    builder = DiagramBuilder()
    scene_graph = add_scene_graph(builder, station.camera)
    plant, scene = add_arm_plant(builder, scene_graph, scenario.pusher.arm, scenario.pile, directives)
    pile = add_board_pile(builder, scene_graph, scenario, scene.X_WB)
    sensor, _, _ = add_camera_sensor(builder, scene_graph, station.camera, scene.X_WB)
    add_image_publisher(builder, sensor.color_image_output_port(), channel, lcm, period)
    diagram = builder.Build()
    diagram.set_name("camera")
    return CameraDiagram(Simulator(diagram), plant, pile, sensor)


class CameraRenderer:
    """The camera of ``station`` (a :class:`SimStation` without one), publishing
    ``lcmt_image_array`` on ``channel`` of ``lcm`` every ``period`` s of robot time.

    :meth:`capture` takes the frame due at :attr:`next_frame_time` from the status
    simulator's context; after :meth:`start` the camera thread renders and publishes it,
    before it (or after :meth:`stop`) the caller's thread does, then and there.
    :attr:`rendered` and :attr:`dropped` count the frames."""

    def __init__(self, station: SimStation, lcm, channel: str, period: float, directives=None):
        self.station = station
        self.period = float(period)
        self._make = lambda: build_camera_diagram(station, directives, lcm, channel, self.period)
        self._frame = 0  # the index of the next frame: due at _frame * period
        self._here = None  # the camera diagram of synchronous renders
        self._thread = None
        self._cond = threading.Condition()
        self._pending: CameraSnapshot | None = None
        self._busy = False
        self._stopping = False
        self._error: BaseException | None = None
        self.rendered = 0
        self.dropped = 0

    @property
    def running(self) -> bool:
        """Whether the camera thread is running."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def next_frame_time(self) -> float:
        """The robot time (s) of the next frame."""
        return self._frame * self.period

    def skip_to(self, t: float) -> None:
        """Let the frames due before robot time ``t`` go (the robot ran past them)."""
        while self.next_frame_time < t:
            self._frame += 1

    def restart(self) -> None:
        """The next frame is the one at robot time 0 (a new run of the robot: a new Simulator)."""
        self._frame = 0

    def snapshot(self, root_context) -> CameraSnapshot:
        """What the camera sees in the status simulator's ``root_context``."""
        plant, pile = self.station.plant, self.station.pile
        return CameraSnapshot(
            root_context.get_time(),
            plant.GetPositions(plant.GetMyContextFromRoot(root_context)).copy(),
            pile.get_pile_state(pile.GetMyContextFromRoot(root_context)),
        )

    def capture(self, root_context) -> None:
        """Take the frame due now (``root_context``'s time is :attr:`next_frame_time`): hand
        it to the camera thread, or, with none running, render and publish it here."""
        t, due = root_context.get_time(), self.next_frame_time
        if t != due:
            raise ValueError(f"the camera's next frame is due at t = {due} s, not {t} s")
        snapshot = self.snapshot(root_context)
        self._frame += 1
        if self._thread is None:
            self.render(snapshot)
            return
        self._raise_error()
        with self._cond:
            if self._pending is not None:
                self.dropped += 1
            self._pending = snapshot
            self._cond.notify_all()

    def render(self, snapshot: CameraSnapshot) -> None:
        """Render and publish ``snapshot`` in the caller's thread (the camera diagram of this
        thread is built on first use)."""
        if self._here is None:
            self._here = self._make()
        self._here.render(snapshot)
        self.rendered += 1

    def start(self) -> None:
        """Start the camera thread; return once its diagram is built (raising what failed)."""
        if self._thread is not None:
            return
        ready = threading.Event()
        self._stopping = False
        self._thread = threading.Thread(target=self._run, args=(ready,), name="robot-sim camera", daemon=True)
        self._thread.start()
        ready.wait()
        if self._error is not None:
            self._thread.join()
            self._thread = None
            self._raise_error()

    def flush(self, timeout: float = 10.0) -> None:
        """Wait until every frame captured so far has been published (or dropped)."""
        with self._cond:
            self._cond.wait_for(lambda: (self._pending is None and not self._busy) or self._error, timeout)
        self._raise_error()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the camera thread: it finishes the frame it is rendering, drops the one
        waiting (counted) and ends. Raises what went wrong in it, if anything did."""
        thread = self._thread
        if thread is None:
            return
        with self._cond:
            self._stopping = True
            if self._pending is not None:
                self.dropped += 1
                self._pending = None
            self._cond.notify_all()
        thread.join(timeout)
        self._thread = None
        self._raise_error()

    def _run(self, ready: threading.Event) -> None:
        try:
            camera = self._make()
        except BaseException as err:  # noqa: BLE001 - handed to the caller of start()
            self._error = err
            return
        finally:
            ready.set()
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending is not None or self._stopping)
                if self._stopping:
                    return
                snapshot, self._pending, self._busy = self._pending, None, True
            try:
                camera.render(snapshot)
            except BaseException as err:  # noqa: BLE001 - raised in the status loop's thread
                with self._cond:
                    self._error, self._busy = err, False
                    self._cond.notify_all()
                return
            with self._cond:
                self._busy = False
                self.rendered += 1
                self._cond.notify_all()

    def _raise_error(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            raise RuntimeError(f"the simulated camera failed: {err}") from err
