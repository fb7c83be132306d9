"""Closed-loop scenarios: one simulated run of the whole autopilot, described in TOML.

A scenario names a model and a tank, the setpoints, the waves, the initial condition, the
estimator and track law to use, and a seed; ``tankpilot sim run --scenario FILE`` runs it
and reports the metrics of docs/SCENARIOS.md. Files are validated like every other
configuration: unknown keys, NaN and out-of-range values are refused with one message
naming the file, the field and what is allowed.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

from pydantic import Field, model_validator

from shared.config import ConfigModel, Waves
from shared.config.loader import load_config
from shared.config.model import EstimatorKind, TrackLaw


class SonarOverride(ConfigModel):
    """Aim the sonars differently from the profile (e.g. γ_s = γ_p to show the ambiguity)."""

    port_gamma_deg: float | None = Field(default=None, ge=-45.0, le=60.0)
    starboard_gamma_deg: float | None = Field(default=None, ge=-45.0, le=60.0)


class SonarGap(ConfigModel):
    """Both sonars give only "no echo" from ``start_s`` (after the run's start) for
    ``duration_s``: a bad stretch for the estimator to coast through."""

    start_s: float = Field(ge=0.0, le=3600.0)
    duration_s: float = Field(gt=0.0, le=3600.0)


class FaultKind(StrEnum):
    """What fails during a run."""

    LINK_LOSS = "link_loss"
    """No shore heartbeat reaches the boat."""
    IMU_LOSS = "imu_loss"
    """The IMU is silent."""
    LRF_LOSS = "lrf_loss"
    """The LRF is silent (the beam off its plate, the radio modem dead)."""
    SONAR_LOSS = "sonar_loss"
    """One sonar (``side``) is silent."""
    SONAR_STUCK = "sonar_stuck"
    """One sonar (``side``) repeats its last range: alive, and wrong."""


class SideName(StrEnum):
    """A sonar's side."""

    PORT = "port"
    STARBOARD = "starboard"


class Fault(ConfigModel):
    """A fault from ``start_s`` after the run's start, for ``duration_s``."""

    kind: FaultKind
    start_s: float = Field(ge=0.0, le=3600.0)
    duration_s: float = Field(gt=0.0, le=3600.0)
    side: SideName | None = None
    """The sonar, for ``sonar_loss`` and ``sonar_stuck`` (required there, refused elsewhere)."""

    @model_validator(mode="after")
    def _side_where_needed(self) -> Fault:
        needs = self.kind in (FaultKind.SONAR_LOSS, FaultKind.SONAR_STUCK)
        if needs and self.side is None:
            raise ValueError(f'kind {self.kind.value} needs side = "port" or "starboard"')
        if not needs and self.side is not None:
            raise ValueError(f"kind {self.kind.value} takes no side (only sonar_loss, sonar_stuck)")
        return self


class Scenario(ConfigModel):
    """One closed-loop run of the simulated model under the autopilot."""

    name: str = Field(min_length=1, max_length=64)
    description: str = ""
    model: str = Field(min_length=1)
    """Model profile: a built-in name (``kvlcc2``, ``trawler``) or a path (relative to the
    scenario file)."""
    tank: str = Field(default="etsin-upm", min_length=1)
    """Tank: a built-in name or a path (relative to the scenario file)."""
    speed_mps: float = Field(gt=0.0, le=15.0)
    """Speed setpoint along the tank (m/s)."""
    track_offset_m: float = Field(default=0.0, ge=-5.0, le=5.0)
    """Track setpoint, offset from the centreline, + starboard (m)."""
    duration_s: float = Field(default=60.0, gt=0.0, le=3600.0)
    """Simulated time of the run (s); the run also ends at the tank-end failsafe."""
    start_x_m: float = Field(default=5.0, ge=0.0, le=2000.0)
    """Tank x of the reference point at the start (m)."""
    initial_delta_m: float = Field(default=0.0, ge=-5.0, le=5.0)
    """Initial offset from the centreline, + starboard (m)."""
    initial_psi_deg: float = Field(default=0.0, ge=-45.0, le=45.0)
    """Initial heading, + bow to starboard (deg)."""
    initial_roll_deg: float | None = Field(default=None, ge=-40.0, le=40.0)
    """Initial roll angle, + starboard down (deg). When absent, a small seed (1°) in
    regular waves, so that parametric roll can start, and 0 in calm water. A roll near the
    expected amplitude makes a short tank's run measure steady roll rather than its
    build-up."""
    initial_speed_mps: float = Field(default=0.0, ge=0.0, le=15.0)
    """Initial surge speed (m/s): 0, at rest in the start zone as in the tank, by default;
    a positive value is a flying start (as if released from a tow at that speed)."""
    run_end_x_m: float | None = Field(default=None, gt=0.0, le=2000.0)
    """Tank x where the pilot ends the run and brings the model to rest (m), as the boat's
    ``[onboard] run_end_x_m``; when absent, just before the tank-end failsafe would act."""
    settle_s: float = Field(default=30.0, ge=0.0, le=600.0)
    """Time from the start excluded from the metrics while the model accelerates and the
    initial transient dies out (s)."""
    estimator: EstimatorKind = EstimatorKind.FUSED
    controller: TrackLaw | None = None
    """Track law; the profile's when absent."""
    loop_rate_hz: float = Field(default=50.0, ge=5.0, le=500.0)
    seed: int = Field(default=1, ge=0, le=2**32 - 1)
    waves: Waves = Waves()
    sonars: SonarOverride = SonarOverride()
    estimator_settings: dict[str, float | int | bool | str] = Field(default_factory=dict)
    """Settings of the profile's ``[estimator]`` section to change for this run (e.g.
    ``min_half_sep_deg = 0.0`` runs the paper's solver without its conditioning check, as
    published); validated with the profile."""
    sonar_gaps: tuple[SonarGap, ...] = ()
    faults: tuple[Fault, ...] = ()
    """Faults during the run (``[[faults]]``), each from ``start_s`` after the run's start."""

    @model_validator(mode="after")
    def _settle_inside(self) -> Scenario:
        if self.settle_s >= self.duration_s:
            raise ValueError(
                f"settle_s = {self.settle_s} must be shorter than duration_s = {self.duration_s}"
            )
        for i, fault in enumerate(self.faults):
            if fault.start_s >= self.duration_s:
                raise ValueError(
                    f"faults[{i}].start_s = {fault.start_s} starts after the run's end "
                    f"(allowed: 0 ≤ start_s < duration_s = {self.duration_s})"
                )
        return self


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file."""
    return load_config(path, Scenario)
