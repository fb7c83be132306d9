"""A run's preview: the run as set up, flown on the virtual tank by the same ``Pilot``.

The run's settings (``RunConfig``: speed, track offset, waves, start and end x) become a
closed-loop scenario (``onboard/sim/closed_loop.py``): the model released from rest in the
start zone, the pilot ending the run at ``end_x_m`` and braking to rest, the sensors
simulated with a fixed seed. What comes back (``shared.twin.Prediction``) is measured the way
the run will be judged: the track error between ``start_x_m`` and ``end_x_m`` against the
allowance (B/10 calm, B/4 in waves), the wall and tank-end margins, the rudder against its
limit, and warnings in words.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from onboard.sim.closed_loop import ClosedLoopRun, FloatArray, RunResult, Series
from onboard.sim.scenario import Scenario
from shared.config import ModelProfile, RunConfig, Tank, WaveKind
from shared.config.checks import PLATE_ALLOWANCE_BEAMS, WALL_MARGIN_BEAMS
from shared.telemetry import RunState
from shared.twin import PredictedSeries, Prediction

#: Where the model is released from rest (tank x of its reference point, m): the shipped
#: scenarios' 5 m start zone, or the run's start_x_m when that is nearer the LRF, but never
#: with the stern nearer the near end wall than this clearance (assumption: the gap a model
#: placed by hand keeps).
DEFAULT_RELEASE_X_M = 5.0
STERN_CLEARANCE_M = 0.5
#: Longest simulated time a preview runs (s): the cap on its cost (a 600 s run is longer
#: than any tank's; the benchmark measures a 100 s run, docs/TWIN.md).
MAX_PREVIEW_S = 600.0
#: Time given to the braking stop and the rest test after the run's end (s), and to the
#: acceleration from rest, beyond the time the run's length takes at its speed.
STOP_ALLOWANCE_S = 40.0
ACCELERATION_ALLOWANCE_S = 40.0
#: Rate of the series a prediction carries (Hz): 10 Hz draws δ(x) finely at a model's speed.
SERIES_RATE_HZ = 10.0
#: Seed of the simulated sensors' noise in a preview.
PREVIEW_SEED = 1


class PreviewTooSlowError(RuntimeError):
    """The preview ran past its computing-time budget; the message says how far it got."""


def release_x_m(profile: ModelProfile, run: RunConfig) -> float:
    """Where the preview releases the model from rest (m): see :data:`DEFAULT_RELEASE_X_M`."""
    return max(
        profile.hull.length_pp_m / 2.0 + STERN_CLEARANCE_M, min(run.start_x_m, DEFAULT_RELEASE_X_M)
    )


def allowance(profile: ModelProfile, run: RunConfig) -> tuple[float, str]:
    """The run's track allowance (m) and its rule in words: B/10 calm, B/4 in waves."""
    B = profile.hull.beam_m
    if run.waves.kind is WaveKind.REGULAR:
        return WALL_MARGIN_BEAMS * B, f"B/4 = {WALL_MARGIN_BEAMS * B:.3f} m (regular waves)"
    return PLATE_ALLOWANCE_BEAMS * B, f"B/10 = {PLATE_ALLOWANCE_BEAMS * B:.3f} m (calm water)"


def preview_scenario(profile: ModelProfile, tank: Tank, run: RunConfig) -> Scenario:
    """The closed-loop scenario that flies ``run``."""
    x0 = release_x_m(profile, run)
    length_s = (run.end_x_m - x0) / run.speed_mps
    duration = min(MAX_PREVIEW_S, length_s + ACCELERATION_ALLOWANCE_S + STOP_ALLOWANCE_S)
    return Scenario(
        name="preview",
        model=profile.name,
        tank=tank.name,
        speed_mps=run.speed_mps,
        track_offset_m=run.track_offset_m,
        duration_s=duration,
        start_x_m=x0,
        settle_s=0.0,
        run_end_x_m=run.end_x_m,
        estimator=profile.estimator.kind,
        seed=PREVIEW_SEED,
        waves=run.waves,
    )


