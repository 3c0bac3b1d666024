"""Cooperative cancellation of one request's planning work (a client that went away).

The API layer runs each request's planning in one worker thread inside `cancel_scope(token)`
and calls `token.cancel()` when the client disconnects. Long loops (decoding steps, local
search, PyVRP's stopping criterion) call `cancelled()` next to their deadline check and stop
as if the deadline had passed: the work ends within one loop iteration, anytime answers stay
feasible, and code that runs outside any scope (CLI, benchmarks, tests) is unaffected.

The token is a context variable, so no planner signature changes and no globals shared
between threads: each worker thread sees only the token of the request it is running.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

__all__ = ["CancelToken", "cancel_scope", "cancelled", "current_token"]


class CancelToken:
    """Set once, from any thread; read cheaply from the planning thread."""

    __slots__ = ("_event", "reason")

    def __init__(self) -> None:
        self._event = threading.Event()
        self.reason: str | None = None

    def cancel(self, reason: str = "cancelled") -> None:
        if not self._event.is_set():
            self.reason = reason
            self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        return self._event.wait(timeout)


_current: ContextVar[CancelToken | None] = ContextVar("uav_route_cancel_token", default=None)


def current_token() -> CancelToken | None:
    return _current.get()


def cancelled() -> bool:
    """True when the work running in this context has been cancelled (never outside a scope)."""
    token = _current.get()
    return token is not None and token._event.is_set()


@contextmanager
def cancel_scope(token: CancelToken | None) -> Iterator[CancelToken | None]:
    """Make `token` the current one for the code run inside (this thread / context only)."""
    reset = _current.set(token)
    try:
        yield token
    finally:
        _current.reset(reset)
