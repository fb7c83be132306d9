"""``tankpilot shore`` as a user runs it (a real process): a bad shore.toml is one line
naming the setting; a good one serves on 127.0.0.1, prints the URL and the token, answers
/api/health, refuses control without the token, and stops cleanly (status 0) on Ctrl-C or
SIGTERM."""

from __future__ import annotations

import signal
import socket
from pathlib import Path

import httpx
import pytest

from tests.integration.support import start_tankpilot
from tests.test_cli_check import _run


def test_a_bad_shore_toml_is_one_line_naming_the_setting(tmp_path: Path) -> None:
    cfg = tmp_path / "shore.toml"
    cfg.write_text('[server]\nport = 70000\n[link]\nbaud = "fast"\n', encoding="utf-8")
    r = _run("shore", "--config", str(cfg))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "server.port = 70000" in r.stderr and "link.baud" in r.stderr, r.stderr
    r = _run("shore", "--config", str(tmp_path / "missing.toml"))
    assert r.returncode == 2 and "missing.toml" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_the_station_serves_on_127_0_0_1_and_stops_cleanly(
    tmp_path: Path, stop: signal.Signals
) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:  # a boat that says nothing
        silent.bind(("127.0.0.1", 0))
        cfg = tmp_path / "shore.toml"
        cfg.write_text(
            f'[link]\ntransport = "udpout:127.0.0.1:{silent.getsockname()[1]}"\n'
            f'[server]\nport = 0\n[store]\ndata_dir = "store"\n',
            encoding="utf-8",
        )
        started = start_tankpilot(
            "shore", "--config", str(cfg), "--log-level", "warning",
            expect={"url": r"tankpilot shore station: (http://\S+)",
                    "token": r"operator token \(made for this start\): (\S+)"},
            timeout_s=60,
        )  # fmt: skip
        proc, output, url = started.proc, started.output, started.said["url"]
        try:
            assert url is not None and url.startswith("http://127.0.0.1:"), url
            with httpx.Client(base_url=url, timeout=30) as c:
                health = c.get("/api/health").json()
                assert health["store"]["ok"] is True
                assert health["link"]["connected"] is False
                body = {"name": "x", "length_m": 100, "width_m": 4, "depth_m": 2}
                assert c.post("/api/tanks", json=body).status_code == 401
                bad = {"Authorization": "Bearer not-the-token-at-all"}
                assert c.post("/api/tanks", json=body, headers=bad).status_code == 401
            assert (tmp_path / "store" / "shore.sqlite3").exists()  # relative to the file
            proc.send_signal(stop)
            assert proc.wait(timeout=30) == 0, "".join(output)
            assert "Traceback" not in "".join(output)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