def fly(
    profile: ModelProfile,
    tank: Tank,
    scenario: Scenario,
    *,
    progress: Callable[[float], None] | None = None,
    budget_s: float = math.inf,
    end_x_m: float | None = None,
    hull: ModelProfile | None = None,
) -> tuple[ClosedLoopRun, RunResult]:
    """Step a closed-loop run to its end, telling ``progress`` the share done (by distance
    to ``end_x_m``, then 1), within ``budget_s`` of computing time. ``hull``: the ship the
    physics simulates when it is not the profile's (``ClosedLoopRun``)."""
    run = ClosedLoopRun(scenario, profile=profile, tank=tank, hull=hull)
    wall0 = time.perf_counter()
    x0, x1 = scenario.start_x_m, end_x_m if end_x_m is not None else tank.length_m
    k, told = 0, 0.0
    while not run.step():
        k += 1
        if k % 50:
            continue
        if time.perf_counter() - wall0 > budget_s:
            raise PreviewTooSlowError(
                f"the preview took more than {budget_s:g} s of computing time and was stopped "
                f"at x = {run.state.x_m:.1f} m, {run.state.t_s:.0f} s into the run"
            )
        if progress is not None:
            share = 0.95 * min(max((run.state.x_m - x0) / max(x1 - x0, 1e-9), 0.0), 1.0)
            if share > told:
                told = share
                progress(share)
    result = run.result()
    if progress is not None:
        progress(1.0)
    return run, result


def _thin(s: Series) -> PredictedSeries:
    step = max(1, round(50.0 / SERIES_RATE_HZ))
    idx = slice(None, None, step)

    def floats(a: FloatArray) -> list[float]:
        return [float(v) for v in np.nan_to_num(a[idx], nan=0.0)]

    return PredictedSeries(
        rate_hz=SERIES_RATE_HZ,
        t_s=floats(s.t),
        x_m=floats(s.x),
        delta_m=floats(s.delta),
        psi_rad=floats(s.psi),
        speed_mps=floats(s.u),
        roll_rad=floats(s.roll),
        rudder_rad=floats(s.rudder_cmd),
        rps=floats(s.rps_cmd),
        state=[RunState(int(v)).name for v in s.state[idx]],
    )


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def predict(
    profile: ModelProfile,
    tank: Tank,
    run: RunConfig,
    *,
    progress: Callable[[float], None] | None = None,
    budget_s: float = math.inf,
) -> Prediction:
    """The run's prediction (module docstring). The caller has checked the run
    (``shared.config.checks.run_problems``): this flies whatever it is given."""
    scenario = preview_scenario(profile, tank, run)
    loop, result = fly(
        profile, tank, scenario, progress=progress, budget_s=budget_s, end_x_m=run.end_x_m
    )
    s, m = result.series, result.metrics
    running = s.state == float(RunState.RUNNING)
    measured = running & (s.x >= run.start_x_m) & (s.x <= run.end_x_m)
    error = s.delta[measured] - run.track_offset_m
    allow, rule = allowance(profile, run)
    half_free = (tank.width_m - profile.hull.beam_m) / 2.0
    swing = 0.5 * profile.hull.length_pp_m * np.abs(np.sin(s.psi))
    port = half_free + s.delta - swing
    starboard = half_free - s.delta - swing
    limit_deg = profile.limits.max_rudder_deg
    rudder_deg = np.degrees(np.abs(s.rudder_cmd))
    at_limit = rudder_deg >= limit_deg - 1e-6
    max_error = float(np.max(np.abs(error))) if error.size else math.nan
    rest_x = loop.x_disarm if math.isfinite(loop.x_disarm) else math.nan
    end_margin = tank.length_m - (rest_x + 0.5 * profile.hull.length_pp_m)
    failsafes = [f"{f['reason']} at {f['t_s']:.1f} s: {f['detail']}" for f in m["failsafes"]]
    warnings = _warnings(profile, tank, result, loop, max_error, allow, rule, at_limit, s)
    return Prediction(
        profile_name=profile.name,
        speed_mps=run.speed_mps,
        track_offset_m=run.track_offset_m,
        waves=run.waves.kind.value,
        seed=scenario.seed,
        completed=bool(m["completed"]) and bool(m["at_rest"]),
        end_reason=m["reason"],
        start_x_m=scenario.start_x_m,
        allowance_m=allow,
        allowance_rule=rule,
        max_track_error_m=_finite(max_error),
        rms_track_error_m=_finite(float(np.sqrt(np.mean(error**2)))) if error.size else None,
        allowance_met=bool(math.isfinite(max_error) and max_error <= allow),
        band_m=allow,
        mean_speed_mps=_finite(float(np.mean(s.u[measured]))) if measured.any() else None,
        max_roll_deg=float(np.degrees(np.max(np.abs(s.roll)))) if s.roll.size else 0.0,
        sonar_rejected_pct=float(m["sonar_rejected_pct"]),
        braking_start_x_m=_finite(loop.x_stop_start),
        rest_x_m=_finite(rest_x),
        wall_margin_port_m=float(np.min(port)),
        wall_margin_starboard_m=float(np.min(starboard)),
        tank_end_margin_m=_finite(end_margin),
        max_rudder_deg=float(np.max(rudder_deg)) if rudder_deg.size else 0.0,
        rudder_limit_deg=limit_deg,
        rudder_at_limit_s=float(np.sum(at_limit & running)) / scenario.loop_rate_hz,
        failsafes=failsafes,
        warnings=warnings,
        simulated_s=float(s.t[-1]) if s.t.size else 0.0,
        wall_time_s=result.wall_time_s,
        series=_thin(s),
    )


