"""Run the controller against hardware over LCM: the push cycle in the main thread, the
command stream beside it, the stop and the per-push record.

The :class:`~pile_drake.hardware.command_stream.CommandStream` answers every robot status
from its own thread. This loop, in the main thread, does what may take a while: settle,
wait for a camera image that arrived after the arm settled, decide on it, plan the push
from where the stream holds the arm, check the whole trajectory against the safety layer
and hand it over; then wait for the stream to finish it, and again. A push the arm cannot
reach, or whose trajectory fails the safety layer, is logged, left out of the grid and
decided again on the same image.

A stop (any of the stream's: watchdog, refused command, hostile status; no valid camera
image for ``image_timeout``; no reachable push) or Ctrl-C brakes the arm to rest and
holds it there for ``hold_time``, every status answered, and the loop ends:
:class:`HardwareFault` for a stop, the partial result for Ctrl-C.
"""

from __future__ import annotations

import gc
import logging
import sys
import time

import numpy as np

from ..hardware.command_stream import CommandStream, SampledTrajectory
from ..hardware.config import HardwareSafety, LcmChannels
from ..hardware.controller import HardwareController
from ..hardware.message_decoding import MessageRejected, decode_image, image_message_limit, truth_from_bytes
from ..hardware.stream_process import StreamProcess
from ..pile.actions import validate_action, without_action
from ..util import interrupts
from ..util.faults import HardwareFault
from .results import finite_or_none, run_result, step_record

log = logging.getLogger("pile_drake.hardware")

#: How often the main thread looks at the stream while it waits (s).
WAIT = 0.002
#: The interpreter's thread switch interval while the loop runs (s): the command stream
#: must get the interpreter within a fraction of a status period of asking for it.
SWITCH_INTERVAL = 0.0005


