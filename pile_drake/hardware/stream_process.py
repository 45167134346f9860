"""The command stream in a process of its own, for a robot on a real LCM network (udpm://).

A thread shares the Python interpreter's lock with the controller, and some compiled
calls the controller makes while it decides and plans keep that lock for tens of
milliseconds (measured: a trajectory check held it 25-100 ms on a quiet machine, the
command thread waiting throughout). A process has an interpreter of its own. So against a
real robot the :class:`~pile_drake.hardware.command_stream.CommandStream` runs in a child
process: it opens its own ``DrakeLcm`` on the URL and handles only the status and command
channels; the controller's process keeps the camera and truth channels
(:class:`LcmInbox`).

:class:`StreamProcess` offers the controller the stream's interface: the newest status's
time, the hold position, :meth:`~StreamProcess.play` (a
:class:`~pile_drake.hardware.command_stream.SampledTrajectory`, which crosses the process
boundary as an array), the finished count, the fault, :meth:`~StreamProcess.stop`. The
child publishes its state into shared memory after every command, and reports its full
figures when it ends. If the child dies, that is a stop like any other.
"""

from __future__ import annotations

import multiprocessing as mp
import threading
import time
from dataclasses import dataclass

import numpy as np

from .command_log import CommandLog
from .command_stream import POLL, NewestMessages, SampledTrajectory
from .config import HardwareSafety, LcmChannels
from .joint_limits import JointLimits
from .message_decoding import RejectionLog

# The shared state's layout (floats): flags and counters, then the hold and measured positions.
_STARTED, _ENDED, _PLAYING, _FAULT, _ROBOT_TIME, _ANSWERED, _FINISHED, _TRACK, _SAMPLES, _QUIET = range(10)
_HOLD = 10
_FAULT_BYTES = 2048


@dataclass(frozen=True)
class LayerRecipe:
    """What the child needs to build the same safety layer: the joint limits and the tool's
    workspace (the board's pose ``X_WB`` as a 4x4 matrix, the bar's width, the box)."""

    limits: JointLimits
    X_WB: np.ndarray
    bar_width: float
    lower: tuple
    upper: tuple

    @classmethod
    def of(cls, layer) -> LayerRecipe:
        w = layer.workspace
        return cls(layer.limits, w.X_WB.GetAsMatrix4(), w.bar_width, tuple(w.lower), tuple(w.upper))

    def build(self):
        from pydrake.math import RigidTransform

        from ..arm.scene import PUSHER_FRAME, make_arm_control_plant
        from .safety_layer import SafetyLayer, ToolWorkspace

        plant, _ = make_arm_control_plant()
        workspace = ToolWorkspace(
            plant, plant.GetFrameByName(PUSHER_FRAME), RigidTransform(self.X_WB), self.bar_width, self.lower, self.upper
        )
        return SafetyLayer(self.limits, workspace)


def _child(conn, state, fault, url: str, recipe: LayerRecipe, safety: HardwareSafety, channels: LcmChannels) -> None:
    """The child process: the stream, and a loop relaying the parent's requests to it."""
    import sys

    from pydrake.lcm import DrakeLcm

    from .command_stream import CommandStream

    sys.setswitchinterval(0.0005)  # the relay thread hands the interpreter back at once
    layer = recipe.build()
    workspace = layer.workspace
    stream = CommandStream(
        DrakeLcm(url),
        layer,
        safety,
        channels,
        tool_point=workspace.tool_point,
        inbox=False,
        wait_ms=1,  # this interpreter is the stream's: wait on the socket, answer on arrival
    )
    n = layer.limits.num_joints
    import gc

    gc.collect()
    gc.freeze()  # what was built lives for the whole run: no full collection pauses the stream
    stream.start()
    conn.send(("ready", None))
    while True:
        if conn.poll(0.001):
            request, payload = conn.recv()
            try:
                if request == "play":
                    samples, period, contact = payload
                    stream.play(SampledTrajectory(samples, period), contact)
                elif request == "stop":
                    stream.stop(payload)
                conn.send(("ok", None))
            except (ValueError, RuntimeError) as err:
                conn.send(("error", f"{type(err).__name__}: {err}"))
        with state.get_lock():
            s = state.get_obj()
            s[_STARTED] = stream.started
            s[_PLAYING] = stream.playing
            s[_ROBOT_TIME] = stream.robot_time
            s[_ANSWERED] = -1 if stream.answered_utime is None else stream.answered_utime
            s[_FINISHED] = stream.finished
            s[_TRACK], s[_SAMPLES], s[_QUIET] = stream.max_tracking_error, stream.tracking_samples, stream.quiet_at_stop
            q1 = stream._q1
            if q1 is not None:
                s[_HOLD : _HOLD + n] = q1
            if stream.fault and not s[_FAULT]:
                fault.value = stream.fault.encode()[: _FAULT_BYTES - 1]
                s[_FAULT] = 1
            if stream.ended.is_set():
                s[_ENDED] = 1
        if stream.ended.is_set():
            conn.send(("report", {"summary": stream.summary(), "rejections": stream.rejections.as_dict()}))
            return


class LcmInbox(NewestMessages):
    """:class:`~pile_drake.hardware.command_stream.NewestMessages` on a DrakeLcm of its own
    on ``url``, handled by a thread of the controller's process (camera and truth come a
    few times a second; nothing waits on them)."""

    def __init__(self, url: str, channels: LcmChannels, image_limit: int | None, rejections: RejectionLog, clock):
        from pydrake.lcm import DrakeLcm

        self.lcm = DrakeLcm(url)
        super().__init__(self.lcm, channels, image_limit, rejections, clock)
        self._quit = threading.Event()
        self._thread = threading.Thread(target=self._run, name="lcm-inbox", daemon=True)

    def _run(self) -> None:
        while not self._quit.is_set():
            while self.lcm.HandleSubscriptions(0) > 0:
                pass
            time.sleep(POLL)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._quit.set()
        if self._thread.is_alive():
            self._thread.join(2.0)


