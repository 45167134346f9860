import os
import signal
import time

import pytest

from pile_drake.util import interrupts


def swallowed_interrupt(sig):
    """What a compiled library's argument conversion did to a SIGINT: another exception."""
    try:
        os.kill(os.getpid(), sig)
        time.sleep(2)  # the handler runs here
    except KeyboardInterrupt:
        raise TypeError("incompatible constructor arguments") from None
    raise AssertionError("no signal arrived")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_is_recognised_even_when_it_surfaces_as_another_exception(sig):
    with interrupts.handling():
        with pytest.raises(TypeError) as err:
            swallowed_interrupt(sig)
        assert interrupts.is_interrupt(err.value)
    # outside the block: the previous handlers and no remembered request
    assert not interrupts.is_interrupt(TypeError("a real bug"))
    assert signal.getsignal(signal.SIGTERM) is not interrupts._on_signal


def test_without_a_signal_other_exceptions_stay_what_they_are():
    with interrupts.handling():
        assert not interrupts.is_interrupt(ValueError("bad input"))
        assert interrupts.is_interrupt(KeyboardInterrupt())


def test_keep_finished_ends_the_block_on_an_interrupt_and_passes_other_errors():
    kept = []
    with interrupts.handling():
        with interrupts.keep_finished() as stop:
            kept.append(1)
            raise KeyboardInterrupt
        assert stop.interrupted and bool(stop) and kept == [1]
        with interrupts.keep_finished() as stop:
            kept.append(2)
        assert not stop.interrupted and not stop
        with pytest.raises(ValueError, match="bad input"), interrupts.keep_finished():
            raise ValueError("bad input")


def test_keep_finished_takes_a_swallowed_signal_for_an_interrupt_unless_told_not_to():
    with interrupts.handling():
        with interrupts.keep_finished() as stop:
            swallowed_interrupt(signal.SIGINT)
        assert stop.interrupted
        with pytest.raises(TypeError), interrupts.keep_finished(unless=TypeError):
            swallowed_interrupt(signal.SIGINT)


class Kept(Exception):
    pass


def test_keep_finished_raises_what_then_returns_counted_at_the_interrupt():
    count = [0]
    with interrupts.handling():
        with pytest.raises(Kept, match="3 kept") as err:
            with interrupts.keep_finished(lambda: Kept(f"{count[0]} kept")):
                count[0] = 3
                raise KeyboardInterrupt
        assert err.value.__cause__ is None and err.value.__suppress_context__
        with pytest.raises(ValueError), interrupts.keep_finished(lambda: Kept("never")):
            raise ValueError("not an interrupt")


def test_a_handler_a_library_installs_in_c_is_undone():
    import ctypes

    libc = ctypes.CDLL(None)
    libc.signal.restype = ctypes.c_void_p
    libc.signal.argtypes = (ctypes.c_int, ctypes.c_void_p)
    with interrupts.handling():
        with interrupts.deferred():
            libc.signal(int(signal.SIGTERM), 1)  # SIG_IGN, set behind Python's back (as Ray's core does)
        with pytest.raises(KeyboardInterrupt):  # ignored, had the handler not come back
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(2)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_deferred_signal_is_raised_when_the_block_ends(sig):
    finished = False
    with interrupts.handling():
        with pytest.raises(KeyboardInterrupt):
            with interrupts.deferred():
                os.kill(os.getpid(), sig)
                time.sleep(0.2)  # a handler would raise here
                finished = True
        assert finished and interrupts.is_interrupt(TypeError("surfaced as another exception"))
        assert signal.getsignal(sig) is interrupts._on_signal
