"""The labels of enum-valued ``int`` fields, shared by the run log and the shore's archive."""

from __future__ import annotations

from shared.runlog.schema import SIDE_CODE, SIDE_LABELS, enum_labels
from shared.sonar_geometry import Side
from shared.telemetry import RunState


def test_an_enum_is_labelled_by_its_lower_case_names() -> None:
    labels = enum_labels(RunState)
    assert labels == {int(s): s.name.lower() for s in RunState}
    assert labels[int(RunState.RUNNING)] == "running"


def test_a_side_code_is_labelled_by_its_side() -> None:
    assert SIDE_CODE == {Side.PORT: 0, Side.STARBOARD: 1}
    assert SIDE_LABELS == {0: "port", 1: "starboard"}
    assert {SIDE_LABELS[c] for c in SIDE_CODE.values()} == {s.value for s in Side}
