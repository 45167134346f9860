"""Record the command stream as the arm sees it, from a third process.

    python -m pile_drake.hardware.stream_recorder --lcm-url URL --out stream.json

Listens to ``IIWA_STATUS`` and ``IIWA_COMMAND`` and keeps a
:class:`~pile_drake.hardware.command_log.CommandLog` of them in wall-clock time of their
arrival here: the largest step between consecutive commands (rad, and as a fraction of
the iiwa's per-cycle bound), the longest gaps between commands and between statuses, the
fraction of statuses answered. On SIGTERM or SIGINT it writes the figures as JSON and
exits. The benchmark (``benchmarks/lcm_loop.py``) runs it beside the robot and the
controller, so the figures do not rest on the controller's word about itself.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lcm-url", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--velocity-fraction", type=float, default=0.95)
    args = parser.parse_args(argv)

    from drake import lcmt_iiwa_command, lcmt_iiwa_status
    from pydrake.lcm import DrakeLcm
    from pydrake.manipulation import kIiwaLcmStatusPeriod

    from ..arm.scene import make_arm_control_plant
    from .command_log import CommandLog
    from .config import LcmChannels
    from .joint_limits import JointLimits

    plant, _ = make_arm_control_plant()
    limits = JointLimits(
        plant.GetPositionLowerLimits(),
        plant.GetPositionUpperLimits(),
        plant.GetVelocityUpperLimits(),
        velocity_fraction=args.velocity_fraction,
        period=kIiwaLcmStatusPeriod,
    )
    # steps and gaps only between answers to consecutive statuses: a message this listener
    # missed (its socket also takes the camera's images) must not look like a jump
    log = CommandLog(limits.step_bound, period_us=round(kIiwaLcmStatusPeriod * 1e6))
    channels = LcmChannels()
    lcm = DrakeLcm(args.lcm_url)

    # statuses count from the first command to the last: before and after, no controller runs
    trailing = [0]

    def on_status(data):
        if log.commands == 0:
            return
        try:
            log.status(time.monotonic(), int(lcmt_iiwa_status.decode(data).utime))
            trailing[0] += 1
        except (ValueError, IndexError, RuntimeError):
            pass

    def on_command(data):
        try:
            msg = lcmt_iiwa_command.decode(data)
            log.command(time.monotonic(), int(msg.utime), np.asarray(msg.joint_position, dtype=float))
            trailing[0] = 0
        except (ValueError, IndexError, RuntimeError):
            pass

    lcm.Subscribe(channels.status, on_status)
    lcm.Subscribe(channels.command, on_command)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    from .command_stream import raise_thread_priority

    # the instrument must not add its own delays to the gaps it measures
    print(f"recording ({raise_thread_priority()})", flush=True)
    while not stop:
        lcm.HandleSubscriptions(10)
    summary = log.summary(kIiwaLcmStatusPeriod)
    statuses = max(log.statuses - trailing[0], 1)
    summary["statuses"], summary["fraction_answered"] = statuses, min(log.answered / statuses, 1.0)
    with open(args.out, "w") as f:
        json.dump(summary, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
