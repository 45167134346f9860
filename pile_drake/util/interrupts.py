"""Ctrl-C and SIGTERM, recognised wherever they surface.

Python raises KeyboardInterrupt in whatever bytecode runs when the signal arrives. Inside
a call into a compiled library it can be swallowed and come out as another exception: a
SIGINT during pybind11's conversion of ``RigidTransform(...)``'s arguments, in a Drake
callback, surfaced as a ``TypeError`` and a traceback. So the handler :func:`handling`
installs also records that an interrupt was asked for, and code that keeps what was
finished on an interrupt tests :func:`is_interrupt` instead of the exception's type.
"""

from __future__ import annotations

import contextlib
import signal

_requested = False


def _on_signal(signum, frame):
    global _requested
    _requested = True
    raise KeyboardInterrupt


def is_interrupt(err: BaseException) -> bool:
    """Whether ``err`` is, or was caused by, Ctrl-C or SIGTERM."""
    return isinstance(err, KeyboardInterrupt) or _requested


@contextlib.contextmanager
def handling():
    """Within the block, SIGINT and SIGTERM raise KeyboardInterrupt and are remembered
    (:func:`is_interrupt`); the previous handlers come back after it. Outside the main
    thread, where handlers cannot be set, nothing changes."""
    global _requested
    _requested = False
    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, _on_signal)
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        _requested = False
