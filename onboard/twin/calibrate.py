"""The profile change identification proposes: the Nomoto K and T the autopilot uses, and
the simulated hull brought to them and to the measured speed ↔ rps, so that the twin's next
preview flies the hull the runs showed.

The yaw response: K and T of the MMG model come from its 5° zig-zag at the runs' speed, as
the boat's own start-up identification does (``onboard/sim/model_quantities.py``). Two hull
values move them: the yaw damping N'_R (K and T both ∝ 1/|N'_R| in the first-order picture)
and the yaw inertia I_zG + J_z (T ∝ it). A few steps bring the
zig-zag's K and T to the identified ones: Newton's method on the logarithms (K is about
twice as sensitive to N'_R as the first-order picture says), J'_z carrying the inertia.

Speed ↔ rps: the resistance R'_0 whose calm-water equilibrium rps at the runs' mean speed is
the mean commanded rps measured there (bisection; the equilibrium rps grows with R'_0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from onboard.sim.manoeuvres import equilibrium_rps, zigzag
from onboard.sim.mmg.params import resolve_mmg
from onboard.sim.model_quantities import NOMOTO_ZIGZAG_DEG
from onboard.sim.nomoto import identify_nomoto
from shared.config import ModelProfile
from shared.twin import SpeedRpsPoint

FloatArray = npt.NDArray[np.float64]

#: Newton steps of the yaw calibration at most (each one 5° zig-zag of the MMG model), the
#: log step of its difference Jacobian, and when K and T are close enough (0.5 %).
CALIBRATION_STEPS = 6
JACOBIAN_STEP = 0.05
CALIBRATION_TOLERANCE = 0.005


def _with(profile: ModelProfile, changes: dict[str, float]) -> ModelProfile:
    data: dict[str, Any] = profile.model_dump(mode="python")
    for dotted, value in changes.items():
        node = data
        *path, leaf = dotted.split(".")
        for part in path:
            if node.get(part) is None:
                node[part] = {}
            node = node[part]
        node[leaf] = value
    return ModelProfile.model_validate(data)


def zigzag_nomoto(profile: ModelProfile, speed_mps: float) -> tuple[float, float]:
    """K (1/s) and T (s) of the profile's MMG model from its 5° zig-zag at ``speed_mps``."""
    rec = zigzag(profile, NOMOTO_ZIGZAG_DEG, speed_mps=speed_mps).record
    fit = identify_nomoto(rec.t, rec.rudder, rec.r)
    return fit.K, fit.T


def yaw_hull(
    profile: ModelProfile, speed_mps: float, k_per_s: float, t_s: float
) -> dict[str, float]:
    """N'_R and J'_z that give the MMG model the Nomoto ``k_per_s``, ``t_s`` (docstring)."""
    mmg = resolve_mmg(profile)
    n_r0 = mmg.derivatives["N_R"]
    scale_jz = mmg.half_rho_L_d * mmg.L**3
    inertia0 = mmg.I_zG + mmg.J_z

    def hull(theta: FloatArray) -> dict[str, float]:
        # N'_R × e^θ0, (I_zG + J_z) × e^θ1; J_z ≥ 0 and J'_z ≤ 1 as the profile allows
        jz = min(max(math.exp(theta[1]) * inertia0 - mmg.I_zG, 0.0) / scale_jz, 1.0)
        return {
            "hydrodynamics.derivatives.N_R": round(n_r0 * math.exp(theta[0]), 6),
            "hydrodynamics.j_z_nd": round(jz, 6),
        }

    target = np.log([k_per_s, t_s])

    def response(theta: FloatArray) -> FloatArray:
        return np.log(zigzag_nomoto(_with(profile, hull(theta)), speed_mps))

    theta = np.zeros(2)
    y = response(theta)
    jac = np.empty((2, 2))  # ∂(log K, log T)/∂θ by differences, then Broyden's updates
    for j in range(2):
        step = np.zeros(2)
        step[j] = JACOBIAN_STEP
        jac[:, j] = (response(theta + step) - y) / JACOBIAN_STEP
    for _ in range(CALIBRATION_STEPS):
        if np.max(np.abs(y - target)) < CALIBRATION_TOLERANCE:
            break
        step = np.clip(np.linalg.solve(jac, target - y), -0.5, 0.5)
        y_new = response(theta + step)
        jac += np.outer((y_new - y) - jac @ step, step) / float(step @ step)
        theta, y = theta + step, y_new
    return hull(theta)


def resistance_for(profile: ModelProfile, speed_mps: float, rps: float) -> float | None:
    """R'_0 whose equilibrium rps at ``speed_mps`` is ``rps`` (None: none in 0.2–5 × the
    present one gives it)."""
    r0 = resolve_mmg(profile).derivatives["R_0"]

    def excess(value: float) -> float:
        try:
            return equilibrium_rps(_with(profile, {"hydrodynamics.derivatives.R_0": value}),
                                   speed_mps) - rps  # fmt: skip
        except ValueError:
            return math.inf  # more than the propeller can give: too much resistance

    lo, hi = 0.2 * r0, min(5.0 * r0, 1.0)
    if excess(lo) > 0.0 or excess(hi) < 0.0:
        return None
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) < 0.0 else (lo, mid)
    return round(0.5 * (lo + hi), 6)


def proposal(
    profile: ModelProfile,
    speed_mps: float,
    k_per_s: float,
    t_s: float,
    points: Sequence[SpeedRpsPoint],
) -> tuple[dict[str, float], dict[str, float | None]]:
    """(changes, previous): dotted profile field → proposed value, and the values replaced."""
    mmg = resolve_mmg(profile)
    changes = {
        "estimator.nomoto_k_per_s": round(k_per_s, 6),
        "estimator.nomoto_t_s": round(t_s, 6),
        **yaw_hull(profile, speed_mps, k_per_s, t_s),
    }
    previous: dict[str, float | None] = {
        "estimator.nomoto_k_per_s": profile.estimator.nomoto_k_per_s,
        "estimator.nomoto_t_s": profile.estimator.nomoto_t_s,
        "hydrodynamics.derivatives.N_R": mmg.derivatives["N_R"],
        "hydrodynamics.j_z_nd": mmg.J_z / (mmg.half_rho_L_d * mmg.L**3),
    }
    if points:
        u = sum(p.speed_mps * p.duration_s for p in points) / sum(p.duration_s for p in points)
        n = sum(p.rps * p.duration_s for p in points) / sum(p.duration_s for p in points)
        r0 = resistance_for(_with(profile, changes), u, n)
        if r0 is not None:
            changes["hydrodynamics.derivatives.R_0"] = r0
            previous["hydrodynamics.derivatives.R_0"] = mmg.derivatives["R_0"]
    return changes, previous


def apply_changes(profile: ModelProfile, changes: dict[str, float]) -> ModelProfile:
    """``profile`` with ``changes`` (dotted field → value), re-validated."""
    return _with(profile, changes)
