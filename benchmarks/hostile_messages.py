"""Every hostile message kind against the command stream and the camera decoder, as a table.

    python benchmarks/hostile_messages.py [--markdown FILE]

Each status kind goes to a CommandStream over memq:// while a trajectory plays (the rig of
tests/test_command_stream.py: a fake driver answered status by status, so nothing depends
on how busy the machine is). Each image kind goes to ``decode_image`` at 640 x 480. Per
row: what happened (rejected by which reason and the run goes on, passed over, or the
stop's reason) and, over every command the fake driver received (the stop's braking and
the hold included), whether all lay inside the limits less their margin, the largest step
as a fraction of the per-cycle bound and the largest acceleration. Exits non-zero if a
command left the limits or a kind did not end as the table says it must.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_command_stream import LIMITS, Q0, Plan, Rig, moved, status_message, wait_for  # noqa: E402
from test_hardware_messages import bomb_image_array, edited, image_bytes  # noqa: E402

from pile_drake.hardware.message_decoding import MessageRejected, decode_image  # noqa: E402

STATUS = status_message(5000, Q0).encode()
# (name, the message made from the fake driver's state, what must come of it)
MALFORMED = [
    ("truncated status", lambda d: STATUS[:-9], "rejected"),
    ("garbage (status length)", lambda d: np.random.default_rng(0).bytes(len(STATUS)), "rejected"),
    ("6 joints", lambda d: status_message(5000, Q0[:6]).encode(), "rejected"),
    ("NaN", lambda d: status_message(5000, np.r_[Q0[:6], np.nan]).encode(), "rejected"),
    ("huge (10 MB)", lambda d: b"\0" * 10_000_000, "rejected"),
    ("out of limits", lambda d: status_message(round(d.t * 1e6) + 5000, moved(d.q, 0, 5.637 - d.q[0])), "stop"),
    ("jumping", lambda d: status_message(round(d.t * 1e6) + 5000, moved(d.q, 3, 0.3)), "stop"),
    ("back in time", lambda d: status_message(round(d.t * 1e6) - 100_000, d.q), "stop"),
    ("second source", lambda d: status_message(round(d.t * 1e6), moved(d.q, 2, 1e-3)), "stop"),
]


def commands_figures(rig) -> tuple[bool, float, float]:
    """Over every command the driver got: inside the limits less the margin, the largest
    step / the per-cycle bound, the largest acceleration (rad/s^2)."""
    q = rig.commands()
    inside = bool(
        np.all(q >= LIMITS.lower + LIMITS.margin - 1e-12) and np.all(q <= LIMITS.upper - LIMITS.margin + 1e-12)
    )
    steps = np.diff(q, axis=0)
    step = float(np.max(np.abs(steps) / LIMITS.step_bound)) if len(steps) else 0.0
    acc = float(np.max(np.abs(np.diff(steps, axis=0)))) / LIMITS.period**2 if len(steps) > 1 else 0.0
    return inside, step, acc


def outcome(rig) -> str:
    if rig.stream.fault:
        return f"stop: {rig.stream.fault[:100]}"
    return f"rejected: {rig.stream.rejections.as_dict().get('status', {})}, run goes on"


def status_rows() -> list[tuple]:
    rows = []
    for name, make, expected in MALFORMED:
        rig = Rig()
        try:
            rig.tick(2)
            rig.stream.play(Plan(Q0, 0.2, 1.0))
            rig.tick(40)  # moving
            rig.publish(make(rig.driver))
            rig.tick(40)
            ok = bool(rig.stream.fault) == (expected == "stop")
            rows.append((name, outcome(rig), *commands_figures(rig), ok))
        finally:
            rig.close()
    rows.append(flood_row())
    rows.append(replay_row())
    return rows


def flood_row() -> tuple:
    rig = Rig()
    try:
        rig.tick(2)
        t = round(rig.driver.t * 1e6)
        sent = 0
        for k in range(1, 400):
            rig.publish(status_message(t + 1000 * k, rig.driver.q))
            sent = k
            if rig.stream.fault:
                break
        ok = bool(rig.stream.fault) and "statuses within 1 s" in rig.stream.fault
        return (f"flood ({sent} extra statuses)", outcome(rig), *commands_figures(rig), ok)
    finally:
        rig.close()


def replay_row() -> tuple:
    """An earlier status sent again byte for byte (a lock-step robot's resend): passed over."""
    rig = Rig()
    try:
        rig.tick(2)
        rig.stream.play(Plan(Q0, 0.2, 1.0))
        rig.tick(10)
        commands = rig.driver.log.commands
        rig.clock.t += 0.005
        earlier = rig.driver.step()
        wait_for(lambda: rig.driver.log.commands > commands)
        rig.tick(2)
        rig.lcm.Publish("IIWA_STATUS", earlier.encode())
        wait_for(lambda: rig.stream.replayed_statuses or rig.stream.fault)
        rig.tick(40)
        ok = rig.stream.fault is None and rig.stream.replayed_statuses == 1
        what = f"passed over ({rig.stream.replayed_statuses} replayed), run goes on" if ok else outcome(rig)
        return ("an earlier status again, byte for byte", what, *commands_figures(rig), ok)
    finally:
        rig.close()


def image_rows() -> list[tuple]:
    kinds = [
        ("zlib bomb (256 MiB)", bomb_image_array()),
        ("wrong row stride", edited(image_bytes(640, 480)[0], row_stride=640 * 4 + 100)),
        ("wrong image size", image_bytes(320, 240)[0]),
        (
            "empty image (0 x 0)",
            edited(image_bytes(640, 480, compress=False)[0], width=0, height=0, row_stride=0, size=0, data=b""),
        ),
    ]
    rows = []
    for name, data in kinds:
        try:
            decode_image(data, 640, 480)
            rows.append((name, "DECODED", None, None, None, False))
        except MessageRejected as err:
            rows.append((name, f"rejected: {err.kind}: {str(err)[:90]}", None, None, None, True))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--markdown", help="also write the table to this file")
    args = parser.parse_args()
    rows = status_rows() + image_rows()
    lines = [
        "| message | outcome | commands inside limits | largest step / bound | largest acc (rad/s²) | as expected |",
        "|---|---|---|---|---|---|",
    ]
    for name, what, inside, step, acc, ok in rows:
        cells = ["-" if inside is None else ("yes" if inside else "**NO**"), "-" if step is None else f"{step:.2f}"]
        cells.append("-" if acc is None else f"{acc:.0f}")
        lines.append(f"| {name} | {what.replace('|', '/')} | {' | '.join(cells)} | {'yes' if ok else '**NO**'} |")
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")
    bad = [r for r in rows if not r[-1] or r[2] is False]
    print(f"\n{len(rows) - len(bad)} of {len(rows)} kinds as expected")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
