"""``asyncio.run`` for tests, on a thread of its own.

pytest-playwright's sync ``browser`` fixture lives for the whole session and leaves the
thread it runs on with a running event loop, where ``asyncio.run`` refuses to start. A test
that drives a coroutine (a WebSocket client, the live hub) runs it here instead, so it passes
whatever ran before it on the same worker.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


def run_in_own_loop(coro: Coroutine[Any, Any, T], timeout_s: float = 120.0) -> T:
    """Run ``coro`` to completion in a new event loop on a new thread; its result, or its
    exception raised here. Fails when it has not finished within ``timeout_s``."""
    result: list[T] = []
    error: list[BaseException] = []

    def run() -> None:
        try:
            result.append(asyncio.run(coro))
        except BaseException as exc:
            error.append(exc)

    thread = threading.Thread(target=run, name="test-own-loop", daemon=True)
    thread.start()
    thread.join(timeout_s)
    if thread.is_alive():
        raise AssertionError(f"the coroutine did not finish within {timeout_s:g} s")
    if error:
        raise error[0]
    return result[0]
