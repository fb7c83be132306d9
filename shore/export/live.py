"""Live telemetry as it arrived, turned into tables (the ``live`` stage of a run archive).

The shore's link endpoint hands over each decoded value (a :mod:`shared.telemetry`
dataclass) with the time it arrived on the shore's clock and, where the value carries one,
its boat time: anything with those attributes is a :class:`LiveSample` (the link's
``Received`` is one). Each kind of value becomes one table, named ``live_<kind>``; every
live table starts with three columns:

- ``t_s`` [s]: boat time (seconds since the boat's boot, the run log's clock); NaN for
  values that carry none (heartbeats, status texts, SYS_STATUS, NAV_CONTROLLER_OUTPUT);
- ``recv_utc_s`` [s]: when the value arrived at the shore (POSIX UTC);
- ``utc_s`` [s]: the boat time mapped to UTC with TIMESYNC (NaN while unknown).

NAMED_VALUE_FLOAT values become one table per name (``live_named_<name>``), so each has its
own unit (from :data:`shared.protocol.mapping.NAMED_VALUES`). Values that are not telemetry
of the run (parameters, log transfer, TIMESYNC, command answers) are counted, not kept.

A value the link delivered twice (same kind, boat time and key) is kept once, at its first
arrival.
"""

from __future__ import annotations

import math
import re
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from shared.protocol.mapping import NAMED_VALUES
from shared.runlog.schema import SIDE_CODE, SIDE_LABELS, enum_labels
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
    TankPosition,
    TrackStatus,
)
from shore.export.tables import Column, Table


class LiveSample(Protocol):
    """One value as the shore received it (the link's ``Received`` has these)."""

    @property
    def value(self) -> object: ...
    @property
    def boat_t_s(self) -> float | None: ...
    @property
    def recv_utc_s(self) -> float: ...
    @property
    def utc_s(self) -> float | None: ...


@dataclass(frozen=True, slots=True)
class LiveValue:
    """A plain :class:`LiveSample` (for replays and tests)."""

    value: object
    boat_t_s: float | None
    recv_utc_s: float
    utc_s: float | None = None


LIVE_PREFIX = "live_"
NAMED_PREFIX = "live_named_"


@dataclass(frozen=True)
class _Field:
    """How one attribute of a value becomes a column."""

    name: str
    unit: str
    doc: str
    get: Callable[[Any], object]
    kind: str = "f"  # f: float, i: int, b: bool, s: text
    labels: Mapping[int, str] | None = None


@dataclass(frozen=True)
class _Kind:
    """One kind of live value: its table and the columns taken from it."""

    table: str
    doc: str
    fields: tuple[_Field, ...]
    key: Callable[[Any], object] | None = None  # what tells two values of one boat time apart


def _attr(name: str) -> Callable[[Any], object]:
    return lambda v: getattr(v, name)


def _f(
    name: str, unit: str, doc: str, kind: str = "f", labels: Mapping[int, str] | None = None
) -> _Field:
    return _Field(name, unit, doc, _attr(name), kind, labels)


