"""The model profile: one ship model, everything the simulator and the autopilot need."""

from __future__ import annotations

from pydantic import ConfigDict, Field, model_validator

from shared.config.base import ConfigModel
from shared.config.model.actuators import Actuators
from shared.config.model.control import SpeedControl, TrackControl
from shared.config.model.estimator import EstimatorSettings
from shared.config.model.failsafe import FailsafeSettings
from shared.config.model.hull import Hull
from shared.config.model.hydrodynamics import Hydrodynamics
from shared.config.model.limits import Limits
from shared.config.model.link import LinkSettings
from shared.config.model.lrf_target import LrfTarget
from shared.config.model.propeller import Propeller
from shared.config.model.roll import Roll
from shared.config.model.rudder import Rudder
from shared.config.model.sonar import Sonars
from shared.config.onboard import OnboardSettings

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$"


class ModelProfile(ConfigModel):
    """A ship model's profile, as stored in ``<name>.toml`` and pushed to the boat as
    parameters (see :mod:`shared.protocol.params`)."""

    model_config = ConfigDict(json_schema_extra={"source": "choice"})

    name: str = Field(pattern=NAME_PATTERN)
    """Short identifier: letters, digits, ``_ . -``; at most 64 characters."""
    description: str = ""
    """Free text: what the model is, where its values come from."""
    illustrative: bool = False
    """True when the particulars are plausible placeholders, not a measured model."""
    hull: Hull
    propeller: Propeller
    rudder: Rudder
    hydrodynamics: Hydrodynamics = Hydrodynamics()
    roll: Roll
    sonars: Sonars
    lrf_target: LrfTarget = LrfTarget()
    actuators: Actuators
    speed_control: SpeedControl
    track_control: TrackControl
    estimator: EstimatorSettings = EstimatorSettings()
    limits: Limits
    failsafe: FailsafeSettings = FailsafeSettings()
    link: LinkSettings
    onboard: OnboardSettings | None = None
    """Deployment settings of the onboard agent (tank, run logs, loop, link transport,
    devices); only a boat's configuration has them, and they are not model parameters."""

    @model_validator(mode="after")
    def _cross_checks(self) -> ModelProfile:
        if self.limits.max_rudder_deg > self.rudder.max_deg:
            raise ValueError(
                f"limits.max_rudder_deg = {self.limits.max_rudder_deg} exceeds the rudder's "
                f"travel rudder.max_deg = {self.rudder.max_deg}"
            )
        if self.limits.max_rudder_rate_deg_s > self.rudder.rate_deg_s:
            raise ValueError(
                f"limits.max_rudder_rate_deg_s = {self.limits.max_rudder_rate_deg_s} exceeds "
                f"the servo's rate rudder.rate_deg_s = {self.rudder.rate_deg_s}"
            )
        servo = self.actuators.rudder_servo
        for side in (-1.0, 1.0):
            pulse = servo.centre_us + servo.us_per_deg * side * self.rudder.max_deg
            if not servo.min_us <= pulse <= servo.max_us:
                raise ValueError(
                    f"rudder travel ±{self.rudder.max_deg}° needs a pulse of {pulse:.0f} µs, "
                    f"outside actuators.rudder_servo [{servo.min_us}, {servo.max_us}] µs"
                )
        # the ESC must reach the propeller's top rate inside its pulse limits (ahead, and
        # astern when it may reverse), or the actuators would clip what the speed loop asks
        esc, top = self.actuators.esc, self.propeller.max_rps
        sides = ((1.0, "ahead"), (-1.0, "astern")) if esc.reverse_allowed else ((1.0, "ahead"),)
        for sign, way in sides:
            pulse = esc.unclipped_pulse_us(sign * top)
            if not esc.min_us <= pulse <= esc.max_us:
                span_us = esc.max_us - esc.neutral_us if sign > 0 else esc.neutral_us - esc.min_us
                reach = (span_us - esc.deadband_us) / esc.us_per_rps
                raise ValueError(
                    f"propeller.max_rps = {top:g} {way} needs an ESC pulse of {pulse:.0f} µs, "
                    f"outside actuators.esc [{esc.min_us:g}, {esc.max_us:g}] µs (allowed: "
                    f"max_rps ≤ {reach:.4g}, or a smaller us_per_rps or deadband_us)"
                )
        # radii of gyration beyond these are not a ship (k_zz ≈ 0.25 L and k_xx ≈ 0.4 B are
        # usual; ITTC 7.5-02-07-04.1 and SIMMAN 2008 data)
        if self.hull.yaw_gyradius_m >= 0.5 * self.hull.length_pp_m:
            raise ValueError(
                f"hull.yaw_gyradius_m = {self.hull.yaw_gyradius_m} is not physical "
                f"(allowed: < 0.5 L = {0.5 * self.hull.length_pp_m}; ≈ 0.25 L is usual)"
            )
        if self.roll.roll_gyradius_m >= 0.6 * self.hull.beam_m:
            raise ValueError(
                f"roll.roll_gyradius_m = {self.roll.roll_gyradius_m} is not physical "
                f"(allowed: < 0.6 B = {0.6 * self.hull.beam_m:.3f}; ≈ 0.4 B is usual)"
            )
        half_width = self.hull.beam_m / 2.0
        for name, s in (("port", self.sonars.port), ("starboard", self.sonars.starboard)):
            if abs(s.x_m) > self.hull.length_pp_m / 2.0 or abs(s.y_m) > half_width * 1.5:
                raise ValueError(
                    f"sonars.{name} at ({s.x_m}, {s.y_m}) m is off the hull "
                    f"(allowed: |x_m| ≤ L/2, |y_m| ≤ 0.75 B)"
                )
        return self