class HardwareLoop:
    """One run of ``controller``: :meth:`run`. With ``url`` (a udpm:// LCM URL), the command
    stream runs in a process of its own (:class:`~pile_drake.hardware.stream_process.StreamProcess`);
    else in a thread on ``lcm`` (a ``DrakeLcm`` nothing else handles: a test's memq://).
    ``safety`` defaults to the controller's."""

    def __init__(
        self,
        controller: HardwareController,
        lcm=None,
        channels: LcmChannels = LcmChannels(),
        safety: HardwareSafety | None = None,
        clock=time.monotonic,
        url: str | None = None,
    ):
        self.c = controller
        self.channels = channels
        self.safety = controller.safety if safety is None else safety
        self.clock = clock
        self.image_size = tuple(controller.calibration.image_size)
        limit = image_message_limit(*self.image_size)
        if url is not None:
            # a real network: the stream in a process of its own, with an interpreter of its own
            self.stream = StreamProcess(url, controller.layer, self.safety, channels, image_limit=limit, clock=clock)
        else:
            workspace = controller.layer.workspace
            self.stream = CommandStream(
                lcm,
                controller.layer,
                self.safety,
                channels,
                image_limit=limit,
                tool_point=None if workspace is None else workspace.tool_point,
                clock=clock,
            )
        self.rejections = self.stream.rejections
        self.decisions: list[dict] = []
        self.latencies: list[float] = []
        self.final: dict | None = None
        self.pushes_done = 0
        self.unreachable = 0
        self.refused_frames: list[str] = []  # why the perception refused camera frames
        self.started_wall = float("nan")
        self.first_push_robot_time = float("nan")
        self.narrate = False  # one line on stderr per push started (run without a progress bar)
        self._allowed = np.ones(len(controller.actions), dtype=bool)
        self._heading = 0.0
        self._camera_seen = 0
        self._image = None  # (rgb, arrival wall s) of the newest valid image
        self._truth_seen = 0
        self._truth = None

    # -- waiting on the stream ---------------------------------------------------------------
    def _check(self) -> None:
        """Raise the stream's stop, or the camera watchdog's; take in the newest image."""
        if self.stream.fault:
            raise HardwareFault(self.stream.fault)
        if self.stream.ended.is_set():
            raise HardwareFault("the command stream ended")
        self._take_image()
        now = self.clock()
        last = self._image[1] if self._image is not None else self.started_wall
        if now - last > self.safety.image_timeout:
            rejected = self.rejections.count("camera")
            why = f"; {rejected} rejected, the last being {self.rejections.last('camera')}" if rejected else ""
            raise HardwareFault(
                f"no valid camera image on {self.channels.camera} for {now - last:.2f} s "
                f"(limit {self.safety.image_timeout} s){why}"
            )

    def _wait(self, done) -> None:
        while not done():
            self._check()
            time.sleep(WAIT)

    def _take_image(self) -> None:
        """Decode the newest camera message if it is new; a bad one is counted by reason."""
        received = self.stream.camera
        if received is None or received.count == self._camera_seen:
            return
        self._camera_seen = received.count
        try:
            self._image = (decode_image(received.data, *self.image_size), received.wall)
        except MessageRejected as err:
            self.rejections.reject("camera", err)

    def _true_poses(self):
        received = self.stream.truth
        if received is not None and received.count != self._truth_seen:
            self._truth_seen = received.count
            try:
                self._truth = truth_from_bytes(received.data)
            except MessageRejected as err:
                self.rejections.reject("truth", err)
        return self._truth

    # -- the push cycle ------------------------------------------------------------------------
    def _start(self) -> None:
        if not self.stream.wait_started(self.safety.startup_timeout):
            if self.stream.fault:
                raise HardwareFault(self.stream.fault)
            why = self.rejections.count("status")
            raise HardwareFault(
                f"no valid iiwa status on {self.channels.status} within {self.safety.startup_timeout} s"
                + (f" ({why} rejected, the last being {self.rejections.last('status')})" if why else "")
                + ": is the robot's driver running, on the same LCM URL?"
            )
        self.started_wall = self.clock()

    def _settled_image(self):
        """Wait ``min_settle_time`` of robot time with the arm held, then for an image that
        arrived after that; returns it and its arrival time."""
        t_ready = self.stream.robot_time + self.c.scenario.push_cycle.min_settle_time
        self._wait(lambda: self.stream.robot_time >= t_ready)
        settled = self.clock()
        self._wait(lambda: self._image is not None and self._image[1] >= settled)
        return self._image

    def _metrics(self, rgb) -> dict:
        image = self.c.pile_image(rgb)
        out = {"V": finite_or_none(self.c.lyapunov.value(image)), "V_true": None, "coverage": None}
        truth = self._true_poses()
        if truth is not None:
            out["V_true"] = finite_or_none(self.c.lyapunov.true_value(truth))
            out["coverage"] = float(self.c.lyapunov.coverage(truth))
        return out, image

    def _decide_and_plan(self, image, previous):
        """The decision on ``image`` and a trajectory for it that the safety layer passes
        from where the arm is held; unreachable pushes are left out and decided again."""
        policy, planner, board = self.c.policy, self.c.planner, self.c.scenario.pile.board
        while True:
            decision = policy.decide(image, previous, allowed=self._allowed)
            previous = None  # the adaptation learns from the last push once
            action = validate_action(decision.action, board)
            q_hold = self.stream.hold_position()
            checked = {}  # trajectory -> the commands the layer passed, which are what the stream plays

            def passes(trajectory, q_hold=q_hold, checked=checked):
                samples = SampledTrajectory.of(
                    lambda tau: trajectory.value(tau).ravel(), trajectory.end_time(), self.c.layer.period
                )
                reason = self.c.layer.check_samples(samples.samples, samples.taus, q_hold)
                if reason is None:
                    checked[id(trajectory)] = samples
                return reason

            plan = planner.plan(action, q_hold, self._heading, accept=passes)
            if plan.reachable:
                return decision, action, plan, checked[id(plan.trajectory)]
            self.unreachable += 1
            log.warning("action %s not executed: %s; deciding again", np.round(action, 4).tolist(), plan.reason)
            self._allowed = without_action(self._allowed, self.c.actions, action)
            if not self._allowed.any():
                raise HardwareFault("the arm can reach none of the pushes in the action grid within the safety layer")
            self._check()

    def _push(self, plan, commands: SampledTrajectory, action, image_wall: float) -> None:
        finished = self.stream.finished
        contact = (self.c.scenario.push_cycle.approach_time, self.c.planner.lift_end(action))
        self.stream.play(commands, contact)  # exactly as the safety layer checked them
        self.latencies.append(self.clock() - image_wall)
        if not np.isfinite(self.first_push_robot_time):
            self.first_push_robot_time = self.stream.robot_time
        if self.narrate:
            print(
                f"push {self.pushes_done + 1} started at robot time {self.stream.robot_time:.2f} s",
                file=sys.stderr,
                flush=True,
            )
        self._wait(lambda: self.stream.finished > finished)
        self._heading = plan.heading

    def _perceived_image(self, tries: int = 3):
        """A settled image that the perception accepts, its arrival time, metrics and pile
        image. A frame it refuses (the camera moved with the markers covered, the mass
        jumped: :class:`~pile_drake.vision.pile_perception.PhotoPerception`) is skipped
        for the next one; ``tries`` refused in a row stop the loop with the last reason."""
        for attempt in range(tries):
            rgb, arrival = self._settled_image()
            try:
                metrics, image = self._metrics(rgb)
            except ValueError as err:
                self.refused_frames.append(str(err))
                log.warning("camera frame refused (%d of %d): %s", attempt + 1, tries, err)
                continue
            return rgb, arrival, metrics, image
        raise HardwareFault(f"the camera's last {tries} frames were refused: {self.refused_frames[-1]}")

    def _cycle(self, bar) -> None:
        previous = None
        while True:
            rgb, arrival, metrics, image = self._perceived_image()
            if self.pushes_done >= self.c.scenario.pushes:
                self.final = metrics
                return
            decision, action, plan, commands = self._decide_and_plan(image, previous)
            self.decisions.append(
                {
                    "metrics": metrics,
                    "action": action,
                    "predicted": decision.predicted_value,
                    "seconds": decision.seconds,
                }
            )
            self._push(plan, commands, action, arrival)
            previous = (image, action)
            self.pushes_done += 1
            bar.update(1)

    def run(self, progress: bool = True) -> dict:
        """Start the stream and run the pushes; on a stop the arm brakes and holds, and the
        HardwareFault is re-raised with ``result`` holding the pushes finished, ``partial:
        True`` and ``stopped``: the reason; on Ctrl-C it returns the partial result
        (``partial: True``)."""
        from tqdm import tqdm

        self.narrate = not progress
        # Everything built so far lives for the whole run: out of the collector's sight, so
        # that no full collection holds the interpreter for tens of milliseconds mid-push.
        gc.collect()
        gc.freeze()
        switch = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL)
        self.stream.start()
        try:
            try:
                # a stop is a stop even after a signal (unless=): it gives its reason and exits 3
                with interrupts.keep_finished(unless=HardwareFault) as stop:
                    self._start()
                    with tqdm(
                        total=self.c.scenario.pushes, desc="pushes over LCM", unit="push", disable=not progress
                    ) as bar:
                        self._cycle(bar)
            finally:
                self.stream.stop()  # however the loop ended: brake, hold, answer every status
                self.stream.join(self.safety.hold_time + 5.0)
                sys.setswitchinterval(switch)
                gc.unfreeze()
        except HardwareFault as fault:
            if self.started:  # what was finished before the stop, for the caller to keep
                fault.result = {**self.result(), "partial": True, "stopped": str(fault)}
            raise
        if self.stream.fault:  # the stream stopped after the last push was measured
            fault = HardwareFault(self.stream.fault)
            fault.result = {**self.result(), "partial": True, "stopped": str(fault)}
            raise fault
        if stop.interrupted:
            return {**self.result(), "partial": True}
        return self.result()

    @property
    def started(self) -> bool:
        return np.isfinite(self.started_wall)

    # -- the result ---------------------------------------------------------------------------
    def result(self) -> dict:
        """The run's JSON-ready figures, as :func:`~pile_drake.loops.results.run_result`
        writes them, plus what only hardware has: the command stream, rates, latencies,
        tracking, rejections by reason."""
        d = self.decisions
        steps = []
        for k in range(self.pushes_done):
            after = d[k + 1]["metrics"] if k + 1 < len(d) else self.final
            if after is None:
                break
            steps.append(step_record(k, d[k]["action"], after, d[k]["predicted"], d[k]["seconds"]))
        initial = d[0]["metrics"] if d else {"V": None, "V_true": None, "coverage": None}
        truth = self._truth
        off_board = None if truth is None else int(np.sum(~self.c.scenario.pile.board.contains(truth[:, :2])))
        wall = self.clock() - self.started_wall
        robot_seconds = (
            self.stream.robot_time - self.first_push_robot_time if np.isfinite(self.first_push_robot_time) else 0.0
        )
        lat = np.asarray(self.latencies)
        stream = self.stream.summary()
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
            "refused_camera_frames": list(self.refused_frames),
            "wall_seconds_per_push": wall / len(steps) if steps else None,
            "robot_seconds_per_push": robot_seconds / len(steps) if steps else None,
            "arm_tracking": {
                "max_contact_tracking_error_m": self.stream.max_tracking_error,
                "contact_samples": self.stream.tracking_samples,
                "unreachable_pushes": self.unreachable,
            },
            "command_stream": stream,
            "rates_hz": {
                "status": stream["statuses"] / wall if wall > 0 else None,
                "commands": stream["commands"] / wall if wall > 0 else None,
                "images": self._camera_seen / wall if wall > 0 else None,
            },
            "max_status_gap_s": max(stream["longest_status_gap_s"], self.stream.quiet_at_stop),
            "rejected_messages": self.rejections.as_dict(),
            "latency_image_to_push_s": {
                "median": float(np.median(lat)) if len(lat) else None,
                "max": float(np.max(lat)) if len(lat) else None,
                "count": int(len(lat)),
            },
        }
