"""The virtual boat as a real process for the ground station's tests:
``tankpilot-onboard --config sim-boat.toml --sim``, over UDP or behind its emulated radio."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from shared.telemetry import Arm
from shore.link import CommandReply, GcsConfig, GroundStation
from tests.integration.support import BoatFiles, sim_boat_files

#: The sim example's ``link.system_id`` (the trawler's).
BOAT_SYS = 2
#: Real time a boat may take to start on a busy machine (s).
START_TIMEOUT_S = 90.0


@dataclass
class Boat:
    """A running ``tankpilot-onboard --sim`` and its files."""

    files: BoatFiles
    folder: Path
    proc: subprocess.Popen[str]
    stderr_path: Path
    stdout_lines: list[str]
    radio_ready: threading.Event

    def gcs_config(self, transport: str, state_dir: Path, **changes: object) -> GcsConfig:
        """A station for this boat (its key, its system id)."""
        fields: dict[str, object] = {
            "transport": transport,
            "key": self.files.key,
            "boat_system_id": BOAT_SYS,
            "state_dir": state_dir,
        }
        fields.update(changes)
        return GcsConfig(**fields)  # type: ignore[arg-type]

    def log_file(self, log_id: int) -> Path:
        return self.files.log_dir / f"run-{log_id:05d}.tplog"

    def pause(self) -> None:
        """Freeze the boat, its radio included (SIGSTOP): the shore hears nothing."""
        os.kill(self.proc.pid, signal.SIGSTOP)

    def resume(self) -> None:
        os.kill(self.proc.pid, signal.SIGCONT)

    def stop(self) -> str:
        """SIGTERM, wait, and return what it wrote on stderr."""
        if self.proc.poll() is None:
            self.resume()
            self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        return self.stderr_path.read_text()


def wait_for(pred: object, timeout_s: float, what: str) -> None:
    """Wait until ``pred()`` is true (checked every 20 ms) or fail naming ``what``."""
    assert callable(pred)
    deadline = time.monotonic() + timeout_s
    tick = threading.Event()
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {timeout_s} s")
        tick.wait(0.02)


def boat_files(folder: Path, *, baud: int, udpout: bool) -> BoatFiles:
    """The shipped sim example at ``baud``; with ``udpout`` the boat sends to a station
    listening on ``files.port`` instead of listening there itself."""
    files = sim_boat_files(folder, baud=baud)
    if udpout:
        text = files.config.read_text(encoding="utf-8")
        old = f'link = "udpin:127.0.0.1:{files.port}"'
        assert text.count(old) == 1
        files.config.write_text(
            text.replace(old, f'link = "udpout:127.0.0.1:{files.port}"'), encoding="utf-8"
        )
    return files


def start_boat(folder: Path, files: BoatFiles, *args: str) -> Boat:
    """Start the virtual boat with extra command-line ``args``; its stdout is collected (the
    radio's line), its stderr goes to a file."""
    exe = Path(sys.executable).with_name("tankpilot-onboard")
    cmd = [str(exe), "--config", str(files.config), "--sim", "--log-level", "info", *args]
    err_path = folder / "stderr.txt"
    with err_path.open("w") as err:
        proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=err, cwd=folder, text=True, bufsize=1
        )
    lines: list[str] = []
    ready = threading.Event()

    def read_stdout() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line.rstrip("\n"))
            if "radio: the shore's end is" in line:
                ready.set()

    threading.Thread(target=read_stdout, name="boat-stdout", daemon=True).start()
    return Boat(files, folder, proc, err_path, lines, ready)


def held_ranges(dest: Path) -> list[tuple[int, int]]:
    """The byte ranges a broken download of ``dest`` kept (its ``.partial.json``)."""
    meta = json.loads(dest.with_name(dest.name + ".partial.json").read_text())
    return [(int(s), int(e)) for s, e in meta["ranges"]]


def overlaps(requests: tuple[tuple[int, int], ...], held: list[tuple[int, int]]) -> list[str]:
    """Requests (offset, count) that ask for bytes already held."""
    return [f"{o}+{c}" for o, c in requests for s, e in held if o < e and s < o + c]


def arm_when_ready(gs: GroundStation, timeout_s: float = 60.0) -> CommandReply:
    """Arm, asking again while the boat is still starting (its sensors and estimator need a
    moment after its first heartbeat: those refusals say so); the last reply."""
    deadline = time.monotonic() + timeout_s
    tick = threading.Event()
    while True:
        reply = gs.command(Arm())
        if reply.accepted or time.monotonic() > deadline:
            return reply
        tick.wait(0.5)