_KINDS: dict[type, _Kind] = {
    Heartbeat: _Kind(
        "live_heartbeat",
        "the boat's HEARTBEAT: run state and why the last run stopped (1 Hz and on change)",
        (
            _Field(
                "run_state", "", "run state", lambda v: int(v.run_state), "i", enum_labels(RunState)
            ),
            _Field(
                "stop_reason",
                "",
                "why the last run stopped",
                lambda v: int(v.stop_reason),
                "i",
                enum_labels(StopReason),
            ),
            _f("failsafe_active", "", "a failsafe is active", "b"),
        ),
    ),
    Attitude: _Kind(
        "live_attitude",
        "ATTITUDE: the IMU's roll and pitch, the estimated heading ψ and yaw rate",
        (
            _f("roll_rad", "rad", "roll φ, + starboard down (IMU)"),
            _f("pitch_rad", "rad", "pitch θ, + bow up (IMU)"),
            _f("yaw_rad", "rad", "estimated heading ψ, + bow to starboard (never the compass)"),
            _f("roll_rate_rad_s", "rad/s", "roll rate p (gyro)"),
            _f("pitch_rate_rad_s", "rad/s", "pitch rate q (gyro)"),
            _f("yaw_rate_rad_s", "rad/s", "estimated yaw rate r, + turning to starboard"),
        ),
    ),
    TankPosition: _Kind(
        "live_tank_position",
        "LOCAL_POSITION_NED: where the model is in the tank (estimates)",
        (
            _f("x_m", "m", "distance along the tank from the LRF end"),
            _f("delta_m", "m", "offset δ from the centreline, + to starboard"),
            _f("speed_mps", "m/s", "speed along the tank"),
            _f("lateral_speed_mps", "m/s", "lateral speed, + to starboard"),
        ),
    ),
    SonarRange: _Kind(
        "live_sonar_range",
        "DISTANCE_SENSOR: one side-sonar reading (cm resolution) and the estimator's verdict",
        (
            _Field("side", "", "which sonar", lambda v: SIDE_CODE[v.side], "i", SIDE_LABELS),
            _f("range_m", "m", "range as the sensor reported it"),
            _f("min_range_m", "m", "the sensor's shortest range"),
            _f("max_range_m", "m", "the sensor's maximum (also its no-echo value)"),
            _Field(
                "verdict",
                "",
                "used (accepted), rejected, or not judged",
                lambda v: int(v.verdict),
                "i",
                enum_labels(SonarVerdict),
            ),
        ),
        key=lambda v: v.side,
    ),
    TrackStatus: _Kind(
        "live_track_status",
        "NAV_CONTROLLER_OUTPUT: the track controller's errors (no boat time on the wire)",
        (
            _f("track_error_m", "m", "δ − δ_ref, + when starboard of the track"),
            _f("heading_rad", "rad", "estimated heading ψ"),
            _f("desired_heading_rad", "rad", "heading the track law asks for"),
            _f("speed_error_mps", "m/s", "speed setpoint minus estimated speed"),
            _f("distance_to_end_m", "m", "distance left to the end of the run"),
        ),
    ),
    Health: _Kind(
        "live_health",
        "SYS_STATUS: subsystems present and healthy, loop load, link errors",
        (
            _Field(
                "present",
                "",
                "shared.telemetry.Subsystem bits present",
                lambda v: int(v.present),
                "i",
            ),
            _Field(
                "healthy",
                "",
                "shared.telemetry.Subsystem bits healthy",
                lambda v: int(v.healthy),
                "i",
            ),
            _f("loop_load", "", "fraction of the loop period spent computing (0–1)"),
            _f("battery_v", "V", "battery voltage (NaN: not measured)"),
            _f("battery_a", "A", "battery current (NaN: not measured)"),
            _f("battery_remaining_pct", "%", "battery left (−1: unknown)", "i"),
            _f("link_drop_rate", "", "fraction of link frames the boat lost (0–1)"),
            _f("link_errors", "", "frames the boat refused (bad CRC or signature)", "i"),
            _Field("bad_frames_imu", "", "IMU driver's bad frames", lambda v: v.bad_frames[0], "i"),
            _Field(
                "bad_frames_sonar_port",
                "",
                "port sonar's bad frames",
                lambda v: v.bad_frames[1],
                "i",
            ),
            _Field(
                "bad_frames_sonar_starboard",
                "",
                "starboard sonar's bad frames",
                lambda v: v.bad_frames[2],
                "i",
            ),
            _Field("bad_frames_lrf", "", "LRF driver's bad frames", lambda v: v.bad_frames[3], "i"),
        ),
    ),
    StatusText: _Kind(
        "live_status_text",
        "STATUSTEXT: an event worth a human's attention, as the operator saw it",
        (
            _Field(
                "severity",
                "",
                "MAV_SEVERITY",
                lambda v: int(v.severity),
                "i",
                enum_labels(Severity),
            ),
            _f("text", "", "what happened", "s"),
        ),
    ),
    RadioStatus: _Kind(
        "live_radio_status",
        "RADIO_STATUS: the telemetry radio's own report of the air link",
        (
            _f("rssi", "", "local RSSI (radio units)", "i"),
            _f("remote_rssi", "", "remote RSSI (radio units)", "i"),
            _f("tx_buffer_pct", "%", "free transmit buffer", "i"),
            _f("noise", "", "local noise (radio units)", "i"),
            _f("remote_noise", "", "remote noise (radio units)", "i"),
            _f("rx_errors", "", "receive errors (count)", "i"),
            _f("fixed", "", "packets corrected by error correction (count)", "i"),
        ),
    ),
}

_UNIT_IN_DOC = re.compile(r"\(([^()]*)\)\s*$")
_DIMENSIONLESS = {"1", "count", ""}


def named_value_unit(name: str) -> tuple[str, str]:
    """The unit and meaning of a NAMED_VALUE_FLOAT name, from the link's own table."""
    doc = NAMED_VALUES.get(name)
    if doc is None:
        return "", "a named value the link's table does not list"
    m = _UNIT_IN_DOC.search(doc)
    unit = m.group(1).strip() if m else ""
    return ("" if unit in _DIMENSIONLESS else unit), doc


def _time_columns(t: Sequence[float], recv: Sequence[float], utc: Sequence[float]) -> list[Column]:
    return [
        Column(
            "t_s",
            "s",
            "boat time: seconds since the boat's boot (the run log's clock)",
            np.asarray(t, float),
        ),
        Column("recv_utc_s", "s", "arrival at the shore (POSIX UTC)", np.asarray(recv, float)),
        Column(
            "utc_s",
            "s",
            "boat time mapped to UTC with TIMESYNC (NaN: not known)",
            np.asarray(utc, float),
        ),
    ]


def _num(x: float | None) -> float:
    return math.nan if x is None else float(x)


