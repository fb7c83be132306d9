"""Pseudo-terminals that stand in for the devices: the test writes what a device would send
to the master side; the driver opens the slave path with pyserial, as it would a real port.

``StablePort`` is a symlink the driver opens (as it would a udev name); re-pointing it at a
new pty and closing the old one is a device unplugged and plugged back in.
"""

from __future__ import annotations

import os
import select
import time
import tty
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

import pytest

from tests.onboard.sim.stepping import wait_for

__all__ = ["Pty", "StablePort", "collect", "wait_for"]

T = TypeVar("T")

#: Liveness bound for waiting on a driver thread (s): generous, never a speed assertion.
WAIT_S = 10.0


class Pty:
    """One pseudo-terminal pair; the test holds the master."""

    def __init__(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no CR/LF translation before the driver opens it
        self.path = os.ttyname(self._slave)
        self.closed = False

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self.master, view)
            view = view[n:]

    def read_available(self, settle_s: float = 0.2) -> bytes:
        """Everything the driver has written, until it has been quiet for ``settle_s``."""
        out = bytearray()
        while True:
            readable, _, _ = select.select([self.master], [], [], settle_s)
            if not readable:
                return bytes(out)
            out += os.read(self.master, 65536)

    def read_exactly(self, n: int, timeout_s: float = WAIT_S) -> bytes:
        out = bytearray()
        deadline = time.monotonic() + timeout_s
        while len(out) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"got {len(out)} of {n} bytes: {bytes(out).hex(' ')}")
            readable, _, _ = select.select([self.master], [], [], left)
            if readable:
                out += os.read(self.master, n - len(out))
        return bytes(out)

    def close(self) -> None:
        """The device goes away: both ends of the pair close."""
        if not self.closed:
            os.close(self.master)
            os.close(self._slave)
            self.closed = True


class StablePort:
    """A fixed path (symlink) pointing at whichever pty is "plugged in"."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def point_to(self, pty: Pty) -> None:
        tmp = self.path.with_suffix(".new")
        os.symlink(pty.path, tmp)
        os.replace(tmp, self.path)


@pytest.fixture
def make_pty() -> Iterator[Callable[[], Pty]]:
    made: list[Pty] = []

    def make() -> Pty:
        p = Pty()
        made.append(p)
        return p

    yield make
    for p in made:
        p.close()


@pytest.fixture
def stable_port(tmp_path: Path) -> StablePort:
    return StablePort(tmp_path / "device")


def collect(drain: Callable[[], list[T]], n: int, what: str = "samples") -> list[T]:
    """Drain until at least ``n`` items have arrived."""
    got: list[T] = []

    def enough() -> bool:
        got.extend(drain())
        return len(got) >= n

    wait_for(enough, f"{n} {what} (have {len(got)})")
    return got