def _warnings(
    profile: ModelProfile,
    tank: Tank,
    result: RunResult,
    loop: ClosedLoopRun,
    max_error: float,
    allow: float,
    rule: str,
    at_limit: npt.NDArray[np.bool_],
    s: Series,
) -> list[str]:
    m, out = result.metrics, []
    reason = str(m["reason"])
    if "wall" in reason and "hull touched" in reason:
        out.append(f"hits a wall: the {reason}")
    margin = profile.failsafe.tank_end_margin_m
    if math.isfinite(loop.x_disarm):
        bow = loop.x_disarm + 0.5 * profile.hull.length_pp_m
        if bow > tank.length_m - margin:
            out.append(
                f"ends past the tank end: the bow comes to rest at x = {bow:.2f} m, "
                f"{bow - (tank.length_m - margin):.2f} m beyond the tank-end margin "
                f"(tank length {tank.length_m:g} m − failsafe.tank_end_margin_m {margin:g} m)"
            )
    limit = profile.limits.max_rudder_deg
    if at_limit.any():
        seconds = float(np.sum(at_limit)) / result.scenario.loop_rate_hz
        x_first = float(s.x[np.flatnonzero(at_limit)[0]])
        out.append(
            f"rudder beyond its limit: the autopilot asks for more than limits.max_rudder_deg "
            f"= {limit:g}° for {seconds:.1f} s, first at x = {x_first:.1f} m"
        )
    if math.isfinite(max_error) and max_error > allow:
        out.append(
            f"outside the allowance: the track error reaches {max_error:.3f} m, beyond {rule}"
        )
    for f in m["failsafes"]:
        out.append(f"failsafe {f['reason']} trips {f['t_s']:.1f} s into the run: {f['detail']}")
    if not m["completed"] and "wall" not in reason:
        out.append(f"the run does not complete: {reason}")
    elif m["completed"] and not m["at_rest"]:
        out.append(f"the model is not at rest when the pilot disarms ({reason})")
    return out