def _boat_time(s: LiveSample) -> float:
    t = getattr(s.value, "time_boot_s", None)
    return _num(t if t is not None else s.boat_t_s)


def _array(values: list[object], kind: str) -> np.ndarray[Any, Any]:
    if kind == "f":
        return np.asarray(values, dtype=np.float64)
    if kind == "i":
        return np.asarray(values, dtype=np.int64)
    if kind == "b":
        return np.asarray(values, dtype=np.bool_)
    return np.asarray(values, dtype=object)


def _kind_table(kind: _Kind, samples: list[LiveSample]) -> Table:
    cols = _time_columns(
        [_boat_time(s) for s in samples],
        [s.recv_utc_s for s in samples],
        [_num(s.utc_s) for s in samples],
    )
    for f in kind.fields:
        cols.append(
            Column(
                f.name,
                f.unit,
                f.doc,
                _array([f.get(s.value) for s in samples], f.kind),
                dict(f.labels or {}),
            )
        )
    return Table.of(kind.table, kind.doc, cols, "live")


def _servo_table(samples: list[LiveSample]) -> Table:
    n = max(
        (len(s.value.pulses_us) for s in samples if isinstance(s.value, ServoOutputs)), default=0
    )
    cols = _time_columns(
        [_boat_time(s) for s in samples],
        [s.recv_utc_s for s in samples],
        [_num(s.utc_s) for s in samples],
    )
    for ch in range(n):
        pulses = [
            s.value.pulses_us[ch]
            if isinstance(s.value, ServoOutputs) and ch < len(s.value.pulses_us)
            else 0
            for s in samples
        ]
        cols.append(
            Column(
                f"pulse_ch{ch}_us",
                "us",
                f"pulse on servo channel {ch} (0: unused)",
                np.asarray(pulses, np.int64),
            )
        )
    return Table.of(
        "live_servo_outputs", "SERVO_OUTPUT_RAW: pulses sent to the servo controller", cols, "live"
    )


def _named_table(name: str, samples: list[LiveSample]) -> Table:
    unit, doc = named_value_unit(name)
    cols = _time_columns(
        [_boat_time(s) for s in samples],
        [s.recv_utc_s for s in samples],
        [_num(s.utc_s) for s in samples],
    )
    vals = [float(s.value.value) for s in samples if isinstance(s.value, NamedValue)]
    cols.append(Column("value", unit, doc, np.asarray(vals, np.float64)))
    return Table.of(NAMED_PREFIX + name, f"NAMED_VALUE_FLOAT {name!r}: {doc}", cols, "live")


def _dedupe(samples: list[LiveSample], key: Callable[[Any], object] | None) -> list[LiveSample]:
    """Keep the first arrival of each (boat time, key); values without a boat time all stay."""
    out: list[LiveSample] = []
    seen: set[tuple[float, object]] = set()
    for s in sorted(samples, key=lambda s: s.recv_utc_s):
        t = _boat_time(s)
        if math.isfinite(t):
            k = (t, key(s.value) if key is not None else None)
            if k in seen:
                continue
            seen.add(k)
        out.append(s)
    return out


@dataclass(frozen=True)
class LiveTables:
    """The tables built from a stream of live values, and what was not kept."""

    tables: dict[str, Table]
    ignored: dict[str, int]
    duplicates: int
    received: int


def live_tables(samples: Iterable[LiveSample]) -> LiveTables:
    """Group the values by kind and build one table per kind (see the module doc)."""
    by_kind: dict[type, list[LiveSample]] = defaultdict(list)
    named: dict[str, list[LiveSample]] = defaultdict(list)
    ignored: Counter[str] = Counter()
    received = 0
    for s in samples:
        received += 1
        v = s.value
        if isinstance(v, NamedValue):
            named[v.name].append(s)
        elif type(v) in _KINDS or isinstance(v, ServoOutputs):
            by_kind[type(v)].append(s)
        else:
            ignored[type(v).__name__] += 1
    tables: dict[str, Table] = {}
    kept = 0
    for cls, kind in _KINDS.items():
        if cls in by_kind:
            rows = _dedupe(by_kind[cls], kind.key)
            kept += len(rows)
            tables[kind.table] = _kind_table(kind, rows)
    if ServoOutputs in by_kind:
        rows = _dedupe(by_kind[ServoOutputs], None)
        kept += len(rows)
        tables["live_servo_outputs"] = _servo_table(rows)
    for name in sorted(named):
        rows = _dedupe(named[name], None)
        kept += len(rows)
        tables[NAMED_PREFIX + name] = _named_table(name, rows)
    handled = received - sum(ignored.values())
    return LiveTables(tables, dict(ignored), handled - kept, received)


def value_kinds() -> tuple[str, ...]:
    """The shared.telemetry types that become live tables."""
    return (*(c.__name__ for c in _KINDS), ServoOutputs.__name__, NamedValue.__name__)
