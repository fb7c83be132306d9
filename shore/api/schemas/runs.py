"""Runs: creating one, its record, commands, notes."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from shore.api.schemas.common import BodyId, StoredText


class RunCreate(BaseModel):
    model_id: BodyId
    tank_id: BodyId
    version: BodyId | None = Field(default=None, description="the model's newest when absent")
    settings: dict[str, Any] = Field(
        description="the run settings (as a run TOML file): speed_mps, track_offset_m, "
        "start_x_m, end_x_m, waves, notes"
    )


class SetpointsIn(BaseModel):
    """New setpoints; either or both. Checked against the model's limits in the tank."""

    speed_mps: float | None = None
    track_offset_m: float | None = None


class NoteIn(BaseModel):
    text: StoredText = Field(min_length=1, max_length=10_000)


class NoteOut(BaseModel):
    id: int
    utc: float
    text: str


class EventOut(BaseModel):
    utc: float
    kind: str
    text: str


class LogOut(BaseModel):
    log_id: int
    size_bytes: int
    sha256: str
    downloaded_utc: float


class RunSummary(BaseModel):
    id: int
    model_id: int
    model: str
    model_version: int
    tank_id: int
    tank: str
    speed_mps: float
    waves: str
    status: str
    stage: str
    completed: bool
    end_reason: str
    created_utc: float


class RunOut(RunSummary):
    """A run's whole record (the signing key only by its fingerprint)."""

    key_fingerprint: str
    settings: dict[str, Any]
    stop_reason: str
    armed_utc: float | None
    started_utc: float | None
    ended_utc: float | None
    log_pending: bool
    log_error: str
    log: LogOut | None
    live_samples: int
    merge_summary: dict[str, Any] | None
    notes: list[NoteOut]
    events: list[EventOut]
