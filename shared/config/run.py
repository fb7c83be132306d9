"""A run: what the operator asks of one pass down the tank."""

from __future__ import annotations

from enum import StrEnum

from pydantic import ConfigDict, Field, field_validator, model_validator

from shared.config.base import ConfigModel

#: Breaking limit of regular deep-water waves, H/λ ≈ 1/7 (Michell 1893): steeper waves
#: cannot be made, and the wave model is not valid there.
BREAKING_STEEPNESS = 0.142


class WaveKind(StrEnum):
    CALM = "calm"
    REGULAR = "regular"


class Waves(ConfigModel):
    """Wave conditions of the run, as set on the wavemaker (metadata for the archive; the
    simulator uses them to make the waves)."""

    model_config = ConfigDict(json_schema_extra={"source": "choice (the wavemaker's setting)"})

    kind: WaveKind = WaveKind.CALM
    """`calm` (no waves; height and length ignored) or `regular` (regular waves of height_m and
    length_m)."""
    height_m: float = Field(default=0.0, ge=0.0, le=2.0)
    """Crest-to-trough height H (m)."""
    length_m: float = Field(default=1.0, gt=0.0, le=100.0)
    """Wave length λ (m)."""
    heading_deg: float = Field(default=180.0, ge=0.0, le=360.0)
    """Direction the waves come from relative to the model's course: 180 is head seas."""

    @model_validator(mode="after")
    def _calm_has_no_height(self) -> Waves:
        if self.kind is WaveKind.REGULAR and self.height_m <= 0.0:
            raise ValueError("regular waves need height_m > 0")
        steepness = self.height_m / self.length_m
        if self.kind is WaveKind.REGULAR and steepness > BREAKING_STEEPNESS:
            raise ValueError(
                f"height_m = {self.height_m} and length_m = {self.length_m} make waves of "
                f"steepness H/λ = {steepness:.3f}, which break above {BREAKING_STEEPNESS} (1/7); "
                f"allowed: height_m ≤ {BREAKING_STEEPNESS * self.length_m:.4g} for this length"
            )
        return self


class RunConfig(ConfigModel):
    """The setpoints and bounds of one run (arm to disarm)."""

    model_config = ConfigDict(json_schema_extra={"source": "choice"})

    speed_mps: float = Field(gt=0.0, le=15.0)
    """Speed setpoint along the tank (m/s)."""
    track_offset_m: float = Field(default=0.0, ge=-10.0, le=10.0)
    """Track setpoint: lateral offset from the centreline, positive to starboard (m)."""
    start_x_m: float = Field(ge=0.0, le=2000.0)
    """Tank x at which measurement starts (m)."""
    end_x_m: float = Field(gt=0.0, le=2000.0)
    """Tank x at which the run ends and the model is brought to rest (m)."""
    waves: Waves = Waves()
    notes: str = Field(default="", max_length=10_000)
    """Free text kept with the run in the archive (any character but NUL, which PostgreSQL,
    the shared archive, cannot store)."""

    @field_validator("notes")
    @classmethod
    def _storable(cls, v: str) -> str:
        if "\x00" in v:
            raise ValueError(
                "holds a NUL character (\\x00), which the archive cannot store: remove it"
            )
        return v

    @model_validator(mode="after")
    def _order(self) -> RunConfig:
        if self.end_x_m <= self.start_x_m:
            raise ValueError(
                f"end_x_m = {self.end_x_m} must be beyond start_x_m = {self.start_x_m}"
            )
        return self
