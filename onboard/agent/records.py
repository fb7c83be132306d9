"""The run-log record types the agent adds to the default registry (docs/RUNLOG.md).

- ``loop_timing`` gains ``late_s``: how late the step started after its deadline, so the
  time a failsafe took to act can be judged against the loop's own measured lateness.
- ``sonar_decision`` (id 100): what the estimator made of each sonar reading (the verdict
  DISTANCE_SENSOR's quality flag summarises), with the innovation when it reached the gate.
- ``loop_stats`` (id 101): the rolling loop statistics once a second (what the telemetry
  reports as ``loop_ms``, ``jitter_ms`` and the SYS_STATUS load).
- ``gcs_heartbeat`` (id 102): the arrival of each signed shore heartbeat the link accepted
  (t_s = its arrival on the onboard clock): what the link-loss failsafe watches.

Ids 100–199 are the agent's; like every record id they are permanent.
"""

from __future__ import annotations

from onboard.estimate.verdicts import SonarDecision
from onboard.runlog.records import DEFAULT_REGISTRY, RecordRegistry
from shared.runlog.schema import SIDE_CODE, SIDE_LABELS, FieldSpec, FieldType, RecordSchema

F = FieldSpec
_T = F("t_s", FieldType.FIXED, "s", "onboard clock time the record refers to", 6)

LATE_S = F(
    "late_s",
    FieldType.FIXED,
    "s",
    "the step's start minus its deadline t0 + k·T (≥ 0): the period jitter",
    6,
)

SONAR_DECISION = RecordSchema(
    100,
    "sonar_decision",
    doc="the estimator's verdict on one sonar reading (t_s = the reading's time)",
    fields=(
        _T,
        F("side", FieldType.INT, "", "which sonar", labels=SIDE_LABELS),
        F("range_mm", FieldType.INT, "mm", "the range as received"),
        F("verdict", FieldType.STR, "", "onboard.estimate.verdicts.Verdict code (acc, gate...)"),
        F("innovation_m", FieldType.F32, "m", "z − h(x̂) at the χ² gate (NaN if not gated)"),
        F("innovation_sd_m", FieldType.F32, "m", "√S of that innovation (NaN if not gated)"),
    ),
)

LOOP_STATS = RecordSchema(
    101,
    "loop_stats",
    doc="rolling statistics of the fixed-rate loop over its window (about 10 s)",
    fields=(
        _T,
        F("step_mean_s", FieldType.FIXED, "s", "mean compute time of a step", 6),
        F("step_p99_s", FieldType.FIXED, "s", "99th percentile of the compute time", 6),
        F("step_max_s", FieldType.FIXED, "s", "largest compute time", 6),
        F("late_mean_s", FieldType.FIXED, "s", "mean lateness after the deadline", 6),
        F("late_p99_s", FieldType.FIXED, "s", "99th percentile of the lateness", 6),
        F("late_max_s", FieldType.FIXED, "s", "largest lateness", 6),
        F("load", FieldType.F32, "", "mean compute time / period"),
        F("steps", FieldType.INT, "", "steps since the agent started"),
        F("overruns", FieldType.INT, "", "steps that ended after the next deadline"),
        F("skipped", FieldType.INT, "", "deadlines skipped after overruns"),
    ),
)

GCS_HEARTBEAT = RecordSchema(
    102,
    "gcs_heartbeat",
    doc="a signed shore heartbeat arrived (t_s = its arrival, the link-loss failsafe's clock)",
    fields=(_T,),
)

AGENT_REGISTRY: RecordRegistry = (
    DEFAULT_REGISTRY.with_fields("loop_timing", LATE_S)
    .with_record(SONAR_DECISION)
    .with_record(LOOP_STATS)
    .with_record(GCS_HEARTBEAT)
)
"""The record types of every run log the agent writes."""


def sonar_decision(d: SonarDecision) -> tuple[object, ...]:
    """A ``sonar_decision`` record (range in whole millimetres, as received)."""
    return (
        d.t_s,
        SIDE_CODE[d.side],
        round(d.range_m * 1000.0),
        d.verdict.value,
        d.innovation_m,
        d.innovation_sd_m,
    )
