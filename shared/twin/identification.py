"""What the run's twin learns from archived onboard logs (docs/TWIN.md): the Nomoto K and T
and the speed ↔ rps relation, with the fit's quality, the runs it came from, and the profile
values it proposes. Pure data, shared by the shore and the onboard side."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class RunLogSource(_Frozen):
    """One archived onboard log to learn from."""

    name: str = Field(description="where it came from: 'run 12', or a file name")
    run_id: int | None = Field(default=None, description="the shore's run id, when it has one")
    data: bytes = Field(description="the log, byte for byte as the boat wrote it", repr=False)


class RunFit(_Frozen):
    """One run's stretch the fit used: running at a steady speed."""

    source: str
    run_id: int | None
    samples: int = Field(description="loop steps of the stretch")
    duration_s: float = Field(description="running time of the stretch (s)")
    speed_mps: float = Field(description="mean speed over it (m/s)")
    rudder_excitation_deg: float = Field(description="RMS of the rudder about its mean (deg)")
    refused: str | None = Field(default=None, description="why this run taught nothing")


class SpeedRpsPoint(_Frozen):
    """A steady stretch: the mean speed and the mean commanded propeller rate held."""

    source: str
    speed_mps: float
    rps: float
    duration_s: float


class Identification(_Frozen):
    """K, T and speed ↔ rps from one or more runs, and the profile change they propose."""

    ok: bool = Field(description="a proposal was made")
    reason: str = Field(description="what was learnt, or why nothing was, in words")
    sources: list[str]
    run_ids: list[int]
    nomoto_k_per_s: float | None = None
    nomoto_t_s: float | None = None
    r2: float | None = Field(
        default=None, description="coefficient of determination of the replayed yaw rate"
    )
    rms_residual_rad_s: float | None = Field(
        default=None, description="RMS of the logged minus the replayed yaw rate (rad/s)"
    )
    rudder_offset_deg: float | None = Field(
        default=None, description="the rudder offset the fit found (the model's asymmetry)"
    )
    speed_mps: float | None = Field(default=None, description="the runs' mean speed (m/s)")
    excitation_deg: float = Field(description="the best run's RMS rudder excitation (deg)")
    excitation_needed_deg: float = Field(description="the least excitation a fit accepts (deg)")
    runs: list[RunFit]
    speed_rps: list[SpeedRpsPoint]
    previous: dict[str, float | None] = Field(
        default_factory=dict, description="the profile's values the proposal replaces"
    )
    changes: dict[str, float] = Field(
        default_factory=dict, description="profile field (dotted) → proposed value"
    )
    proposed_profile: dict[str, Any] | None = Field(
        default=None, description="the whole proposed profile (None when nothing was learnt)"
    )
