"""Run the controller against hardware over LCM: the robot's clock, the watchdogs, the
hold on a stop, and the per-push record.

The loop handles LCM messages, advances the controller's diagram
(:func:`~pile_drake.hardware.controller.build_hardware_controller`) to the time of the
newest robot status and publishes the command that answers it, as the iiwa driver
expects a command per status. The watchdogs judge wall-clock arrivals: of every valid
status (the loop decodes those itself, for the clock and the hold), and of every image
the diagram's camera gate passes. No status for ``status_timeout`` or no image for
``image_timeout`` is a stop. A stop (watchdog, refused
command, no reachable push) or Ctrl-C tells the arm to hold where it is measured to be,
for ``hold_time``, and then the loop ends: :class:`HardwareFault` for a stop, the partial
result for Ctrl-C.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from drake import lcmt_iiwa_command
from pydrake.manipulation import kIiwaArmNumJoints
from pydrake.systems.analysis import Simulator

from ..hardware.config import HardwareSafety, LcmChannels
from ..hardware.controller import HardwareController
from ..hardware.message_decoding import MessageRejected, RejectionLog, decode_status, truth_from_bytes
from ..hardware.push_sequencer import DONE, EXECUTING, PHASES, STUCK, PushStatus
from ..util import interrupts
from ..util.faults import HardwareFault
from .results import finite_or_none, run_result, step_record


@dataclass
class _Arrivals:
    """What the loop saw arrive, in wall-clock seconds (``time.monotonic``)."""

    status_wall: float = float("nan")
    status_utime: int | None = None
    status_position: np.ndarray | None = None
    statuses: int = 0
    max_status_gap: float = 0.0
    truth: np.ndarray | None = None


class HardwareLoop:
    """One run of ``controller`` over ``lcm`` (the ``DrakeLcm`` the controller was built
    on). :meth:`start`, then :meth:`poll` until :attr:`done`, or :meth:`run` for both."""

    def __init__(
        self,
        controller: HardwareController,
        lcm,
        channels: LcmChannels = LcmChannels(),
        safety: HardwareSafety = HardwareSafety(),
        clock=time.monotonic,
    ):
        self.c = controller
        self.lcm = lcm
        self.channels = channels
        self.safety = safety
        self.clock = clock
        self.seen = _Arrivals()
        self.rejections = RejectionLog()  # of the messages the loop decodes itself: status, truth
        lcm.Subscribe(channels.status, self._on_status)
        lcm.Subscribe(channels.truth, self._on_truth)
        self.simulator = Simulator(controller.diagram)
        self.context = self.simulator.get_mutable_context()
        self._sub = lambda system: system.GetMyContextFromRoot(self.context)
        self.decisions: list[dict] = []
        self.latencies: list[float] = []
        self.started_wall = float("nan")
        self._created = clock()
        self._startup_utime = None
        self._pushes_started = 0
        self._decisions_seen = 0
        self.final: dict | None = None
        self._image_seen_wall: dict[int, float] = {}  # camera-gate count -> when the diagram first had it
        self.narrate = False  # one line on stderr per push started (run without a progress bar)

    # -- what arrives ------------------------------------------------------------------
    def _on_status(self, data: bytes) -> None:
        try:
            msg = decode_status(data, kIiwaArmNumJoints)
        except MessageRejected as err:
            self.rejections.reject("status", err)
            return
        now = self.clock()
        if self.seen.statuses and self.started:
            self.seen.max_status_gap = max(self.seen.max_status_gap, now - self.seen.status_wall)
        self.seen.status_wall = now
        self.seen.status_utime = int(msg.utime)
        self.seen.status_position = np.asarray(msg.joint_position_measured, dtype=float)
        self.seen.statuses += 1

    def _on_truth(self, data: bytes) -> None:
        try:
            self.seen.truth = truth_from_bytes(data)
        except MessageRejected as err:
            self.rejections.reject("truth", err)

    # -- running -----------------------------------------------------------------------
    def start(self) -> None:
        """Wait (``startup_timeout``) for the first valid status; HardwareFault if none comes."""
        while not self.started:
            self.poll(10)

    @property
    def started(self) -> bool:
        return np.isfinite(self.started_wall)

    def _begin(self) -> None:
        # the diagram's clock is the robot's from its first status on
        self.context.SetTime(self.seen.status_utime * 1e-6)
        self.simulator.Initialize()
        self.started_wall = self.clock()
        self._last_answered = None

    @property
    def done(self) -> bool:
        return self.started and self.c.sequencer.phase(self._sub(self.c.sequencer)) == DONE and self.final is not None

    def poll(self, timeout_ms: int = 5) -> None:
        """Handle what arrived (waiting up to ``timeout_ms``), advance to the newest status
        and answer it; HardwareFault on a stop."""
        # everything queued, so the diagram goes to the newest status (never a stale one)
        handled, drained = self.lcm.HandleSubscriptions(timeout_ms), 0
        while handled and drained < 10_000:
            handled, drained = self.lcm.HandleSubscriptions(0), drained + 1
        utime = self.seen.status_utime
        if not self.started:
            if utime is None:
                if self.clock() - self._created > self.safety.startup_timeout:
                    raise HardwareFault(
                        f"no valid iiwa status on {self.channels.status} within {self.safety.startup_timeout} s: is "
                        f"the robot's driver running, on the same LCM URL?"
                    )
                return
            # Start on a status that is current: a socket holds what queued while the diagram
            # was built, and a robot may be racing ahead. Hold it where it is measured until
            # two looks at the newest status are less than 50 ms of robot time apart.
            previous, self._startup_utime = self._startup_utime, utime
            self._send_hold()
            if previous is None or not 0 < utime - previous <= 50_000:
                return
            self._begin()
        # the watchdogs judge what has arrived by now, before the work that may take a while
        self._check()
        if self.seen.statuses != self._last_answered:
            # every status gets its answer, a repeated one too (the driver expects one each)
            self._last_answered = self.seen.statuses
            self.simulator.AdvanceTo(max(utime * 1e-6, self.context.get_time()))
            self._publish()
            self._record()
            self._check_stops()

    def _publish(self) -> None:
        publisher = self.c.command_publisher
        publisher.ForcedPublish(self._sub(publisher))
        gate = self.c.image_gate
        passed = gate.passed(self._sub(gate))
        if passed >= 1 and passed not in self._image_seen_wall:
            self._image_seen_wall[passed] = self.clock()
        seq = self.c.sequencer
        status = PushStatus(seq.status(self._sub(seq)))
        if int(status.started) > self._pushes_started and int(status.phase) == EXECUTING:
            # the first command of a new push: latency from the arrival of the image it used
            self._pushes_started = int(status.started)
            if self.narrate:
                print(
                    f"push {self._pushes_started} started at robot time {self.context.get_time():.2f} s",
                    file=sys.stderr,
                    flush=True,
                )
            used = int(status.image_used)
            if used in self._image_seen_wall:
                self.latencies.append(self.clock() - self._image_seen_wall[used])

    def _check(self) -> None:
        now = self.clock()
        quiet = now - self.seen.status_wall
        if quiet > self.safety.status_timeout:
            raise HardwareFault(
                f"no iiwa status on {self.channels.status} for {quiet:.3f} s (limit {self.safety.status_timeout} s)"
            )
        last_image = max(self._image_seen_wall.values(), default=self.started_wall)
        if now - last_image > self.safety.image_timeout:
            gate, context = self.c.image_gate, self._sub(self.c.image_gate)
            rejected = gate.rejected(context)
            why = f"; {rejected} rejected, the last being {gate.last_rejection(context)}" if rejected else ""
            raise HardwareFault(
                f"no valid camera image on {self.channels.camera} for {now - last_image:.2f} s "
                f"(limit {self.safety.image_timeout} s){why}"
            )

    def _check_stops(self) -> None:
        guard = self.c.safety
        if guard.GetOutputPort("stopped").Eval(self._sub(guard))[0] > 0:
            raise HardwareFault(f"a joint command was refused: {guard.reason(self._sub(guard))}")
        if self.c.sequencer.phase(self._sub(self.c.sequencer)) == STUCK:
            raise HardwareFault("the arm can reach none of the pushes in the action grid")

    def _metrics(self) -> dict:
        image = self.c.diagram.GetOutputPort("image").Eval(self.context)
        out = {"V": finite_or_none(self.c.lyapunov.value(image)), "V_true": None, "coverage": None}
        if self.seen.truth is not None:
            out["V_true"] = finite_or_none(self.c.lyapunov.true_value(self.seen.truth))
            out["coverage"] = float(self.c.lyapunov.coverage(self.seen.truth))
        return out

    def _record(self) -> None:
        ctrl = self.c.controller
        cctx = self._sub(ctrl)
        count = ctrl.decisions(cctx)
        if count > self._decisions_seen:
            self._decisions_seen = count
            self.decisions.append(
                {
                    "metrics": self._metrics(),
                    "action": ctrl.GetOutputPort("action").Eval(cctx).copy(),
                    "predicted": float(ctrl.GetOutputPort("predicted_lyapunov_value").Eval(cctx)[0]),
                    "seconds": float(ctrl.GetOutputPort("control_seconds").Eval(cctx)[0]),
                }
            )
        if self.final is None and self.c.sequencer.phase(self._sub(self.c.sequencer)) == DONE:
            self.final = self._metrics()

    def hold(self) -> None:
        """Tell the arm to hold where it was last measured, for ``hold_time`` (at the
        driver's rate); sent directly, so it goes out whatever state the diagram is in."""
        end = self.clock() + self.safety.hold_time
        while self._send_hold() and self.clock() < end:
            time.sleep(0.005)

    def _send_hold(self) -> bool:
        """One command to hold at the last measured position, answering the newest status."""
        q = self.seen.status_position
        if q is None:
            return False
        msg = lcmt_iiwa_command()
        msg.num_joints, msg.joint_position, msg.num_torques, msg.joint_torque = kIiwaArmNumJoints, list(q), 0, []
        msg.utime = int(self.seen.status_utime or 0)
        self.lcm.Publish(self.channels.command, msg.encode())
        return True

    # -- the result --------------------------------------------------------------------
    def phase_name(self) -> str:
        return PHASES[self.c.sequencer.phase(self._sub(self.c.sequencer))]

    def result(self) -> dict:
        """The run's JSON-ready figures, as :func:`~pile_drake.loops.results.run_result`
        writes them, plus what only hardware has: rates, latencies, tracking."""
        d = self.decisions
        pushes = int(PushStatus(self.c.sequencer.status(self._sub(self.c.sequencer))).done)
        steps = []
        for k in range(pushes):
            after = d[k + 1]["metrics"] if k + 1 < len(d) else self.final
            if after is None:
                break
            steps.append(step_record(k, d[k]["action"], after, d[k]["predicted"], d[k]["seconds"]))
        initial = d[0]["metrics"] if d else self._metrics()
        truth = self.seen.truth
        off_board = None if truth is None else int(np.sum(~self.c.scenario.pile.board.contains(truth[:, :2])))
        wall = self.clock() - self.started_wall
        seq = PushStatus(self.c.sequencer.status(self._sub(self.c.sequencer)))
        robot_seconds = self.context.get_time() - float(seq.t_first) if np.isfinite(seq.t_first) else 0.0
        lat = np.asarray(self.latencies)
        gate, gate_context = self.c.image_gate, self._sub(self.c.image_gate)
        return {
            **run_result(
                self.c.scenario,
                getattr(self.c.model, "name", self.c.scenario.model),
                self.c.actions,
                initial,
                steps,
                off_board,
                wall,
            ),
            "hardware": "lcm",
            "wall_seconds_per_push": wall / max(len(steps), 1),
            "robot_seconds_per_push": robot_seconds / max(len(steps), 1),
            "arm_tracking": {
                "max_contact_tracking_error_m": float(seq.max_tracking_error),
                "contact_samples": int(seq.tracking_samples),
                "unreachable_pushes": int(seq.unreachable),
            },
            "rates_hz": {
                "status": self.seen.statuses / wall if wall > 0 else None,
                "images": gate.passed(gate_context) / wall if wall > 0 else None,
            },
            "max_status_gap_s": self.seen.max_status_gap,
            "rejected_messages": {"status": self.rejections.count("status"), "images": gate.rejected(gate_context)},
            "latency_image_to_push_s": {
                "median": float(np.median(lat)) if len(lat) else None,
                "max": float(np.max(lat)) if len(lat) else None,
                "count": int(len(lat)),
            },
        }

    def run(self, progress: bool = True) -> dict:
        """:meth:`start`, then poll until done; holds and re-raises on a stop (the
        HardwareFault's ``result`` then holds the pushes finished, ``partial: True`` and
        ``stopped``: the reason), holds and returns the partial result (``partial: True``)
        on Ctrl-C."""
        from tqdm import tqdm

        self.narrate = not progress
        try:
            try:
                # a stop is a stop even after a signal (unless=): it gives its reason and exits 3
                with interrupts.keep_finished(unless=HardwareFault) as stop:
                    self.start()
                    with tqdm(
                        total=self.c.scenario.pushes, desc="pushes over LCM", unit="push", disable=not progress
                    ) as bar:
                        while not self.done:
                            self.poll()
                            # a push is measured once the next decision (or the final image) has its image
                            measured = len(self.decisions) - (self.final is None)
                            if measured > bar.n:
                                bar.update(measured - bar.n)
            finally:
                self.hold()  # however the loop ended, before anything else
        except HardwareFault as fault:
            if self.started:  # what was finished before the stop, for the caller to keep
                fault.result = {**self.result(), "partial": True, "stopped": str(fault)}
            raise
        if stop.interrupted:
            return {**self.result(), "partial": True}
        return self.result()
