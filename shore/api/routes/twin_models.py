"""What the twin learns from a model's runs (docs/TWIN.md): ``POST /api/models/{id}/identify``
fits the yaw response (Nomoto K, T) and speed ↔ rps from the runs' archived onboard logs and
proposes a profile version; ``POST /api/models/{id}/proposals/{pid}/accept`` stores it as a
new version whose comment names the runs and the values they taught (the model's history,
``GET /api/models/{id}``, shows it). Proposals are kept in memory until the station stops."""

from __future__ import annotations

import itertools
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from shared.config import ModelProfile
from shared.twin import Identification, RunLogSource
from shore.api.deps import OPERATOR, StationDep
from shore.api.routes.models import model_out
from shore.api.routes.twin import twin_of
from shore.api.schemas.models import ModelOut
from shore.runs.station import Station
from shore.store import logs, profiles
from shore.store import runs as store_runs
from shore.store.errors import ConflictError, NotFoundError

router = APIRouter(prefix="/api/models", tags=["twin"])


class IdentifyIn(BaseModel):
    run_ids: Annotated[list[int], Field(min_length=1, max_length=20)] = Field(
        description="the runs to learn from (their onboard logs must be in the store)"
    )
    version: int | None = Field(default=None, description="the version to improve; newest")


class IdentifyOut(BaseModel):
    proposal_id: int | None = Field(description="accept it with .../proposals/{id}/accept")
    model_id: int
    version: int = Field(description="the version the proposal changes")
    identification: Identification


@dataclass
class Proposal:
    model_id: int
    version: int
    identification: Identification


class Proposals:
    """The station's proposals, by id (module docstring)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._items: dict[int, Proposal] = {}
        self._ids = itertools.count(1)

    def add(self, p: Proposal) -> int:
        with self._lock:
            pid = next(self._ids)
            self._items[pid] = p
            return pid

    def get(self, pid: int) -> Proposal:
        with self._lock:
            if pid not in self._items:
                raise NotFoundError("proposal", pid)
            return self._items[pid]


def proposals_of(request: Request) -> Proposals:
    store: Proposals | None = getattr(request.app.state, "proposals", None)
    if store is None:
        store = request.app.state.proposals = Proposals()
    return store


def _sources(
    station: Station, model_id: int, body: IdentifyIn
) -> tuple[ModelProfile, int, list[RunLogSource]]:
    with station.store.session() as s:
        model = profiles.get_model(s, model_id)
        v = profiles.get_version(model, body.version)
        out = []
        for run_id in body.run_ids:
            run = store_runs.get_run(s, run_id)
            run_model, _ = store_runs.model_of(s, run)
            if run_model.id != model_id:
                raise ConflictError(
                    f"run {run_id} is a run of model {run_model.name!r}, not of {model.name!r}"
                )
            try:
                data = logs.get_log(s, run_id).data
            except NotFoundError:
                raise ConflictError(
                    f"run {run_id} has no onboard log in the store yet (stage {run.stage}): "
                    "identification learns from the boat's complete record only"
                ) from None
            out.append(RunLogSource(name=f"run {run_id}", run_id=run_id, data=data))
        return profiles.load_profile(v), v.version, out


def _identify(
    identify: Callable[[ModelProfile, Sequence[RunLogSource]], Identification],
    station: Station,
    model_id: int,
    body: IdentifyIn,
) -> tuple[int, Identification]:
    profile, version, sources = _sources(station, model_id, body)
    return version, identify(profile, sources)


@router.post("/{model_id}/identify", response_model=IdentifyOut, dependencies=OPERATOR)
async def identify(
    model_id: int, body: IdentifyIn, request: Request, station: StationDep
) -> IdentifyOut:
    """Fit K, T and speed ↔ rps from the runs' onboard logs; propose a profile version. A
    run too short or too straight is refused in ``identification.runs`` with the excitation
    it measured and the one needed; with none left, ``proposal_id`` is null. 404 unknown
    model, version or run; 409 a run of another model, or without its onboard log; 503 no
    twin."""
    twin = twin_of(request)
    version, ident = await run_in_threadpool(_identify, twin.identify, station, model_id, body)
    pid = proposals_of(request).add(Proposal(model_id, version, ident)) if ident.ok else None
    return IdentifyOut(proposal_id=pid, model_id=model_id, version=version, identification=ident)


def _comment(p: Proposal) -> str:
    ident = p.identification
    values = ", ".join(
        f"{k} {_num(ident.previous.get(k))} → {_num(v)}" for k, v in ident.changes.items()
    )
    return (
        f"taught by {', '.join(ident.sources)} (twin identification from version {p.version}, "
        f"r² = {ident.r2:.3f}): {values}"
    )


def _num(v: Any) -> str:
    return "unset" if v is None else f"{v:.6g}"


def _accept(station: Station, p: Proposal) -> ModelOut:
    assert p.identification.proposed_profile is not None  # only ok proposals are kept
    profile = ModelProfile.model_validate(p.identification.proposed_profile)
    with station.store.session() as s:
        model = profiles.get_model(s, p.model_id)
        profiles.add_version(s, model, profile, _comment(p))
        return model_out(model)


@router.post(
    "/{model_id}/proposals/{proposal_id}/accept", response_model=ModelOut, dependencies=OPERATOR
)
async def accept(
    model_id: int, proposal_id: int, request: Request, station: StationDep
) -> ModelOut:
    """Store the proposal as the model's new version; its comment names the runs and each
    value they taught (old → new). 404 unknown proposal (or one of another model)."""
    p = proposals_of(request).get(proposal_id)
    if p.model_id != model_id:
        raise NotFoundError(f"proposal of model {model_id}", proposal_id)
    return await run_in_threadpool(_accept, station, p)
