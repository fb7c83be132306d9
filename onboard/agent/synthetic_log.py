"""A run as the agent would log it and send it, without running the agent (tests, benchmarks).

:func:`agent_steps` takes the synthetic run of :mod:`onboard.runlog.synthetic` (raw samples
at the sensors' rates, a 50 Hz loop's estimates and commands, counters, state changes) and
adds what the agent's own registry has (:mod:`onboard.agent.records`): the estimator's
verdict on each sonar reading (``sonar_decision``: no-echo readings refused, a seeded 5 %
refused by the gate, the rest used) and each step's lateness (``loop_timing.late_s``).
:func:`write_agent_log` writes it through the real writer with the agent's registry and
metadata shaped like the agent's (model profile, tank, run settings, boot UTC).

:func:`live_stream` is what a shore would have received of that run over the radio: the
values of :mod:`shared.telemetry` at the link's default rates (docs/LINK.md: ATTITUDE and
LOCAL_POSITION_NED 10 Hz, DISTANCE_SENSOR, SERVO_OUTPUT_RAW and NAV_CONTROLLER_OUTPUT 5 Hz,
NAMED_VALUE_FLOAT 0.5 Hz per name, HEARTBEAT, SYS_STATUS and RADIO_STATUS 1 Hz, a
STATUSTEXT per event), each with its arrival time, and a seeded fraction of the frames
lost. The motion is the synthetic run's: plausible, not a simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from onboard.agent.records import AGENT_REGISTRY
from onboard.clock import SteppedClock
from onboard.estimate.verdicts import Verdict
from onboard.runlog.synthetic import LOOP_HZ, Step, synthetic_run
from onboard.runlog.writer import RunLogWriter
from shared.config import ModelProfile, Tank
from shared.runlog.schema import SIDE_LABELS
from shared.sonar_geometry import Side
from shared.telemetry import (
    Attitude,
    Health,
    Heartbeat,
    NamedValue,
    RadioStatus,
    RunState,
    ServoOutputs,
    Severity,
    SonarRange,
    SonarVerdict,
    StatusText,
    StopReason,
    Subsystem,
    TankPosition,
    TrackStatus,
)

#: Share of sonar readings the synthetic estimator refuses at its gate (assumption: a calm
#: run's few percent, docs/SCENARIOS.md sonar_rejected_pct).
GATE_REJECT_P = 0.05
_SIDES = {v: Side(v) for v in SIDE_LABELS.values()}


def agent_steps(duration_s: float, seed: int, t0_s: float = 1000.0) -> list[Step]:
    """The synthetic run with the agent's own records added (see the module doc)."""
    rng = np.random.default_rng(seed + 1)
    out: list[Step] = []
    for step in synthetic_run(duration_s, seed, t0_s):
        recs: list[tuple[str, tuple[object, ...]]] = []
        for name, values in step.records:
            if name == "loop_timing":
                recs.append((name, (*values, abs(float(rng.normal(2e-4, 5e-5))))))
                continue
            recs.append((name, values))
            if name == "sonar_raw":
                t, side, mm, no_echo = values
                if no_echo:
                    verdict, innov, sd = Verdict.NO_ECHO, math.nan, math.nan
                else:
                    sd = 0.004
                    innov = float(rng.normal(0.0, sd))
                    verdict = Verdict.GATE if rng.random() < GATE_REJECT_P else Verdict.ACCEPTED
                recs.append(("sonar_decision", (t, side, mm, verdict.value, innov, sd)))
        out.append(Step(step.t_s, tuple(recs)))
    return out


def agent_metadata(
    profile: ModelProfile,
    tank: Tank,
    *,
    boot_utc_s: float,
    speed_setpoint_mps: float = 1.2,
    track_offset_m: float = 0.0,
    run_end_x_m: float = 90.0,
) -> dict[str, Any]:
    """Header metadata shaped like the agent's (onboard.agent.agent.Agent._metadata)."""
    return {
        "model": profile,
        "tank": tank,
        "boot_utc_s": boot_utc_s,
        "agent": {"config": "synthetic", "loop_rate_hz": LOOP_HZ, "clock_speedup": 1.0},
        "run": {
            "speed_setpoint_mps": speed_setpoint_mps,
            "track_offset_m": track_offset_m,
            "run_end_x_m": run_end_x_m,
        },
    }


def write_agent_log(
    path: str | Path, steps: list[Step], metadata: Mapping[str, object], *, log_id: int = 1
) -> Path:
    """Write the steps through the real writer with the agent's registry, clock stepping.
    The header's clock takes the machine's UTC at the first step (read it back for the
    boat's boot UTC: ``read_run_log(path).header.clock.boot_utc_s``)."""
    clock = SteppedClock(steps[0].t_s)
    w = RunLogWriter(
        path, clock, AGENT_REGISTRY, metadata=metadata, log_id=log_id, max_queued_blocks=10**6
    )
    for step in steps:
        clock.set(step.t_s)
        for name, values in step.records:
            w.write(name, *values)
    clock.set(steps[-1].t_s + 0.02)
    w.close()
    return Path(path)


