"""Runs in the store: what each ran with, where it is in its life, what its data holds.

A run points at the exact model version, tank and signing key it was made with, and holds
its settings (``RunConfig``). Its **status** follows its life (:class:`RunStatus`); its
**stage** says what its data holds (:class:`DataStage`): the telemetry as it arrived
(``live``), then the complete onboard log once downloaded (``log``), then the two merged
(``merged``). Every command, answer, state change and fault is a ``run_events`` row.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from datetime import UTC, date, datetime, timedelta
from enum import StrEnum

from sqlalchemy import ColumnElement, select, true
from sqlalchemy.orm import Session

from shared.config import RunConfig
from shared.config.loader import parse_config
from shore.store.errors import NotFoundError
from shore.store.tables import (
    ModelRow,
    ModelVersionRow,
    RunEventRow,
    RunNoteRow,
    RunRow,
    SigningKeyRow,
    TankRow,
)


class RunStatus(StrEnum):
    """Where a run is in its life."""

    CREATED = "created"
    """Made, not armed yet."""
    ARMED = "armed"
    """The boat passed its pre-arm checks for it."""
    RUNNING = "running"
    STOPPING = "stopping"
    """The boat is bringing the model to rest."""
    COMPLETED = "completed"
    """Ended at the end of the run (the boat's END_OF_RUN)."""
    ABORTED = "aborted"
    """Ended otherwise: the operator, a failsafe, a lost boat; ``end_reason`` says which."""

    @property
    def open(self) -> bool:
        return self in (RunStatus.ARMED, RunStatus.RUNNING, RunStatus.STOPPING)

    @property
    def ended(self) -> bool:
        return self in (RunStatus.COMPLETED, RunStatus.ABORTED)


class DataStage(StrEnum):
    """What a run's data holds."""

    NONE = "none"
    """Nothing yet."""
    LIVE = "live"
    """The telemetry as it arrived over the radio."""
    LOG = "log"
    """The complete onboard log too."""
    MERGED = "merged"
    """Both merged: every onboard sample and the live-only values."""


def load_settings(run: RunRow) -> RunConfig:
    return parse_config(json.loads(run.settings_json), RunConfig, f"run {run.id}")


def create_run(
    session: Session,
    version: ModelVersionRow,
    tank: TankRow,
    key: SigningKeyRow,
    settings: RunConfig,
    station: str = "",
) -> RunRow:
    """A new run in status ``created``, made by ``station``."""
    row = RunRow(
        station=station,
        model_version_id=version.id,
        tank_id=tank.id,
        signing_key_id=key.id,
        settings_json=settings.model_dump_json(),
        speed_mps=settings.speed_mps,
        wave_kind=str(settings.waves.kind),
        wave_height_m=settings.waves.height_m,
        wave_length_m=settings.waves.length_m,
        status=RunStatus.CREATED,
        stage=DataStage.NONE,
        completed=False,
        end_reason="",
        stop_reason="",
        created_utc=time.time(),
        log_pending=False,
        log_error="",
        pushed=False,
        merge_summary_json="",
    )
    session.add(row)
    session.flush()
    if settings.notes:
        add_note(session, row, settings.notes)
    return row


def get_run(session: Session, run_id: int) -> RunRow:
    row = session.get(RunRow, run_id)
    if row is None:
        raise NotFoundError("run", run_id)
    return row


@dataclass(frozen=True)
class RunFilter:
    """The list's filters; None leaves a filter out.

    Attributes:
        model_id: runs of any version of this model.
        day: runs created on this UTC day.
        speed_min_mps, speed_max_mps: the speed setpoint in this closed range.
        waves: ``calm`` or ``regular``.
        completed: runs that reached (True) or did not reach (False) their end.
        limit, offset: a page of the newest-first list.
    """

    model_id: int | None = None
    day: date | None = None
    speed_min_mps: float | None = None
    speed_max_mps: float | None = None
    waves: str | None = None
    completed: bool | None = None
    limit: int = 100
    offset: int = 0


def list_runs(session: Session, f: RunFilter) -> list[RunRow]:
    """Runs matching ``f``, newest first."""
    q = select(RunRow)
    if f.model_id is not None:
        q = q.join(ModelVersionRow, RunRow.model_version_id == ModelVersionRow.id).where(
            ModelVersionRow.model_id == f.model_id
        )
    if f.day is not None:
        start = datetime(f.day.year, f.day.month, f.day.day, tzinfo=UTC)
        q = q.where(
            RunRow.created_utc >= start.timestamp(),
            RunRow.created_utc < (start + timedelta(days=1)).timestamp(),
        )
    if f.speed_min_mps is not None:
        q = q.where(RunRow.speed_mps >= f.speed_min_mps)
    if f.speed_max_mps is not None:
        q = q.where(RunRow.speed_mps <= f.speed_max_mps)
    if f.waves is not None:
        q = q.where(RunRow.wave_kind == f.waves)
    if f.completed is not None:
        q = q.where(RunRow.completed == f.completed)
    q = q.order_by(RunRow.id.desc()).limit(f.limit).offset(f.offset)
    return list(session.scalars(q))


def _of_station(station: str | None) -> ColumnElement[bool]:
    """Runs of ``station`` (and those made before runs had a station); None: every run."""
    return true() if station is None else RunRow.station.in_([station, ""])


def open_runs(session: Session, station: str | None = None) -> list[RunRow]:
    """Runs armed, running or stopping (at most one a station, unless a crash left more),
    of ``station`` only when given: in a shared archive the others' are theirs to follow."""
    states = [s.value for s in RunStatus if s.open]
    q = select(RunRow).where(RunRow.status.in_(states), _of_station(station))
    return list(session.scalars(q))


def runs_with_log_pending(session: Session, station: str | None = None) -> list[RunRow]:
    """Ended runs still missing their onboard log (of ``station`` only, when given: another
    station's log is on another boat)."""
    q = select(RunRow).where(RunRow.log_pending.is_(True), _of_station(station))
    return list(session.scalars(q.order_by(RunRow.id)))


def newest_run(session: Session, station: str | None = None) -> RunRow | None:
    q = select(RunRow).where(_of_station(station)).order_by(RunRow.id.desc()).limit(1)
    return session.scalars(q).one_or_none()


def add_event(session: Session, run: RunRow, kind: str, text: str) -> RunEventRow:
    row = RunEventRow(run_id=run.id, utc=time.time(), kind=kind, text=text)
    session.add(row)
    return row


def events(session: Session, run: RunRow) -> list[RunEventRow]:
    q = select(RunEventRow).where(RunEventRow.run_id == run.id).order_by(RunEventRow.id)
    return list(session.scalars(q))


def add_note(session: Session, run: RunRow, text: str) -> RunNoteRow:
    row = RunNoteRow(run_id=run.id, utc=time.time(), text=text)
    run.notes.append(row)
    session.flush()
    return row


def model_of(session: Session, run: RunRow) -> tuple[ModelRow, ModelVersionRow]:
    version = session.get(ModelVersionRow, run.model_version_id)
    assert version is not None  # a foreign key
    return version.model, version


def tank_of(session: Session, run: RunRow) -> TankRow:
    tank = session.get(TankRow, run.tank_id)
    assert tank is not None  # a foreign key
    return tank


def key_of(session: Session, run: RunRow) -> SigningKeyRow:
    key = session.get(SigningKeyRow, run.signing_key_id)
    assert key is not None  # a foreign key
    return key
