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