@dataclass(frozen=True, slots=True)
class Arrival:
    """One value as a shore receives it (the shore's LiveSample shape)."""

    value: object
    boat_t_s: float | None
    recv_utc_s: float
    utc_s: float | None


@dataclass(frozen=True)
class LiveRun:
    """What the shore received, and how many frames the radio lost."""

    arrivals: list[Arrival]
    sent: int
    lost: int


def _nums(values: tuple[object, ...]) -> list[float]:
    """A record's values as floats (NaN for text and maps)."""
    return [float(x) if isinstance(x, (int, float)) else math.nan for x in values]


def _every(period_s: float, t: float, last: dict[str, float], key: str) -> bool:
    if t - last.get(key, -math.inf) >= period_s - 1e-9:
        last[key] = t
        return True
    return False


def live_stream(
    steps: list[Step],
    boot_utc_s: float,
    *,
    loss: float,
    seed: int,
    latency_s: float = 0.03,
    timesync: bool = True,
) -> LiveRun:
    """What the shore receives of the run (see the module doc): a seeded ``loss`` fraction
    of the frames never arrives; the rest arrive ``latency_s`` (± a few ms) after the boat
    sent them. ``utc_s`` is the boat time in UTC when ``timesync`` (TIMESYNC known)."""
    if not 0.0 <= loss < 1.0:
        raise ValueError(f"loss must be in [0, 1), got {loss}")
    rng = np.random.default_rng(seed)
    out: list[Arrival] = []
    sent = lost = 0
    last: dict[str, float] = {}
    state, reason, imu = RunState.DISARMED, StopReason.NONE, (0.0, 0.0, 0.0, 0.0)
    pending_sonar: dict[str, tuple[float, int, int, str]] = {}

    def send(value: object, t: float, boat_t: float | None) -> None:
        nonlocal sent, lost
        sent += 1
        if rng.random() < loss:
            lost += 1
            return
        recv = boot_utc_s + t + latency_s + abs(float(rng.normal(0.0, 0.003)))
        utc = boot_utc_s + boat_t if (timesync and boat_t is not None) else None
        out.append(Arrival(value, boat_t, recv, utc))

    for step in steps:
        t = step.t_s
        ms_t = round(t * 1000.0) / 1000.0  # MAVLink carries whole milliseconds
        control = heading = speed = servo = None
        for name, values in step.records:
            v = _nums(values)
            if name == "imu_raw":
                imu = (math.radians(v[3]), math.radians(v[2]), v[10], v[11])
            elif name == "sonar_decision":
                side = SIDE_LABELS[int(v[1])]
                pending_sonar[side] = (v[0], int(v[2]), int(v[1]), str(values[3]))
            elif name == "heading":
                heading = v
            elif name == "speed":
                speed = v
            elif name == "control":
                control = v
            elif name == "servo":
                servo = v
            elif name == "run_state":
                state, reason = RunState(int(v[1])), StopReason(int(v[2]))
                send(Heartbeat(state, reason, bool(v[3])), t, None)
            elif name == "event":
                send(StatusText(Severity(int(v[1])), str(values[3])), t, None)
        if heading is None or speed is None or control is None or servo is None:
            continue
        psi, delta, r = heading[1], heading[2], heading[3]
        x, u = speed[1], speed[2]
        if _every(0.1, t, last, "att"):
            roll, pitch, p, q = imu
            send(Attitude(ms_t, roll, pitch, psi, p, q, r), t, ms_t)
        if _every(0.1, t, last, "pos"):
            send(TankPosition(ms_t, x, delta, u), t, ms_t)
        if _every(0.2, t, last, "sonar"):
            for side, (ts, mm, _, verdict) in sorted(pending_sonar.items()):
                accepted = verdict == Verdict.ACCEPTED.value
                code = SonarVerdict.ACCEPTED if accepted else SonarVerdict.REJECTED
                ts_ms = round(ts * 1000.0) / 1000.0
                cm = round(mm / 10.0) / 100.0  # DISTANCE_SENSOR carries whole centimetres
                send(SonarRange(ts_ms, _SIDES[side], cm, 0.3, 5.0, code), t, ts_ms)
            pending_sonar.clear()
        if _every(0.2, t, last, "servo"):
            send(ServoOutputs(ms_t, (round(servo[1]), round(servo[2]))), t, ms_t)
        if _every(0.2, t, last, "track") and state is RunState.RUNNING:
            speed_error = control[3] - u
            send(TrackStatus(delta - control[4], psi, control[5], speed_error, 90.0 - x), t, None)
        if _every(2.0, t, last, "named"):
            send(NamedValue(ms_t, "rudder", control[1]), t, ms_t)
            send(NamedValue(ms_t, "rps", control[2]), t, ms_t)
            send(NamedValue(ms_t, "loop_ms", 0.4), t, ms_t)
        if _every(1.0, t, last, "hb"):
            send(Heartbeat(state, reason, False), t, None)
            bits = Subsystem.GYRO | Subsystem.ACCEL | Subsystem.LRF | Subsystem.ESTIMATOR
            send(Health(bits, bits, 0.02), t, None)
            send(RadioStatus(180, 175, 95, 40, 42, 0, 0), t, None)
    return LiveRun(out, sent, lost)
