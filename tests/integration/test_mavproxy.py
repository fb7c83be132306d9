"""A ground station written by others against the virtual boat: MAVProxy (from PyPI), headless,
signing with its own ``signing key PASSPHRASE`` command and the key ``tankpilot keygen
--passphrase`` writes for that passphrase.

The boat is the real agent (``tankpilot-onboard --sim``, UDP); MAVProxy is its own process,
``mavproxy.py --master udpout:...`` with no console, map or state files, driven line by line
on its standard input as an operator types (the passphrase goes there, never on a command
line), and judged by what it prints. It reads the boat's heartbeat, fetches every parameter
and shows one, and gets a command's ACK (arm, then disarm). Every wait is on a printed line,
bounded; both processes are ended at the end.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import pytest

from shared.config import load_model
from shared.protocol.params import profile_to_params
from shared.protocol.signing import passphrase_key, write_key_file
from tests.integration.support import sim_boat_files

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

BIN = Path(sys.executable).parent
MAVPROXY = BIN / "mavproxy.py"
PASSPHRASE = "towing-tank interop 2026 quartz"
BOAT_SYS = 2  # the sim example's link.system_id
#: The boat computes its model quantities before its link opens; MAVProxy waits for it.
BOAT_START_TIMEOUT_S = 120.0
STEP_TIMEOUT_S = 30.0
#: MAVProxy's modules needed here, none with a window (its default list loads ~20).
MODULES = "signing,param,arm,cmdlong,misc"


@dataclass
class Lines:
    """A process's output lines as they come, read by a thread, waited for by pattern."""

    stream: IO[str]
    lines: list[str] = field(default_factory=list)
    _cond: threading.Condition = field(default_factory=threading.Condition)
    _done: bool = False

    def __post_init__(self) -> None:
        threading.Thread(target=self._read, name="mavproxy-out", daemon=True).start()

    def _read(self) -> None:
        for line in self.stream:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._done = True
            self._cond.notify_all()

    def mark(self) -> int:
        with self._cond:
            return len(self.lines)

    def wait(
        self, pattern: str, *, after: int = 0, timeout_s: float = STEP_TIMEOUT_S
    ) -> re.Match[str]:
        """The first line after index ``after`` that ``pattern`` is found in."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        i = after
        with self._cond:
            while True:
                for i in range(i, len(self.lines)):  # noqa: B020 (resumes where it stopped)
                    if m := rx.search(self.lines[i]):
                        return m
                i = len(self.lines)
                left = deadline - time.monotonic()
                if left <= 0 or self._done:
                    tail = "\n".join(self.lines[-40:])
                    why = "its output ended" if self._done else f"{timeout_s} s passed"
                    raise AssertionError(f"no line matching {pattern!r}: {why}; last:\n{tail}")
                self._cond.wait(left)


@dataclass
class Session:
    out: Lines
    params_expected: dict[str, float]
    boat_stderr: Path


def _stop(proc: subprocess.Popen[str] | subprocess.Popen[bytes], sig: int) -> None:
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=20.0)


@pytest.fixture(scope="module")
def mavproxy(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Session, IO[str]]]:
    folder = tmp_path_factory.mktemp("mavproxy")
    files = sim_boat_files(folder)
    write_key_file(files.config.parent / "sim-boat.key", passphrase_key(PASSPHRASE), overwrite=True)
    expected = profile_to_params(load_model(files.config))
    err_path = folder / "boat-stderr.txt"
    with err_path.open("w") as err:
        boat = subprocess.Popen(
            [str(BIN / "tankpilot-onboard"), "--config", str(files.config), "--sim"],
            stdout=subprocess.DEVNULL,
            stderr=err,
            cwd=folder,
        )
    home = folder / "home"  # MAVProxy's ~/.mavproxy: empty, no signing.keys of the machine's
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env |= {"HOME": str(home), "PYTHONUNBUFFERED": "1"}
    station = subprocess.Popen(
        [
            sys.executable,
            str(MAVPROXY),
            f"--master=udpout:127.0.0.1:{files.port}",
            "--no-state",
            f"--default-modules={MODULES}",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=folder,
        env=env,
    )
    assert station.stdin is not None and station.stdout is not None
    try:
        yield Session(Lines(station.stdout), expected, err_path), station.stdin
    finally:
        _stop(station, signal.SIGTERM)
        _stop(boat, signal.SIGTERM)
        shutil.rmtree(home, ignore_errors=True)


def _type(stdin: IO[str], line: str) -> None:
    stdin.write(line + "\n")
    stdin.flush()


def test_mavproxy_signs_with_its_passphrase_and_reads_heartbeat_params_and_acks(
    mavproxy: tuple[Session, IO[str]],
) -> None:
    s, stdin = mavproxy
    out = s.out
    out.wait(r"Waiting for heartbeat")
    # the boat answers only a station that signs: nothing until the key is set. A passphrase
    # with spaces is quoted on MAVProxy's command line (docs/LINK.md), else its first word
    # alone is hashed
    _type(stdin, f'signing key "{PASSPHRASE}"')
    out.wait(r"Setup signing key")
    out.wait(rf"Detected vehicle {BOAT_SYS}:1 on link 0", timeout_s=BOAT_START_TIMEOUT_S)
    out.wait(rf"online system {BOAT_SYS}")

    at = out.mark()
    _type(stdin, "param fetch")
    got = out.wait(r"Received (\d+) parameters", after=at, timeout_s=60.0)
    assert int(got.group(1)) == len(s.params_expected)
    for name in ("HULL_B", "RUD_RATE"):
        at = out.mark()
        _type(stdin, f"param show {name}")
        shown = out.wait(rf"^(?:\S+> )*{name}\s+(\S+)$", after=at)
        value = float(shown.group(1))
        assert math.isclose(value, s.params_expected[name], rel_tol=1e-6), (name, value)

    at = out.mark()
    _type(stdin, "arm throttle")
    out.wait(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", after=at)
    out.wait(r"AP: Armed", after=at)
    at = out.mark()
    _type(stdin, "disarm")
    out.wait(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", after=at)
    # the boat, which says what it refuses in status texts (MAVProxy prints them as "AP:"),
    # found no frame of MAVProxy's wrongly signed: the same key at both ends
    assert not [ln for ln in out.lines if "bad signature" in ln]
