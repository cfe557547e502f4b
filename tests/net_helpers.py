"""Ports for servers a test starts (the rerun viewer's ``--serve-web``): found free, and
tried again on other ports when another process took one first.

A server that binds port 0 and says which port it got is better (the dask scheduler's
``--scheduler-file``, tests/test_sweep.py); rerun takes its ports from the command line, so
between the finding here and its bind another program may take one. Then the start fails
with "in use", and :func:`on_free_ports` starts again on fresh ports.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from contextlib import ExitStack
from typing import TypeVar

__all__ = ["TRIES", "free_ports", "on_free_ports"]

T = TypeVar("T")
TRIES = 5


def free_ports(count: int) -> list[int]:
    """``count`` distinct ports of 127.0.0.1 that were free a moment ago (each bound to 0
    at once, so none is handed out twice)."""
    with ExitStack() as stack:
        sockets = [stack.enter_context(socket.socket()) for _ in range(count)]
        for s in sockets:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in sockets]


def on_free_ports(
    start: Callable[..., T], count: int = 2, in_use: type[Exception] = Exception
) -> T:
    """``start(*ports)`` on ``count`` free ports; again on others (up to :data:`TRIES`
    times) when it raises ``in_use`` saying a port "is in use"."""
    for attempt in range(TRIES):
        try:
            return start(*free_ports(count))
        except in_use as exc:
            if "in use" not in str(exc) or attempt == TRIES - 1:
                raise
    raise AssertionError("unreachable")
