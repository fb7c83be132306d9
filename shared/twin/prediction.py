"""What the run's twin predicts for a run before it is armed (docs/TWIN.md).

Pure data, shared by the shore (which asks for a preview and serves it) and the onboard side
(whose virtual tank computes it). Tank frame and SI units throughout: x along the tank from
the LRF end, δ the offset from the centreline (+ starboard), ψ + bow to starboard, roll
+ starboard down, the rudder angle + turning to starboard.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class PredictedSeries(_Frozen):
    """The predicted run at ``rate_hz`` (equal-length lists, one row per sample)."""

    rate_hz: float = Field(description="samples per second of the lists below")
    t_s: list[float] = Field(description="time since the preview's start (s)")
    x_m: list[float] = Field(description="tank x of the reference point (m)")
    delta_m: list[float] = Field(description="offset from the centreline, + starboard (m)")
    psi_rad: list[float] = Field(description="heading, + bow to starboard (rad)")
    speed_mps: list[float] = Field(description="speed along the tank (m/s)")
    roll_rad: list[float] = Field(description="roll, + starboard down (rad)")
    rudder_rad: list[float] = Field(description="commanded rudder, + turns to starboard (rad)")
    rps: list[float] = Field(description="commanded propeller rate (rev/s)")
    state: list[str] = Field(description="the pilot's run state (DISARMED, ARMED, RUNNING, …)")


class Prediction(_Frozen):
    """The run as its twin flies it: the whole autopilot on the virtual tank (docs/TWIN.md)."""

    profile_name: str
    speed_mps: float = Field(description="the run's speed setpoint (m/s)")
    track_offset_m: float = Field(description="the run's track setpoint (m)")
    waves: str = Field(description="calm or regular")
    seed: int = Field(description="the seed of the simulated sensors' noise")
    completed: bool = Field(description="the run reached its end and the model came to rest")
    end_reason: str = Field(description="how the predicted run ended, in words")
    start_x_m: float = Field(description="where the model is released from rest (m)")
    allowance_m: float = Field(description="B/10 in calm water, B/4 in waves (m)")
    allowance_rule: str = Field(description="which allowance applies, and why")
    max_track_error_m: float | None = Field(
        description="largest |δ − track setpoint| between the run's start_x_m and end_x_m (m)"
    )
    rms_track_error_m: float | None = Field(description="its RMS over the same stretch (m)")
    allowance_met: bool = Field(description="max_track_error_m within allowance_m")
    band_m: float = Field(
        description="how far from the predicted δ(x) the measured track is expected to lie (m)"
    )
    mean_speed_mps: float | None = Field(description="mean speed over the measured stretch")
    max_roll_deg: float = Field(description="largest |roll| over the run (deg)")
    sonar_rejected_pct: float = Field(description="share of sonar readings the estimator refused")
    braking_start_x_m: float | None = Field(description="tank x where the braking stop begins")
    rest_x_m: float | None = Field(description="tank x where the model comes to rest")
    wall_margin_port_m: float = Field(description="least gap between the hull and the port wall")
    wall_margin_starboard_m: float = Field(description="least gap to the starboard wall (m)")
    tank_end_margin_m: float | None = Field(
        description="gap between the bow at rest and the tank's far end (m)"
    )
    max_rudder_deg: float = Field(description="largest |commanded rudder| (deg)")
    rudder_limit_deg: float = Field(description="the profile's limits.max_rudder_deg")
    rudder_at_limit_s: float = Field(description="time the command spent at the limit (s)")
    failsafes: list[str] = Field(description="failsafes the predicted run tripped, in words")
    warnings: list[str] = Field(description="what to know before arming, in words")
    simulated_s: float = Field(description="simulated time (s)")
    wall_time_s: float = Field(description="computing time of the preview (s)")
    series: PredictedSeries