class StreamProcess:
    """The :class:`~pile_drake.hardware.command_stream.CommandStream` of ``layer`` and
    ``safety`` in a child process on LCM ``url``, with the camera and truth channels kept
    here; the same interface the controller's loop uses."""

    def __init__(
        self,
        url: str,
        layer,
        safety: HardwareSafety = HardwareSafety(),
        channels: LcmChannels = LcmChannels(),
        image_limit: int | None = None,
        clock=time.monotonic,
    ):
        self.url = url
        self.layer = layer
        self.period = layer.period
        self.safety = safety
        self.channels = channels
        self.clock = clock
        self.rejections = RejectionLog()
        self._inbox = LcmInbox(url, channels, image_limit, self.rejections, clock)
        context = mp.get_context("spawn")  # a fresh interpreter: nothing of this one's threads
        self._state = context.Array("d", _HOLD + layer.limits.num_joints)
        self._fault = context.Array("c", _FAULT_BYTES)
        self._conn, child_conn = context.Pipe()
        self._process = context.Process(
            target=_child,
            args=(child_conn, self._state, self._fault, url, LayerRecipe.of(layer), safety, channels),
            name="iiwa-command-stream",
            daemon=True,
        )
        self._report = None
        self._lock = threading.Lock()
        self.ended = _Ended(self)
        self.priority = "child process"

    # -- what the loop reads -------------------------------------------------------------
    def _get(self, index: int) -> float:
        return self._state[index]

    @property
    def camera(self):
        return self._inbox.camera

    @property
    def truth(self):
        return self._inbox.truth

    @property
    def started(self) -> bool:
        return bool(self._get(_STARTED))

    @property
    def robot_time(self) -> float:
        return self._get(_ROBOT_TIME)

    @property
    def answered_utime(self) -> int | None:
        u = self._get(_ANSWERED)
        return None if u < 0 else int(u)

    @property
    def finished(self) -> int:
        return int(self._get(_FINISHED))

    @property
    def playing(self) -> bool:
        return bool(self._get(_PLAYING))

    @property
    def fault(self) -> str | None:
        if self._get(_FAULT):
            return self._fault.value.decode(errors="replace")
        if self._process.exitcode is not None and not self._get(_ENDED):
            return f"the command stream's process died (exit code {self._process.exitcode})"
        return None

    @property
    def max_tracking_error(self) -> float:
        return self._get(_TRACK)

    @property
    def tracking_samples(self) -> int:
        return int(self._get(_SAMPLES))

    @property
    def quiet_at_stop(self) -> float:
        return self._get(_QUIET)

    def hold_position(self) -> np.ndarray | None:
        if self.playing:
            raise RuntimeError("the stream is playing a trajectory; it holds nowhere yet")
        if not self.started:
            return None
        with self._state.get_lock():
            return np.array(self._state[_HOLD:], dtype=float)

    # -- what the loop asks ----------------------------------------------------------------
    def start(self) -> None:
        self._process.start()
        if not self._conn.poll(60.0):
            raise RuntimeError("the command stream's process did not start within 60 s")
        self._receive()
        self._inbox.start()

    def wait_started(self, timeout: float) -> bool:
        end = self.clock() + timeout
        while not self.started and self.clock() < end and self.fault is None:
            time.sleep(0.001)
        return self.started

    def _request(self, request: str, payload) -> None:
        with self._lock:
            if self._process.exitcode is not None:
                raise RuntimeError("the command stream's process has ended")
            self._conn.send((request, payload))
            while True:
                kind, value = self._receive()
                if kind in ("ok", "error"):
                    break
        if kind == "error":
            error, _, message = value.partition(": ")
            raise (ValueError if error == "ValueError" else RuntimeError)(message)

    def _receive(self):
        kind, value = self._conn.recv()
        if kind == "report":
            self._report = value
            self.rejections.add(value["rejections"])  # the child's (status) beside this process's
        return kind, value

    def play(self, plan: SampledTrajectory, contact=None) -> None:
        finished = self.finished
        self._request("play", (plan.samples, plan.period, contact))
        end = self.clock() + 1.0  # the child shows it playing on its next state update
        while not self.playing and self.finished == finished and self.clock() < end:
            time.sleep(0.0005)

    def stop(self, reason: str | None = None) -> None:
        try:
            self._request("stop", reason)
        except (RuntimeError, BrokenPipeError, EOFError, OSError):
            pass  # it ended already

    def join(self, timeout: float | None = None) -> None:
        end = None if timeout is None else time.monotonic() + timeout
        while self._report is None and (end is None or time.monotonic() < end):
            if self._conn.poll(0.01):
                try:
                    self._receive()
                except (EOFError, OSError):
                    break
            elif self._process.exitcode is not None:
                break
        self._process.join(None if end is None else max(0.0, end - time.monotonic()))
        if self._process.is_alive():
            self._process.kill()
        self._inbox.stop()

    def summary(self) -> dict:
        """The child's figures once it has ended (an empty log's before)."""
        if self._report is None:
            return {**CommandLog(self.layer.limits.step_bound).summary(self.period), "priority": self.priority}
        return {**self._report["summary"], "priority": f"child process, {self._report['summary']['priority']}"}


class _Ended:
    """``stream.ended.is_set()`` for the process."""

    def __init__(self, stream: StreamProcess):
        self._stream = stream

    def is_set(self) -> bool:
        s = self._stream
        return bool(s._get(_ENDED)) or s._process.exitcode is not None
