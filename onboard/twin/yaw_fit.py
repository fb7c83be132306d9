"""The hull's yaw response fitted to logged runs: the MMG model driven by the logged rudder.

A first-order Nomoto fit to a run under the track controller sees mostly the fast part of
the yaw response (the controller acts within a few seconds), where the sway–yaw coupling a
first-order model leaves out dominates: on the trawler, runs with an offset change give the
right K/T but K and T each about three times too small, and runs without one scatter. So the
twin fits the hull, not the Nomoto model: the MMG model of the profile
(``onboard/sim/ship.py``) is driven by each run's logged rudder commands and propeller rates
from the run's own speed and yaw rate, and three numbers are fitted by least squares on the
yaw rate (the estimator's, ``heading.r_rad_s``): a factor on the yaw damping N'_R, a factor
on the yaw inertia I_zG + J_z, and a rudder offset (the asymmetry every model has). K and T
are then the fitted hull's own, from its 5° zig-zag at the runs' speed, as the boat
identifies them at start-up (``onboard/sim/model_quantities.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from onboard.actuation import ActuatorCommand
from onboard.sim.mmg.params import resolve_mmg
from onboard.sim.ship import ShipSim
from onboard.sim.state import TrueState
from shared.config import ModelProfile

FloatArray = npt.NDArray[np.float64]
#: Step of the replayed runs (s): one loop step, as the closed loop calls the ship.
REPLAY_STEP_S = 0.02
#: Longest stretch of a run replayed (s): a minute shows the yaw response many times over,
#: and the open-loop replay's heading drifts from the run's beyond it.
MAX_REPLAY_S = 60.0
#: Difference steps of the fit's Jacobian: log factors of damping and inertia, offset (rad).
JACOBIAN_STEPS = (0.02, 0.02, 1e-3)


@dataclass(frozen=True)
class YawRecord:
    """One run's fitted stretch: time (s), rudder command (rad), rps command (rev/s), the
    speed at its start (m/s) and the logged yaw rate (rad/s)."""

    t_s: FloatArray
    rudder_rad: FloatArray
    rps: FloatArray
    u0_mps: float
    r_rad_s: FloatArray


@dataclass(frozen=True)
class YawFit:
    """The fitted hull: its profile changes, the rudder offset, r² on the yaw rate."""

    changes: dict[str, float]
    rudder_offset_rad: float
    r2: float
    rms_residual_rad_s: float


def hull_changes(profile: ModelProfile, log_damping: float, log_inertia: float) -> dict[str, float]:
    """N'_R × e^log_damping and the yaw inertia (I_zG + J_z) × e^log_inertia, as the
    profile's fields (J'_z within the profile's 0 ≤ J'_z ≤ 1)."""
    mmg = resolve_mmg(profile)
    inertia = math.exp(log_inertia) * (mmg.I_zG + mmg.J_z)
    jz_nd = min(max(inertia - mmg.I_zG, 0.0) / (mmg.half_rho_L_d * mmg.L**3), 1.0)
    return {
        "hydrodynamics.derivatives.N_R": round(mmg.derivatives["N_R"] * math.exp(log_damping), 6),
        "hydrodynamics.j_z_nd": round(jz_nd, 6),
    }


def replay(hull: ModelProfile, rec: YawRecord, rudder_offset_rad: float = 0.0) -> FloatArray:
    """The hull's yaw rate under the record's commands (rad/s, at the record's times)."""
    t = rec.t_s
    first = ActuatorCommand(float(rec.rudder_rad[0]) + rudder_offset_rad, float(rec.rps[0]))
    start = TrueState(0.0, 0.0, 0.0, 0.0, rec.u0_mps, 0.0, float(rec.r_rad_s[0]),
                      rudder_rad=first.rudder_rad)  # fmt: skip
    sim = ShipSim(hull, initial=start, speed_mps=rec.u0_mps)
    out = np.empty_like(t)
    out[0] = start.r_rad_s
    for i in range(t.size - 1):
        cmd = ActuatorCommand(float(rec.rudder_rad[i]) + rudder_offset_rad, float(rec.rps[i]))
        out[i + 1] = sim.step(cmd, float(t[i + 1] - t[i])).r_rad_s
    return out


def _thinned(rec: YawRecord) -> YawRecord:
    """The record at :data:`REPLAY_STEP_S`, at most :data:`MAX_REPLAY_S` long."""
    t = rec.t_s - rec.t_s[0]
    keep = t <= MAX_REPLAY_S
    grid = np.arange(0.0, float(t[keep][-1]), REPLAY_STEP_S)
    idx = np.minimum(np.searchsorted(t, grid, side="right") - 1, t.size - 1)
    return YawRecord(grid, rec.rudder_rad[idx], rec.rps[idx], rec.u0_mps,
                     np.interp(grid, t, rec.r_rad_s))  # fmt: skip


def fit_yaw(profile: ModelProfile, records: Sequence[YawRecord]) -> YawFit:
    """The hull's yaw damping and inertia factors and the rudder offset that best replay
    ``records`` (module docstring)."""
    from onboard.twin.calibrate import apply_changes

    recs = [_thinned(r) for r in records]
    measured = np.concatenate([r.r_rad_s for r in recs])
    # residuals in units of the yaw rate's spread: a model's yaw rates are a few mrad/s,
    # too small for the solver's default tolerances
    scale = max(float(np.std(measured)), 1e-9)

    def residual(theta: FloatArray) -> FloatArray:
        hull = apply_changes(profile, hull_changes(profile, theta[0], theta[1]))
        replayed = np.concatenate([replay(hull, r, theta[2]) for r in recs])
        out: FloatArray = (replayed - measured) / scale
        return out

    def jacobian(theta: FloatArray) -> FloatArray:
        # forward differences of fixed size: the profile's fields are rounded (6 decimals),
        # so the solver's own steps of 1e-8 would see no change
        base = residual(theta)
        cols = []
        for j, h in enumerate(JACOBIAN_STEPS):
            step = np.zeros(3)
            step[j] = h
            cols.append((residual(theta + step) - base) / h)
        return np.column_stack(cols)

    sol = least_squares(residual, np.zeros(3), jac=jacobian, x_scale=np.array([0.1, 0.1, 0.01]),
                        xtol=1e-3, max_nfev=20)  # fmt: skip
    res = sol.fun * scale
    ss_res = float(res @ res)
    ss_tot = float(np.sum((measured - measured.mean()) ** 2))
    return YawFit(
        changes=hull_changes(profile, float(sol.x[0]), float(sol.x[1])),
        rudder_offset_rad=float(sol.x[2]),
        r2=1.0 - ss_res / ss_tot if ss_tot > 0.0 else math.nan,
        rms_residual_rad_s=math.sqrt(ss_res / max(res.size, 1)),
    )
