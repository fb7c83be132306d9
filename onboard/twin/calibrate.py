"""The profile change identification proposes (docs/TWIN.md): the hull the runs showed
(``yaw_fit.py``: the yaw damping N'_R and inertia J'_z), the Nomoto K and T the autopilot
uses, taken from that hull's 5° zig-zag at the runs' speed as the boat's own start-up
identification does (``onboard/sim/model_quantities.py``), and the resistance R'_0 whose
calm-water equilibrium rps at the runs' mean speed is the mean commanded rps measured there
(bisection; the equilibrium rps grows with R'_0), so that the twin's next preview flies the
hull the runs showed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from onboard.sim.manoeuvres import equilibrium_rps, zigzag
from onboard.sim.mmg.params import resolve_mmg
from onboard.sim.model_quantities import NOMOTO_ZIGZAG_DEG
from onboard.sim.nomoto import identify_nomoto
from shared.config import ModelProfile
from shared.twin import SpeedRpsPoint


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
    hull: dict[str, float],
    points: Sequence[SpeedRpsPoint],
) -> tuple[dict[str, float], dict[str, float | None], tuple[float, float]]:
    """(changes, previous, (K, T)): dotted profile field → proposed value, the values they
    replace, and the fitted hull's Nomoto K (1/s) and T (s) at ``speed_mps``."""
    mmg = resolve_mmg(profile)
    k, t = zigzag_nomoto(_with(profile, hull), speed_mps)
    changes = {"estimator.nomoto_k_per_s": round(k, 6), "estimator.nomoto_t_s": round(t, 6),
               **hull}  # fmt: skip
    previous: dict[str, float | None] = {
        "estimator.nomoto_k_per_s": profile.estimator.nomoto_k_per_s,
        "estimator.nomoto_t_s": profile.estimator.nomoto_t_s,
        "hydrodynamics.derivatives.N_R": mmg.derivatives["N_R"],
        "hydrodynamics.j_z_nd": round(mmg.J_z / (mmg.half_rho_L_d * mmg.L**3), 6),
    }
    if points:
        u = sum(p.speed_mps * p.duration_s for p in points) / sum(p.duration_s for p in points)
        n = sum(p.rps * p.duration_s for p in points) / sum(p.duration_s for p in points)
        r0 = resistance_for(_with(profile, changes), u, n)
        if r0 is not None:
            changes["hydrodynamics.derivatives.R_0"] = r0
            previous["hydrodynamics.derivatives.R_0"] = mmg.derivatives["R_0"]
    return changes, previous, (k, t)


def apply_changes(profile: ModelProfile, changes: dict[str, float]) -> ModelProfile:
    """``profile`` with ``changes`` (dotted field → value), re-validated."""
    return _with(profile, changes)
