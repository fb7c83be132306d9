"""The shore's end of the MAVLink link: :class:`GroundStation`.

The link thread, the taps and the signed sending are :class:`~shore.link.station_core.StationCore`
(:mod:`shore.link.station_core` tells how they work); commands, parameters and logs are
asked for by its parts :mod:`shore.link.station_commands`, :mod:`shore.link.station_params`
and :mod:`shore.link.station_logs`. docs/LINK.md, "The shore's endpoint", has the whole
behaviour.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable

from shore.link.station_commands import CommandRequests
from shore.link.station_core import MAX_WAIT_S, Subscriber
from shore.link.station_logs import LogRequests
from shore.link.station_params import ParamRequests
from shore.link.status import Received


class GroundStation(CommandRequests, ParamRequests, LogRequests):
    """The shore's MAVLink endpoint (see the module docstring). A context manager:
    ``with GroundStation(cfg) as gs: ...`` starts it and closes it."""

    # -- what callers read ----------------------------------------------------------------------

    def subscribe(self, callback: Subscriber) -> Callable[[], None]:
        """Call ``callback(received)`` with every decoded value from the boat (on the link
        thread: keep it short; an exception it raises is logged and the link goes on).
        Returns the function that unsubscribes it."""
        with self._cond:
            self._subscribers.append(callback)

        def unsubscribe() -> None:
            with self._cond, contextlib.suppress(ValueError):
                self._subscribers.remove(callback)

        return unsubscribe

    def wait_connected(self, timeout_s: float) -> bool:
        """Wait until the boat's heartbeat is heard (True), or ``timeout_s`` passes."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not self._connected(time.monotonic()):
                left = deadline - time.monotonic()
                if left <= 0.0 or self._closed:
                    return False
                self._cond.wait(min(left, MAX_WAIT_S * 4))
            return True


__all__ = ["GroundStation", "Received"]
