"""``/api/runs/{id}/trace``: a run's δ and speed against x along the tank, for the runs
page's overlay of ticked runs. From the run's timeline (``shore/export/timeline.py``: one row
per loop step from the onboard log, else per LOCAL_POSITION_NED received), thinned to at most
``points`` rows by keeping every k-th; the downloads hold every sample."""

from __future__ import annotations

import math
from typing import Annotated, Any

from fastapi import APIRouter, Query
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from shore.api.deps import StationDep
from shore.api.schemas.common import PathId
from shore.export.timeline import timeline
from shore.runs.archive import run_archive

router = APIRouter(prefix="/api/runs", tags=["runs"])


class TraceOut(BaseModel):
    run_id: int
    stage: str = Field(description="the archive's stage the trace comes from")
    rows: int = Field(description="rows in the run's timeline before thinning")
    x_m: list[float | None] = Field(description="distance along the tank from the LRF end (m)")
    delta_m: list[float | None] = Field(description="offset from the centreline, + starboard (m)")
    speed_mps: list[float | None] = Field(description="speed along the tank (m/s)")


def _clean(values: Any) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in values]


def _trace(station: Any, run_id: int, points: int) -> TraceOut:
    archive = run_archive(station.store, run_id)
    table = timeline(archive)
    x = table.columns["x_m"].values
    n = len(x)
    step = max(1, math.ceil(n / points))
    return TraceOut(
        run_id=run_id,
        stage=archive.stage,
        rows=n,
        x_m=_clean(x[::step]),
        delta_m=_clean(table.columns["delta_m"].values[::step]),
        speed_mps=_clean(table.columns["u_mps"].values[::step]),
    )


@router.get("/{run_id}/trace", response_model=TraceOut)
async def trace(
    run_id: PathId, station: StationDep, points: Annotated[int, Query(ge=2, le=20_000)] = 2000
) -> TraceOut:
    """δ(x) and speed(x) of the run, at most ``points`` rows. 404 for a run never armed."""
    return await run_in_threadpool(_trace, station, run_id, points)
