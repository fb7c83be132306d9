"""``/api/runs``: create, list, read; arm, start, setpoints, disarm, abort; notes; the raw
onboard log. Every command goes through the run's life (``shore.runs.Station``), never to the
link directly."""

from __future__ import annotations

import json
from datetime import date
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, status
from fastapi.responses import Response
from sqlalchemy.orm import Session

from shared.config import WaveKind
from shore.api.deps import OPERATOR, SessionDep, StationDep
from shore.api.routes.twin import repreview
from shore.api.schemas.common import MAX_ROW_ID, PathId, QueryId
from shore.api.schemas.runs import (
    EventOut,
    LogOut,
    NoteIn,
    NoteOut,
    RunCreate,
    RunOut,
    RunSummary,
    SetpointsIn,
)
from shore.store import logs, profiles
from shore.store import runs as store_runs
from shore.store.errors import NotFoundError
from shore.store.live import count_live
from shore.store.runs import RunFilter
from shore.store.tables import RunRow, TankRow

router = APIRouter(prefix="/api/runs", tags=["runs"])


def _summary(s: Session, run: RunRow) -> dict[str, Any]:
    model, version = store_runs.model_of(s, run)
    tank: TankRow = store_runs.tank_of(s, run)
    return {
        "id": run.id,
        "model_id": model.id,
        "model": model.name,
        "model_version": version.version,
        "tank_id": tank.id,
        "tank": tank.name,
        "speed_mps": run.speed_mps,
        "waves": run.wave_kind,
        "status": run.status,
        "stage": run.stage,
        "completed": run.completed,
        "end_reason": run.end_reason,
        "created_utc": run.created_utc,
    }


def run_out(s: Session, run: RunRow) -> RunOut:
    try:
        row = logs.get_log(s, run.id)
        log = LogOut(
            log_id=row.log_id,
            size_bytes=row.size_bytes,
            sha256=row.sha256,
            downloaded_utc=row.downloaded_utc,
        )
    except NotFoundError:
        log = None
    return RunOut(
        **_summary(s, run),
        key_fingerprint=store_runs.key_of(s, run).fingerprint,
        settings=json.loads(run.settings_json),
        stop_reason=run.stop_reason,
        armed_utc=run.armed_utc,
        started_utc=run.started_utc,
        ended_utc=run.ended_utc,
        log_pending=run.log_pending,
        log_error=run.log_error,
        log=log,
        live_samples=count_live(s, run.id),
        merge_summary=json.loads(run.merge_summary_json) if run.merge_summary_json else None,
        notes=[NoteOut(id=n.id, utc=n.utc, text=n.text) for n in run.notes],
        events=[EventOut(utc=e.utc, kind=e.kind, text=e.text) for e in store_runs.events(s, run)],
    )


def _read(station: StationDep, run_id: PathId) -> RunOut:
    with station.store.session() as s:
        return run_out(s, store_runs.get_run(s, run_id))


@router.post("", status_code=status.HTTP_201_CREATED, response_model=RunOut, dependencies=OPERATOR)
def create_run(body: RunCreate, station: StationDep) -> RunOut:
    """A run of a model (its newest version, or ``version``) in a tank, with its settings.
    Settings the model cannot run in the tank (a speed above its limit, a track offset too
    near a wall, an end too near the tank's end) are a 422 naming the field, the value and
    the limit."""
    run_id = station.create_run(body.model_id, body.tank_id, body.settings, body.version)
    return _read(station, run_id)


