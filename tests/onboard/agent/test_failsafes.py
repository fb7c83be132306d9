"""Every failsafe, triggered on the real agent running on the virtual tank, with the time from
the fault to the stop and what the stop then does, measured in the boat's own clock domain,
from its run log.

Fault time: the last good input before the fault — the last shore heartbeat the link
accepted (``gcs_heartbeat``), the last sample of the silenced sensor, the last sonar reading
the estimator accepted — or, for the tank end, the first step whose estimate puts the model
past the tank-end limit. Reaction time: the loop step whose run_state record says STOPPING
for the reason. The bound is the failsafe's timeout plus one loop period plus the reacting
step's own measured lateness (both in the log), so a busy machine cannot make the test lie or
flake; where the timeout is a hard rule (link, sensor) the reaction must not come before it.

The action (docs/CONTROL.md, failsafes): what is still trusted keeps steering and braking.
The servo records after the trip show it: the ESC below neutral (astern braking, the shipped
trawler's ESC reverses) and the rudder still moving (holding the track) where the failsafe
keeps steering; the rudder brought to centre where it does not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from onboard.agent import InitialCondition
from onboard.control import tank_end_room_m
from shared.runlog.reader import RunLog
from shared.runlog.schema import SIDE_CODE
from shared.sonar_geometry import Side
from shared.telemetry import RunState, StopReason
from tests.integration.support import Reaction, cols, event_texts, reaction_bound_s
from tests.onboard.agent.harness import Harness, running_boat

SPEED = 0.4  # m/s: a gentle run; the failsafes do not depend on the speed
RUN_S = 4.0  # boat seconds of running before the fault


def _trip_t(log: RunLog, reason: StopReason) -> tuple[float, float, float]:
    """The step whose run_state says STOPPING for ``reason``: its time, lateness and period."""
    rs = cols(log, "run_state")
    hits = np.flatnonzero((rs["reason"] == int(reason)) & (rs["state"] == int(RunState.STOPPING)))
    assert hits.size, f"no STOPPING run_state for {reason.name}: {rs['reason']}"
    t = float(rs["t_s"][hits[0]])
    lt = cols(log, "loop_timing")
    k = int(np.flatnonzero(lt["t_s"] >= t)[0])
    return t, float(lt["late_s"][k]), float(lt["period_s"][k])


def _bound(timeout: float, h: Harness, late: float, period: float) -> float:
    return reaction_bound_s(timeout, h.config.period_s, Reaction(0, 0.0, 0.0, late, period))


def _servo_after(log: RunLog, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    sv = cols(log, "servo")
    inside = (sv["t_s"] >= t0) & (sv["t_s"] < t1)
    return sv["rudder_us"][inside], sv["esc_us"][inside]


def _was_driving(log: RunLog, trip_t: float, neutral_esc_us: float) -> bool:
    sv = cols(log, "servo")
    before = sv["esc_us"][sv["t_s"] < trip_t]
    return bool(before.size and before[-1] > neutral_esc_us)


def _only_run_log(logs: list[RunLog]) -> RunLog:
    assert len(logs) == 1
    return logs[0]


def _assert_brakes_and_steers(h: Harness, log: RunLog, trip_t: float, steering: bool) -> None:
    """After the trip: braking astern, and the rudder steering (moving) or centred."""
    act = h.config.profile.actuators
    rudder, esc = _servo_after(log, trip_t, trip_t + ACTION_S)
    assert esc.size > 0.5 * ACTION_S / h.config.period_s
    assert np.min(esc) < act.esc.neutral_us  # astern: braking, not a coast
    # from the trip on, down at the rate limit: over the first second, before the speed
    # can reach the law's fade band (0.2 m/s from 0.4 m/s takes 3 s and more), where the
    # command may ease off again as the speed estimate wavers
    wind_down = esc[: int(1.0 / h.config.period_s)]
    assert np.all(np.diff(wind_down) <= 0.5)
    if steering:  # holding the track: the rudder keeps moving, not parked at centre
        assert np.ptp(rudder) > 5.0 and np.any(rudder != act.rudder_servo.centre_us)
    else:  # centred (at the rudder's rate), and held there
        assert rudder[-1] == act.rudder_servo.centre_us


#: Boat seconds of the stop looked at after the trip (s).
ACTION_S = 3.0


def test_link_loss_brakes_and_holds_the_track(tmp_path: Path) -> None:
    with running_boat(tmp_path) as h:
        t0 = h.start_run(SPEED)
        h.run_until(t0 + RUN_S)
        mark = h.gcs.mark()
        h.gcs.heartbeats(False)  # the shore goes silent; the boat is still heard
        h.wait_stop(StopReason.LINK_LOSS, after=mark)
        h.run_until(h.now + ACTION_S + 0.5)
        log = _only_run_log(h.stop())
    timeout = h.config.profile.failsafe.link_loss_s
    trip, late, period = _trip_t(log, StopReason.LINK_LOSS)
    beats = cols(log, "gcs_heartbeat")["t_s"]
    fault = float(beats[beats < trip][-1])
    print(f"link loss: fault → planned stop {trip - fault:.4f} s (timeout {timeout} s)")
    assert timeout <= trip - fault <= _bound(timeout, h, late, period)
    assert _was_driving(log, trip, h.config.profile.actuators.esc.neutral_us)
    _assert_brakes_and_steers(h, log, trip, steering=True)
    events = event_texts(log)
    assert any("LINK_LOSS" in t and "steering track" in t for t in events), events


@pytest.mark.parametrize(
    ("device", "name", "steering"),
    [
        ("imu", "IMU", "sonars_only"),
        ("lrf", "LRF", "track"),
        ("sonar_starboard", "starboard sonar", "centreline"),
    ],
)
def test_sensor_loss_keeps_steering_on_what_is_left(
    tmp_path: Path, device: str, name: str, steering: str
) -> None:
    with running_boat(tmp_path) as h:
        t0 = h.start_run(SPEED)
        h.run_until(t0 + RUN_S)
        mark = h.gcs.mark()
        bench = h.boat.bench
        emulator = (
            bench.sonars[Side.STARBOARD] if device == "sonar_starboard" else getattr(bench, device)
        )
        emulator.set_silent(True)
        h.wait_stop(StopReason.SENSOR_LOSS, after=mark)
        h.run_until(h.now + ACTION_S + 0.5)
        log = _only_run_log(h.stop())
    timeout = h.config.profile.failsafe.sensor_loss_s
    trip, late, period = _trip_t(log, StopReason.SENSOR_LOSS)
    if device == "sonar_starboard":
        raw = cols(log, "sonar_raw")
        samples = raw["t_s"][raw["side"] == SIDE_CODE[Side.STARBOARD]]
        recent = raw["side"][raw["t_s"] > trip - timeout]
        assert (recent == SIDE_CODE[Side.PORT]).any()  # the port sonar is still heard
    else:
        samples = cols(log, f"{device}_raw")["t_s"]
    fault = float(samples[samples < trip][-1])
    print(f"{device} loss: fault → graded stop {trip - fault:.4f} s (timeout {timeout} s)")
    assert timeout <= trip - fault <= _bound(timeout, h, late, period)
    assert _was_driving(log, trip, h.config.profile.actuators.esc.neutral_us)
    _assert_brakes_and_steers(h, log, trip, steering=True)
    events = event_texts(log)
    assert any("SENSOR_LOSS" in t and name in t and f"steering {steering}" in t for t in events), (
        events
    )
    if device == "lrf":  # braked open loop on the dead-reckoned speed
        assert any("propeller open_loop" in t for t in events), events


def test_estimator_invalid_centres_the_rudder_and_brakes(tmp_path: Path) -> None:
    with running_boat(tmp_path) as h:
        t0 = h.start_run(SPEED)
        h.run_until(t0 + RUN_S)
        mark = h.gcs.mark()
        t_fault = h.now
        for side in (Side.PORT, Side.STARBOARD):
            h.boat.sensors.set_no_echo(side, True)
        h.wait_stop(StopReason.ESTIMATOR_INVALID, after=mark, timeout_s=20.0)
        h.run_until(h.now + ACTION_S + 0.5)
        log = _only_run_log(h.stop())
    coast = h.config.profile.estimator.coast_limit_s
    trip, late, period = _trip_t(log, StopReason.ESTIMATOR_INVALID)
    dec = cols(log, "sonar_decision")
    accepted = dec["t_s"][(dec["verdict"] == "acc") & (dec["t_s"] < trip)]
    fault = float(accepted[-1])
    assert fault <= t_fault + 0.5  # the last accepted reading came before (or as) it began
    print(f"estimator invalid: last accepted → stop {trip - fault:.4f} s (coast limit {coast} s)")
    assert trip - fault <= _bound(coast, h, late, period)
    _assert_brakes_and_steers(h, log, trip, steering=False)
    # the sonars kept answering (no sensor loss): with their maximum, rejected as no echo
    raw = cols(log, "sonar_raw")
    after = (raw["t_s"] > fault + 0.5) & (raw["t_s"] < trip)
    assert after.sum() >= 2 * 6 * 2.0 and raw["no_echo"][after].all()
    assert set(dec["verdict"][(dec["t_s"] > fault) & (dec["t_s"] < trip)]) == {"noech"}


def test_tank_end_failsafe_acts_in_the_step_the_estimate_reaches_the_end(tmp_path: Path) -> None:
    # The LRF's beam slips off the model's target onto the tank's far end wall: the speed
    # filter re-anchors x on it (five consistent readings), and the model is at the end as
    # far as the boat can tell. With an ESC that cannot reverse, the stop winds the propeller
    # down at its rate limit to 0 (no astern) and keeps steering.
    with running_boat(tmp_path, reverse_allowed=False) as h:
        t0 = h.start_run(SPEED)
        h.run_until(t0 + RUN_S)
        mark = h.gcs.mark()
        t_fault = h.now
        h.boat.sensors.set_lrf_reading(h.config.tank.length_m)
        h.wait_stop(StopReason.TANK_END, after=mark)
        h.run_until(h.now + ACTION_S + 0.5)
        cfg = h.agent.pilot.failsafe_config
        log = _only_run_log(h.stop())
    trip, _, _ = _trip_t(log, StopReason.TANK_END)
    sp = cols(log, "speed")
    room = np.array(
        [tank_end_room_m(x, u, cfg) for x, u in zip(sp["x_m"], sp["u_mps"], strict=True)]
    )
    first = float(sp["t_s"][np.flatnonzero(sp["valid"] & (room <= 0.0))[0]])
    assert trip == first  # the failsafe acted in that very step
    # the re-anchoring takes five LRF readings (20 Hz, 2 % dropouts): well within a second
    assert first - t_fault < 1.0
    print(f"tank end: LRF fault → estimate at the end {first - t_fault:.3f} s, → stop 0 steps")
    neutral = h.config.profile.actuators.esc.neutral_us
    assert _was_driving(log, trip, neutral)
    _, esc = _servo_after(log, trip, trip + ACTION_S)
    assert np.min(esc) == neutral and np.all(np.diff(esc) <= 0.5)  # wound down, never astern
    assert esc[0] > neutral  # at the rps rate limit, not neutral at once


_SHORT_TANK = """
name = "short-test-tank"
description = "a 20 m stretch of the ETSIN-UPM section: a run reaches its end in 15 s"
width_m = 3.8
length_m = 20.0
depth_m = 2.2
wall_top_height_m = 0.60
start_zone_m = [0.0, 10.0]

