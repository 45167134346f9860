"""LockStep: ``pile-drake robot-sim --realtime 0`` runs as fast as its controller answers."""

from __future__ import annotations

import math
import time

from pydrake.manipulation import kIiwaArmNumJoints, kIiwaLcmStatusPeriod

from .config import LcmChannels
from .message_decoding import MessageRejected, decode_command, decode_status


class LockStep:
    """``--realtime 0``: the simulated robot runs as fast as the controller answers. Once a
    controller answers a status of the last 0.1 s (it is in step), the robot waits after
    each status until that status has been answered, so it never runs ahead of
    its controller, not even while the controller decides and plans. UDP may drop a
    message either way: after ``resend`` s without an answer the robot sends its last
    status again (the controller answers every status it gets), and after ``timeout`` s it
    goes on regardless. A real robot does not wait: this is what makes fast tests exact."""

    def __init__(self, lcm, channels: LcmChannels, timeout: float = 1.0, resend: float = 0.02, republish=None):
        self.lcm = lcm
        self.channels = channels
        self.timeout = timeout
        self.resend = resend
        # Publishes the robot's status now (the status publisher's forced publish): a resend
        # of its newest state with the time it has, where the copy that came back through
        # the bus may be an older status (or none: a camera frame filled the socket's buffer).
        self.republish = republish
        self.answered = None  # robot time (s) of the newest command
        self.engaged = False
        self.last_status = None  # our own newest status, as it went out
        self.last_status_time = -math.inf  # its robot time (s)
        lcm.Subscribe(channels.command, self._on_command)
        lcm.Subscribe(channels.status, self._on_status)

    def _on_command(self, data: bytes) -> None:
        try:  # a malformed command (the command gate rejects it too) answers nothing
            self.answered = max(self.answered or 0.0, decode_command(data, kIiwaArmNumJoints).utime * 1e-6)
        except MessageRejected:
            pass

    def _on_status(self, data: bytes) -> None:
        # Our own statuses come back through the bus, late or not at all under load: only a
        # newer one replaces the one kept, so that a late copy is never what is resent.
        try:
            t = decode_status(data, kIiwaArmNumJoints).utime * 1e-6
        except MessageRejected:
            return
        if t >= self.last_status_time:
            self.last_status, self.last_status_time = data, t

    def wait_for_answer(self, t: float) -> None:
        """Return once the status before the one of time ``t`` has been answered (or at once
        while no controller is in step)."""
        self.lcm.HandleSubscriptions(0)
        if not self.engaged:
            # in step once it answers a status of the last 0.1 s; answers to older ones (it
            # was still starting) leave the robot running freely
            if self.answered is None or self.answered < t - 0.1:
                return
            self.engaged = True
        start = time.monotonic()
        sent = start
        # The newest status out by robot time t is the one of the last multiple of the period
        # at or before it; its answer carries its time, give or take the microsecond lost to
        # utime's truncation: half a period of slack.
        newest = math.floor(t / kIiwaLcmStatusPeriod + 1e-9) * kIiwaLcmStatusPeriod
        while self.answered < newest - 0.5 * kIiwaLcmStatusPeriod:
            now = time.monotonic()
            if now - start > self.timeout:
                return
            if now - sent > self.resend and self.republish is not None:
                self.republish()
                sent = now
            elif now - sent > self.resend and self.last_status is not None:
                # Without a publisher of our own: the newest status that came back through the
                # bus, which under load may be older than the one waited on (the controller
                # passes over a status it has seen before).
                self.lcm.Publish(self.channels.status, self.last_status)
                sent = now
            self.lcm.HandleSubscriptions(1)
