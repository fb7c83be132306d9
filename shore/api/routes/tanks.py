"""``/api/tanks``: the towing tanks runs are made in."""

from __future__ import annotations

import json

from fastapi import APIRouter, Request, status
from fastapi.concurrency import run_in_threadpool

from shared.config import Tank
from shared.config.loader import parse_config
from shore.api.deps import OPERATOR, SessionDep, StationDep
from shore.api.routes.bodies import openapi_body, toml_or_json
from shore.api.schemas.common import PathId
from shore.api.schemas.tanks import TankOut
from shore.runs.station import Station
from shore.store import tanks
from shore.store.tables import TankRow

router = APIRouter(prefix="/api/tanks", tags=["tanks"])


def tank_out(row: TankRow) -> TankOut:
    return TankOut(
        id=row.id, name=row.name, created_utc=row.created_utc, tank=json.loads(row.tank_json)
    )


@router.get("", response_model=list[TankOut])
def list_tanks(db: SessionDep) -> list[TankOut]:
    return [tank_out(t) for t in tanks.list_tanks(db)]


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=TankOut,
    dependencies=OPERATOR,
    openapi_extra=openapi_body(Tank, "a tank TOML file"),
)
async def create_tank(request: Request, station: StationDep) -> TankOut:
    """Store a tank, from its JSON or a tank TOML file (422 naming each bad field)."""
    data, was_toml = await toml_or_json(request, "tank.toml")
    tank = parse_config(data, Tank, "tank.toml" if was_toml else "tank")
    return await run_in_threadpool(_create, station, tank)


def _create(station: Station, tank: Tank) -> TankOut:
    with station.store.session() as s:
        return tank_out(tanks.create_tank(s, tank))


@router.get("/{tank_id}", response_model=TankOut)
def read_tank(tank_id: PathId, db: SessionDep) -> TankOut:
    return tank_out(tanks.get_tank(db, tank_id))


@router.delete("/{tank_id}", status_code=status.HTTP_204_NO_CONTENT, dependencies=OPERATOR)
def delete_tank(tank_id: PathId, station: StationDep) -> None:
    with station.store.session() as s:
        tanks.delete_tank(s, tanks.get_tank(s, tank_id))