[[rails]]
y_m = -2.10
height_m = 0.75
radius_m = 0.06

[[rails]]
y_m = 2.10
height_m = 0.75
radius_m = 0.06
"""


def test_a_run_that_reaches_the_end_of_the_tank_stops_short_of_it(tmp_path: Path) -> None:
    # The planned end of the run comes 1 m before the tank-end failsafe's limit (pilot.py): a
    # braking stop that ends with the bow short of the tank end by at least the margin.
    with running_boat(tmp_path, tank_file=_SHORT_TANK, initial=InitialCondition(4.0)) as h:
        t0 = h.start_run(0.5)
        mark = h.gcs.mark()
        h.wait_state(RunState.STOPPING, after=mark, timeout_s=60.0)
        h.wait_state(RunState.DISARMED, after=mark, timeout_s=60.0)
        log = _only_run_log(h.stop())
        truth = h.boat.truth
        assert truth is not None
    rs = cols(log, "run_state")
    assert list(rs["state"][-2:]) == [int(RunState.STOPPING), int(RunState.DISARMED)]
    assert int(rs["reason"][-1]) == int(StopReason.END_OF_RUN), event_texts(log)
    assert int(StopReason.TANK_END) not in set(rs["reason"].tolist())
    tr = truth.columns()
    bow = tr["x_m"] + h.config.profile.hull.length_pp_m / 2.0
    limit = h.config.tank.length_m - h.config.profile.failsafe.tank_end_margin_m
    assert bow.max() < limit  # at rest with the margin kept
    assert abs(tr["u_mps"][-1]) <= h.config.profile.failsafe.rest_speed_mps + 0.01  # at rest
    assert tr["x_m"][tr["t_s"] >= t0][0] < 5.0  # it started in the start zone, 4 m in
