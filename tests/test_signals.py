"""pgpp_geo.signals.signals_held: signals wait inside, and go to the handler in place after."""

from __future__ import annotations

import os
import signal

import pytest

from pgpp_geo.signals import signals_held


@pytest.fixture(autouse=True)
def ctrl_c_raises():
    """Python's own Ctrl-C handler, whatever this process inherited (a suite started in the
    background ignores SIGINT)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_a_ctrl_c_inside_is_raised_when_the_block_ends() -> None:
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with signals_held():
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(100_000):  # many bytecodes: the handler would have run by now
                pass
            reached.append("end of the block")
    assert reached == ["end of the block"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_nested_blocks_hand_it_outward_and_sigterm_goes_to_its_handler() -> None:
    class Stop(Exception):
        pass

    def stop(signum: int, frame: object) -> None:
        raise Stop

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        order = []
        with pytest.raises(Stop):
            with signals_held():
                with signals_held():
                    os.kill(os.getpid(), signal.SIGTERM)
                order.append("inner ended")
                for _ in range(100_000):
                    pass
                order.append("outer ended")
        assert order == ["inner ended", "outer ended"]
        assert signal.getsignal(signal.SIGTERM) is stop
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_nothing_came_nothing_raised() -> None:
    with signals_held():
        pass
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
