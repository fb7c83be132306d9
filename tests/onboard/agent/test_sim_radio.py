"""``tankpilot-onboard --sim --radio PATH``: the radio's options, each refused in one line
naming it, its value and what is allowed; the radio itself on real ptys (the shore's end at
the stable path, removed at stop). The whole boat behind its radio is tested from the shore
(tests/shore/link/test_station_radio.py)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import serial

from onboard.agent.main import main
from onboard.agent.sim_radio import RadioOptionError, RadioOptions, SimRadio, parse_outage
from onboard.clock import MonotonicClock
from shared.link.receiver import FrameReceiver, Judged
from tests.integration.support import sim_boat_files

KEY = bytes(range(32))


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--radio-loss", "0.1"], "--radio-loss only applies with --radio PATH"),
        (["--outage", "3:2"], "--outage only applies with --radio PATH"),
        (["--radio", "{tmp}/r", "--radio-loss", "1.5"], "--radio-loss = 1.5 (allowed: 0 to 1"),
        (["--radio", "{tmp}/r", "--radio-loss", "nan"], "--radio-loss = nan (allowed: 0 to 1"),
        (["--radio", "{tmp}/r", "--radio-ber", "0.7"], "--radio-ber = 0.7 (allowed: 0 to 0.5"),
        (["--radio", "{tmp}/r", "--outage", "5"], "--outage '5' is not START:DURATION"),
        (["--radio", "{tmp}/r", "--outage", "a:b"], "--outage 'a:b' is not START:DURATION"),
        (["--radio", "{tmp}/r", "--outage=-1:3"], "start -1.0 s"),
        (["--radio", "{tmp}/r", "--outage", "3:0"], "duration 0.0 s"),
        (["--run-outage", "3:2"], "--run-outage only applies with --radio PATH"),
        (["--radio", "{tmp}/r", "--run-outage", "3:0"], "--run-outage '3:0': duration 0.0 s"),
        (["--radio", "{tmp}/no/such/dir/r"], "the folder"),
    ],
)
def test_bad_radio_options_are_one_line_and_status_2(
    extra: list[str], expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = sim_boat_files(tmp_path).config
    argv = ["--config", str(config), "--sim", *(a.replace("{tmp}", str(tmp_path)) for a in extra)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err, err
    assert err.startswith("tankpilot-onboard: ") and err.count("\n") == 1
    assert not (tmp_path / "r").exists()


def test_radio_without_sim_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = sim_boat_files(tmp_path).config
    assert main(["--config", str(config), "--radio", str(tmp_path / "r")]) == 2
    assert "--radio only applies with --sim" in capsys.readouterr().err


def test_outages_parse() -> None:
    assert parse_outage("30:5") == (30.0, 5.0)
    assert parse_outage("0:0.5") == (0.0, 0.5)
    with pytest.raises(RadioOptionError):
        parse_outage("30")


def test_run_outages_are_scheduled_from_the_run_start_once(tmp_path: Path) -> None:
    clock = MonotonicClock()
    options = RadioOptions(tmp_path / "r", frame_loss=0.0, run_outages=((2.0, 3.0),))
    radio = SimRadio(options, 57_600, clock, seed=1)
    try:
        radio.start()
        assert radio.radio._up.outages == []  # nothing before the run starts
        before = clock.now()
        radio.run_started()
        radio.run_started()  # the run's start is taken once
        after = clock.now()
        spans = radio.radio._up.outages
        assert len(spans) == 1 and radio.radio._down.outages == spans
        start, end = spans[0]
        assert before + 2.0 <= start <= after + 2.0 + 0.05, (before, start, after)
        assert end - start == pytest.approx(3.0)
    finally:
        radio.stop()


def test_the_shore_end_is_a_serial_port_at_the_stable_path(tmp_path: Path) -> None:
    link = tmp_path / "radio-shore"
    link.symlink_to("/nowhere")  # a stale link of a boat that crashed is replaced
    radio = SimRadio(RadioOptions(link, frame_loss=0.0), 115_200, MonotonicClock(), seed=3)
    try:
        assert os.readlink(link) == radio.radio.shore_path
        radio.start()
        with serial.Serial(str(link), 115_200, timeout=3.0) as shore:
            rx = FrameReceiver(KEY, 0.0)
            judged: list[Judged] = []
            while not judged:  # the radio's own RADIO_STATUS, about once a second
                judged = [j for j in rx.feed(shore.read(256)) if j.from_radio]
            assert judged[0].kind == "RADIO_STATUS"
    finally:
        radio.stop()
    assert not os.path.lexists(link)


def test_a_path_that_is_not_a_symlink_is_left_alone(tmp_path: Path) -> None:
    taken = tmp_path / "radio-shore"
    taken.write_text("somebody's file")
    with pytest.raises(RadioOptionError, match="exists and is not a symlink"):
        SimRadio(RadioOptions(taken), 57_600, MonotonicClock(), seed=1)
    assert taken.read_text() == "somebody's file"