@router.get("", response_model=list[RunSummary])
def list_runs(
    db: SessionDep,
    model_id: QueryId | None = None,
    day: Annotated[date | None, Query(description="runs created on this UTC day")] = None,
    speed_min_mps: float | None = None,
    speed_max_mps: float | None = None,
    waves: WaveKind | None = None,
    completed: bool | None = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Annotated[int, Query(ge=0, le=MAX_ROW_ID)] = 0,
) -> list[RunSummary]:
    """Runs, newest first, filtered by model, day, speed range, waves and completion."""
    if model_id is not None:
        profiles.get_model(db, model_id)  # 404 for an unknown model, not an empty list
    f = RunFilter(
        model_id=model_id,
        day=day,
        speed_min_mps=speed_min_mps,
        speed_max_mps=speed_max_mps,
        waves=waves.value if waves is not None else None,
        completed=completed,
        limit=limit,
        offset=offset,
    )
    return [RunSummary(**_summary(db, r)) for r in store_runs.list_runs(db, f)]


@router.get("/{run_id}", response_model=RunOut)
def read_run(run_id: PathId, db: SessionDep) -> RunOut:
    return run_out(db, store_runs.get_run(db, run_id))


@router.post("/{run_id}/arm", response_model=RunOut, dependencies=OPERATOR)
def arm(run_id: PathId, station: StationDep) -> RunOut:
    """Push the run's profile version (read back), send its setpoints, arm. 409 with the
    boat's reason when it refuses (the pre-arm failure in words); 503 when the link is down."""
    station.arm(run_id)
    return _read(station, run_id)


@router.post("/{run_id}/start", response_model=RunOut, dependencies=OPERATOR)
def start(run_id: PathId, station: StationDep) -> RunOut:
    station.start_run(run_id)
    return _read(station, run_id)


@router.post("/{run_id}/disarm", response_model=RunOut, dependencies=OPERATOR)
def disarm(run_id: PathId, station: StationDep) -> RunOut:
    """A controlled stop while running; the run ends when the boat says it is disarmed."""
    station.disarm(run_id)
    return _read(station, run_id)


@router.post("/{run_id}/abort", response_model=RunOut, dependencies=OPERATOR)
def abort(run_id: PathId, station: StationDep) -> RunOut:
    """Outputs neutral now. A run never armed is closed as aborted."""
    station.abort(run_id)
    return _read(station, run_id)


@router.post("/{run_id}/setpoints", response_model=RunOut, dependencies=OPERATOR)
def setpoints(run_id: PathId, body: SetpointsIn, station: StationDep, request: Request) -> RunOut:
    """New speed and/or track offset: a new run's settings, or sent to the boat while the
    run is open (also while running). 422 naming the field, the value and the limit. A run
    previewed before is previewed again with them (docs/TWIN.md)."""
    new = station.setpoints(run_id, body.speed_mps, body.track_offset_m)
    repreview(request, station, run_id, new)
    return _read(station, run_id)


@router.get("/{run_id}/notes", response_model=list[NoteOut])
def list_notes(run_id: PathId, db: SessionDep) -> list[NoteOut]:
    run = store_runs.get_run(db, run_id)
    return [NoteOut(id=n.id, utc=n.utc, text=n.text) for n in run.notes]


@router.post(
    "/{run_id}/notes",
    status_code=status.HTTP_201_CREATED,
    response_model=NoteOut,
    dependencies=OPERATOR,
)
def add_note(run_id: PathId, body: NoteIn, station: StationDep) -> NoteOut:
    with station.store.session() as s:
        note = store_runs.add_note(s, store_runs.get_run(s, run_id), body.text)
        return NoteOut(id=note.id, utc=note.utc, text=note.text)


@router.get(
    "/{run_id}/log.bin",
    response_class=Response,
    responses={200: {"content": {"application/octet-stream": {}}}},
)
def log_bin(run_id: PathId, db: SessionDep) -> Response:
    """The onboard run log, byte for byte as the boat wrote it (docs/RUNLOG.md)."""
    store_runs.get_run(db, run_id)
    row = logs.get_log(db, run_id)
    return Response(
        row.data,
        media_type="application/octet-stream",
        headers={
            "Content-Disposition": f'attachment; filename="run-{run_id}-log-{row.log_id}.bin"',
            "X-Content-SHA256": row.sha256,
        },
    )
