"""Holding SIGINT and SIGTERM over a step that must not be cut.

One helper for the command's start (its imports) and for the writing of a run's files
(:mod:`pgpp_geo.io.run_folder`).

Standard library only, so the command can take it up before anything heavy loads.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["signals_held"]

_HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """A block inside which SIGINT and SIGTERM wait.

    The first that came goes, when the block ends, to the handler that was in place (Ctrl-C's
    KeyboardInterrupt, the command's SIGTERM exception, or the default action).

    Held at the Python level, by swapping the handlers: blocking the main thread's signal
    mask did not hold them, since a signal sent to the process can reach another thread
    (numpy's and numba's workers), whose C handler still has the main thread run the Python
    handler at once (measured: a KeyboardInterrupt inside the blocked block). Outside the
    main thread, which may not set handlers, it holds nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    came: list[signal.Signals] = []

    def hold(signum: int, frame: object) -> None:
        came.append(signal.Signals(signum))

    previous = {s: signal.signal(s, hold) for s in _HELD}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if came:
        handler = previous[came[0]]
        if callable(handler):
            handler(came[0], None)  # raises: KeyboardInterrupt, or the command's own
        elif handler == signal.SIG_DFL:
            signal.raise_signal(came[0])  # the default action, now that it is back
