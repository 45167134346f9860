"""Ctrl-C and SIGTERM, recognised wherever they surface.

Python raises KeyboardInterrupt in whatever bytecode runs when the signal arrives. Inside
a call into a compiled library it can be swallowed and come out as another exception: a
SIGINT during pybind11's conversion of ``RigidTransform(...)``'s arguments, in a Drake
callback, surfaced as a ``TypeError`` and a traceback. So the handler :func:`handling`
installs also records that an interrupt was asked for, and code that keeps what was
finished on an interrupt tests :func:`is_interrupt` instead of the exception's type.
:func:`keep_finished` is that test as a context manager: the block ends on an interrupt,
and the code after it keeps what was finished (or raises what says what was kept).
"""

from __future__ import annotations

import contextlib
import signal

_requested = False


def _on_signal(signum, frame):
    global _requested
    _requested = True
    raise KeyboardInterrupt


def signalled() -> KeyboardInterrupt:
    """The exception for a SIGINT or SIGTERM that another handler than this module's
    caught (a library's, installed for a while): remembered as :func:`handling`'s are."""
    global _requested
    _requested = True
    return KeyboardInterrupt()


def is_interrupt(err: BaseException) -> bool:
    """Whether ``err`` is, or was caused by, Ctrl-C or SIGTERM."""
    return isinstance(err, KeyboardInterrupt) or _requested


@contextlib.contextmanager
def _answered_by(handler):
    """Within the block ``handler`` answers SIGINT and SIGTERM; after it the handlers in
    force before come back, whatever was installed meanwhile (in Python or, with
    ``sigaction``, in C: setting a Python handler again replaces a C one; one set outside
    Python, which cannot be set again from here, comes back as the default). Outside the
    main thread, where handlers cannot be set, nothing changes."""
    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, signal.SIG_DFL if old is None else old)


@contextlib.contextmanager
def handling():
    """Within the block, SIGINT and SIGTERM raise KeyboardInterrupt and are remembered
    (:func:`is_interrupt`); the previous handlers come back after it. Outside the main
    thread, where handlers cannot be set, nothing changes."""
    global _requested
    _requested = False
    try:
        with _answered_by(_on_signal):
            yield
    finally:
        _requested = False


@contextlib.contextmanager
def deferred():
    """Within the block, SIGINT and SIGTERM are noted, not raised: for a library call that
    a cut would leave half done (``ray.init`` starts processes that an interrupt in its
    middle left running, orphaned). At its end the handlers in force before it come back
    (:func:`_answered_by`), and a noted signal raises KeyboardInterrupt, remembered as
    :func:`handling`'s are. Outside the main thread nothing changes."""
    noted = []
    with _answered_by(lambda signum, frame: noted.append(signum)):
        yield
    if noted:
        raise signalled()


class Interruption:
    """What :func:`keep_finished` saw: ``interrupted`` turns True when an interrupt ended
    the block."""

    def __init__(self):
        self.interrupted = False

    def __bool__(self) -> bool:
        return self.interrupted


@contextlib.contextmanager
def keep_finished(then=None, unless=()):
    """Run the block; an interrupt (:func:`is_interrupt`: Ctrl-C, SIGTERM, or an exception
    one surfaced as) ends it and goes no further, and the yielded :class:`Interruption`
    says so, for the code after the block to keep what was finished. With ``then`` (a
    callable, called at the interrupt, so that it can count what was kept), the exception
    it returns is raised instead, from None. Exceptions of the types ``unless`` are never
    taken for an interrupt (they pass through even after a signal), nor is any exception
    while no interrupt was asked for."""
    stop = Interruption()
    try:
        yield stop
    except BaseException as err:
        if isinstance(err, unless) or not is_interrupt(err):
            raise
        if then is not None:
            raise then() from None
        stop.interrupted = True
