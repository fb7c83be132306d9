"""The registry of run-log record types, and converters from the onboard domain objects.

Every record type has a stable numeric id (never reused for another meaning), a name and
fields with units and resolution (:mod:`shared.runlog.schema`). Each log's header carries the
schemas it was written with, so adding a field here (always at the end of a type) or a new
type (with a new id) never breaks reading old logs: a reader of an old log just finds no
column for the new field.

Resolution, chosen so nothing a sensor resolves is lost and the log stays small:

- raw sensor records store what the device sent, at the device's own resolution, so they
  read back bit-identical: VN-100 ASCII attitude 0.001°, magnetic field 0.0001 G,
  acceleration 0.001 m/s², rate 1e−6 rad/s (the decimals of ``$VNYMR``); sonar ranges in
  whole millimetres as received; LRF distance 1e−5 m (finer than the 1 mm of the default
  line format and the 0.1 mm of the finest LRFs a tank would use);
- times 1 µs (clock read jitter is tens of µs);
- estimates and commands 1e−6 in SI (1 µrad, 1 µm, 1 µm/s): far below their uncertainty;
  rates of rotation of the propeller 1e−4 rev/s; servo pulses 0.01 µs (the Maestro's
  quarter-µs steps are exact);
- standard deviations, diagnostics and controller internals as float32: seven significant
  digits at any scale, for values whose scale is not known in advance.

The agent adds fields to a type with :meth:`RecordRegistry.with_fields`, and new types with
:meth:`RecordRegistry.with_record`; both return a new registry for the next log.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import replace

from onboard.drivers.maestro import MaestroStats
from onboard.drivers.stats import DriverStats
from onboard.estimate.types import HeadingOffsetEstimate, SpeedEstimate
from onboard.samples import ImuSample, LrfSample, SonarSample
from shared.runlog.internal import INTERNAL_RECORDS
from shared.runlog.schema import (
    SIDE_CODE,
    SIDE_LABELS,
    FieldSpec,
    FieldType,
    RecordSchema,
    SchemaError,
    enum_labels,
)
from shared.telemetry import CommandResult, RunState, Severity, StopReason

F = FieldSpec
FIXED, INT, BOOL, F32, STR, MAP = (
    FieldType.FIXED,
    FieldType.INT,
    FieldType.BOOL,
    FieldType.F32,
    FieldType.STR,
    FieldType.MAP,
)


T_S = F("t_s", FIXED, "s", "onboard clock time the record refers to (read time for samples)", 6)

IMU_RAW = RecordSchema(
    1,
    "imu_raw",
    doc="one $VNYMR line as received (VN-100 units and resolution); body x fwd, y stbd, z down",
    fields=(
        T_S,
        F("yaw_deg", FIXED, "deg", "IMU's own yaw (magnetic: never used for heading)", 3),
        F("pitch_deg", FIXED, "deg", "IMU pitch, + bow up", 3),
        F("roll_deg", FIXED, "deg", "IMU roll, + starboard down", 3),
        F("mag_x_gauss", FIXED, "G", "magnetic field, body x", 4),
        F("mag_y_gauss", FIXED, "G", "magnetic field, body y", 4),
        F("mag_z_gauss", FIXED, "G", "magnetic field, body z", 4),
        F("acc_x_mps2", FIXED, "m/s^2", "specific force, body x", 3),
        F("acc_y_mps2", FIXED, "m/s^2", "specific force, body y", 3),
        F("acc_z_mps2", FIXED, "m/s^2", "specific force, body z (≈ −9.81 at rest)", 3),
        F("gyro_x_rad_s", FIXED, "rad/s", "angular rate p about body x", 6),
        F("gyro_y_rad_s", FIXED, "rad/s", "angular rate q about body y", 6),
        F("gyro_z_rad_s", FIXED, "rad/s", "angular rate r about body z, + turning to stbd", 6),
    ),
)

SONAR_RAW = RecordSchema(
    2,
    "sonar_raw",
    doc="one side-sonar reading as received",
    fields=(
        T_S,
        F("side", INT, "", "which sonar", labels=SIDE_LABELS),
        F("range_mm", INT, "mm", "range as the sensor reported it"),
        F("no_echo", BOOL, "", "the sensor reported its maximum: no echo, not a distance"),
    ),
)

LRF_RAW = RecordSchema(
    3,
    "lrf_raw",
    doc="one laser range finder distance, as received through the radio modem",
    fields=(T_S, F("distance_m", FIXED, "m", "LRF to the model's target, along the tank", 5)),
)

HEADING = RecordSchema(
    4,
    "heading",
    doc="heading and offset estimate (tank frame: ψ + bow to stbd, δ + to stbd)",
    fields=(
        T_S,
        F("psi_rad", FIXED, "rad", "heading ψ, + bow to starboard", 6),
        F("delta_m", FIXED, "m", "offset δ from the centreline, + to starboard", 6),
        F("r_rad_s", FIXED, "rad/s", "yaw rate, bias-corrected", 6),
        F("sd_psi_rad", F32, "rad", "standard deviation of ψ (NaN if unknown)"),
        F("sd_delta_m", F32, "m", "standard deviation of δ (NaN if unknown)"),
        F("valid", BOOL, "", "safe to steer on"),
        F("reason", STR, "", "why not valid ('' when valid)"),
        F("diagnostics", MAP, "", "estimator diagnostics (innovations, NIS, gates...)"),
    ),
)

SPEED = RecordSchema(
    5,
    "speed",
    doc="distance and speed along the tank estimate",
    fields=(
        T_S,
        F("x_m", FIXED, "m", "distance along the tank of the reference point", 6),
        F("u_mps", FIXED, "m/s", "speed along the tank", 6),
        F("valid", BOOL, "", "an LRF reading is recent enough"),
        F("reason", STR, "", "why not valid ('' when valid)"),
        F("sd_u_mps", F32, "m/s", "standard deviation of u (NaN if unknown)"),
        F("diagnostics", MAP, "", "speed filter diagnostics (accelerometer bias, LRF speed...)"),
    ),
)

CONTROL = RecordSchema(
    6,
    "control",
    doc="controller outputs, setpoints and internals of one loop step",
    fields=(
        T_S,
        F("rudder_cmd_rad", FIXED, "rad", "commanded rudder angle, + turns to starboard", 6),
        F("rps_cmd", FIXED, "1/s", "commanded propeller rate (rev/s)", 4),
        F("speed_ref_mps", FIXED, "m/s", "speed setpoint along the tank", 6),
        F("track_ref_m", FIXED, "m", "track setpoint: offset from the centreline, + stbd", 6),
        F("psi_ref_rad", FIXED, "rad", "desired heading from the track law", 6),
        F("internals", MAP, "", "controller internals (integrators, error terms, limits)"),
    ),
)

SERVO = RecordSchema(
    7,
    "servo",
    doc="pulses handed to the servo controller",
    fields=(
        T_S,
        F("rudder_us", FIXED, "us", "rudder servo pulse", 2),
        F("esc_us", FIXED, "us", "ESC pulse", 2),
    ),
)

RUN_STATE = RecordSchema(
    8,
    "run_state",
    doc="a change of the run state machine",
    fields=(
        T_S,
        F("state", INT, "", "new state", labels=enum_labels(RunState)),
        F("reason", INT, "", "why the last run stopped", labels=enum_labels(StopReason)),
        F("failsafe", BOOL, "", "a failsafe is active"),
    ),
)

EVENT = RecordSchema(
    9,
    "event",
    doc="an event worth a human's attention",
    fields=(
        T_S,
        F("severity", INT, "", "MAV_SEVERITY", labels=enum_labels(Severity)),
        F("source", STR, "", "what raised it (driver, estimator, failsafe, link...)"),
        F("text", STR, "", "what happened"),
    ),
)

LOOP_TIMING = RecordSchema(
    10,
    "loop_timing",
    doc="the fixed-rate loop's own timing, one per step",
    fields=(
        T_S,
        F("step_s", FIXED, "s", "compute time of the step", 6),
        F("period_s", FIXED, "s", "time since the previous step started", 6),
        F("overruns", INT, "", "steps so far that overran their period"),
    ),
)

LINK_STATS = RecordSchema(
    11,
    "link_stats",
    doc="link counters (cumulative) and the radio's own report (-1 when unknown)",
    fields=(
        T_S,
        F("rx_frames", INT, "", "MAVLink frames received and accepted"),
        F("tx_frames", INT, "", "MAVLink frames sent"),
        F("rx_bytes", INT, "B", "bytes received"),
        F("tx_bytes", INT, "B", "bytes sent"),
        F("rx_bad_crc", INT, "", "frames refused for a bad CRC"),
        F("rx_bad_signature", INT, "", "frames refused for a missing or bad signature"),
        F("rx_lost", INT, "", "frames lost (gaps in the sequence numbers)"),
        F("rssi", INT, "", "radio: local RSSI"),
        F("remote_rssi", INT, "", "radio: remote RSSI"),
        F("noise", INT, "", "radio: local noise"),
        F("remote_noise", INT, "", "radio: remote noise"),
        F("tx_buffer_pct", INT, "%", "radio: free transmit buffer"),
        F("extra", MAP, "", "anything else the link counts"),
    ),
)

DRIVER_STATS = RecordSchema(
    12,
    "driver_stats",
    doc="one device driver's counters (cumulative), about once a second",
    fields=(
        T_S,
        F("device", STR, "", "imu, sonar_port, sonar_starboard, lrf, maestro"),
        F("connected", BOOL, "", "the port is open"),
        F("bytes", INT, "B", "bytes read (written, for the servo controller)"),
        F("good", INT, "", "frames parsed (pairs written, for the servo controller)"),
        F("bad", INT, "", "frames dropped, all kinds"),
        F("stray_bytes", INT, "B", "bytes outside any frame"),
        F("dropped", INT, "", "samples dropped by a full queue (superseded pairs)"),
        F("reconnects", INT, "", "times the port came back"),
        F("bad_by_kind", MAP, "", "frames dropped, per kind"),
    ),
)

COMMAND = RecordSchema(
    13,
    "command",
    doc="a command or parameter change received from the shore, and the boat's answer",
    fields=(
        T_S,
        F("command", STR, "", "arm, start, disarm, abort, speed, track, param:<NAME>..."),
        F("value", FieldType.F64, "", "its value (NaN when it has none)"),
        F("result", INT, "", "COMMAND_ACK result", labels=enum_labels(CommandResult)),
        F("detail", INT, "", "command-specific detail (pre-arm failure flags for arm)"),
    ),
)

DEFAULT_RECORDS: tuple[RecordSchema, ...] = (
    IMU_RAW,
    SONAR_RAW,
    LRF_RAW,
    HEADING,
    SPEED,
    CONTROL,
    SERVO,
    RUN_STATE,
    EVENT,
    LOOP_TIMING,
    LINK_STATS,
    DRIVER_STATS,
    COMMAND,
    *INTERNAL_RECORDS,
)


class RecordRegistry:
    """A set of record types for one log: unique ids and names, the writer's own types
    (``log_gap``, ``log_end``) always included. Immutable: the ``with_*`` methods return a
    new registry."""

    def __init__(self, schemas: Iterable[RecordSchema]) -> None:
        by_name: dict[str, RecordSchema] = {}
        by_id: dict[int, RecordSchema] = {}
        for s in schemas:
            if s.name in by_name:
                raise SchemaError(f"record type {s.name!r} is defined twice")
            if s.id in by_id:
                raise SchemaError(
                    f"record types {by_id[s.id].name!r} and {s.name!r} share the id {s.id}"
                )
            by_name[s.name] = s
            by_id[s.id] = s
        for internal in INTERNAL_RECORDS:
            if by_name.get(internal.name) != internal:
                raise SchemaError(f"the registry must include the writer's {internal.name!r}")
        self._by_name = by_name

    def __getitem__(self, name: str) -> RecordSchema:
        try:
            return self._by_name[name]
        except KeyError:
            known = ", ".join(self._by_name)
            raise KeyError(f"no record type {name!r} (known: {known})") from None

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __iter__(self) -> Iterator[RecordSchema]:
        return iter(self._by_name.values())

    def __len__(self) -> int:
        return len(self._by_name)

    def with_record(self, schema: RecordSchema) -> RecordRegistry:
        """A registry with one more record type (it needs a new id and name)."""
        return RecordRegistry([*self, schema])

    def with_fields(self, name: str, *fields: FieldSpec) -> RecordRegistry:
        """A registry in which record type ``name`` has these fields appended."""
        old = self[name]
        new = replace(old, fields=(*old.fields, *fields))
        return RecordRegistry(new if s.name == name else s for s in self)


DEFAULT_REGISTRY = RecordRegistry(DEFAULT_RECORDS)


# --- converters from the domain objects -------------------------------------------------------


def imu_raw(s: ImuSample) -> tuple[object, ...]:
    """An IMU sample back in the units of its line (degrees for the attitude)."""
    return (
        s.t_s,
        math.degrees(s.yaw_rad),
        math.degrees(s.pitch_rad),
        math.degrees(s.roll_rad),
        *s.mag_gauss,
        *s.accel_mps2,
        *s.gyro_rad_s,
    )


def sonar_raw(s: SonarSample) -> tuple[object, ...]:
    """A sonar sample in whole millimetres, as received."""
    return (s.t_s, SIDE_CODE[s.side], round(s.range_m * 1000.0), s.no_echo)


def lrf_raw(s: LrfSample) -> tuple[object, ...]:
    return (s.t_s, s.distance_m)


def heading(e: HeadingOffsetEstimate) -> tuple[object, ...]:
    return (
        e.t_s,
        e.psi_rad,
        e.delta_m,
        e.r_rad_s,
        e.sd_psi_rad,
        e.sd_delta_m,
        e.valid,
        e.reason,
        dict(e.diagnostics),
    )


def speed(e: SpeedEstimate) -> tuple[object, ...]:
    return (e.t_s, e.x_m, e.u_mps, e.valid, e.reason, e.sd_u_mps, dict(e.diagnostics))


def driver_stats(t_s: float, stats: DriverStats | MaestroStats) -> tuple[object, ...]:
    """A ``driver_stats`` record from a driver's counters (input driver or servo driver).

    For the servo controller ``bytes`` counts bytes written, ``good`` pairs written,
    ``bad`` write stalls plus read-back timeouts, ``dropped`` superseded pairs, and
    ``bad_by_kind`` holds ``write_stalls``, ``readback_timeouts`` and ``error_bits_seen``.
    """
    if isinstance(stats, MaestroStats):
        kinds = {
            "write_stalls": float(stats.write_stalls),
            "readback_timeouts": float(stats.readback_timeouts),
            "error_bits_seen": float(stats.error_bits_seen),
        }
        return (
            t_s,
            stats.name,
            stats.connected,
            stats.bytes_written,
            stats.sent,
            stats.write_stalls + stats.readback_timeouts,
            0,
            stats.superseded,
            stats.reconnects,
            kinds,
        )
    return (
        t_s,
        stats.name,
        stats.connected,
        stats.bytes_read,
        stats.good_frames,
        stats.bad_frames_total,
        stats.stray_bytes,
        stats.dropped_samples,
        stats.reconnects,
        {k: float(v) for k, v in stats.bad_frames.items()},
    )


Loggable = ImuSample | SonarSample | LrfSample | HeadingOffsetEstimate | SpeedEstimate


def record_of(obj: Loggable) -> tuple[str, tuple[object, ...]]:
    """The record type name and values of a sample or estimate.

    Raises:
        TypeError: ``obj`` is none of the types this module converts.
    """
    if isinstance(obj, ImuSample):
        return IMU_RAW.name, imu_raw(obj)
    if isinstance(obj, SonarSample):
        return SONAR_RAW.name, sonar_raw(obj)
    if isinstance(obj, LrfSample):
        return LRF_RAW.name, lrf_raw(obj)
    if isinstance(obj, HeadingOffsetEstimate):
        return HEADING.name, heading(obj)
    if isinstance(obj, SpeedEstimate):
        return SPEED.name, speed(obj)
    raise TypeError(
        f"cannot log a {type(obj).__name__} directly (allowed: ImuSample, SonarSample, "
        "LrfSample, HeadingOffsetEstimate, SpeedEstimate; others via write(name, ...))"
    )
