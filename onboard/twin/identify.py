"""What archived onboard logs teach about the model: its yaw response (Nomoto K and T) and
speed ↔ rps.

From each log (``shared.runlog``): the loop steps while RUNNING at a steady speed (within
:data:`STEADY_SPEED_SHARE` of the median), the commanded rudder and propeller rate
(``control``), the estimator's bias-corrected yaw rate (``heading.r_rad_s``) and speed
(``speed.u_mps``). The hull's yaw damping and inertia are fitted to all runs at once by
replaying them on the MMG model (``yaw_fit.py``, which says why not a first-order fit);
K and T are the fitted hull's. Speed ↔ rps: the mean speed and rps of each run's stretch.

A run without enough rudder activity, or too short for the yaw response to show, teaches
nothing: it is refused with the excitation it measured and the excitation a fit needs; when
no run is left, nothing is proposed. What is proposed: ``calibrate.py``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from onboard.sim.closed_loop import FloatArray
from onboard.twin.calibrate import apply_changes, proposal
from onboard.twin.yaw_fit import YawRecord, fit_yaw
from shared.config import ModelProfile
from shared.runlog import RunLogError, read_run_log
from shared.telemetry import RunState
from shared.twin import Identification, RunFit, RunLogSource, SpeedRpsPoint

BoolArray = npt.NDArray[np.bool_]

#: A steady stretch: speed within this share of its mean (assumption: 10 %, since K ∝ U
#: and T ∝ 1/U, a 10 % spread of speed is a 10 % spread of K and T).
STEADY_SPEED_SHARE = 0.10
#: Least RMS rudder activity about its mean a fit accepts (deg): a run with an offset change
#: moves it by more, course keeping on a straight track by less (assumption, from the
#: trawler's simulated runs; the identification tests use it).
MIN_EXCITATION_DEG = 0.5
#: Least duration of the fitted stretch, in Nomoto time constants of the profile
#: (assumption: five, for the response to settle several times).
MIN_DURATION_T = 5.0
#: Least r² the replayed yaw rate must reach for a proposal.
MIN_R2 = 0.5


def _running_steady(log_cols: dict[str, dict[str, FloatArray]]) -> BoolArray:
    """A mask over the control steps: RUNNING and at a steady speed."""
    t = log_cols["control"]["t_s"]
    rs = log_cols["run_state"]
    state = np.full(t.size, -1.0)
    if rs["t_s"].size:
        idx = np.searchsorted(rs["t_s"], t, side="right") - 1
        ok = idx >= 0
        state[ok] = rs["state"][idx[ok]]
    running: BoolArray = state == float(RunState.RUNNING)
    u = np.interp(t, log_cols["speed"]["t_s"], log_cols["speed"]["u_mps"])
    if not running.any():
        return running
    mean = float(np.median(u[running]))
    steady: BoolArray = np.abs(u - mean) <= STEADY_SPEED_SHARE * max(mean, 1e-9)
    return running & steady


def _longest(mask: BoolArray) -> slice:
    best, start, best_len = slice(0, 0), None, 0
    for i, v in enumerate([*mask.tolist(), False]):
        if v and start is None:
            start = i
        elif not v and start is not None:
            if i - start > best_len:
                best, best_len = slice(start, i), i - start
            start = None
    return best


def _stretch(
    src: RunLogSource, t_needed_s: float
) -> tuple[RunFit, SpeedRpsPoint | None, YawRecord | None]:
    """One run's steady running stretch, its speed ↔ rps point and its yaw record (None:
    refused, the reason in the fit)."""

    def refused(why: str, n: int = 0, dur: float = 0.0, u: float = 0.0, exc: float = 0.0) -> RunFit:
        return RunFit(source=src.name, run_id=src.run_id, samples=n, duration_s=dur,
                      speed_mps=u, rudder_excitation_deg=exc, refused=why)  # fmt: skip

    try:
        log = read_run_log(src.data)
    except RunLogError as bad:
        return refused(f"not a readable onboard log: {bad}"), None, None
    missing = [n for n in ("control", "heading", "speed", "run_state") if not log.count(n)]
    if missing:
        return refused(f"the log has no {', '.join(missing)} records"), None, None
    wanted = {"control": ("t_s", "rudder_cmd_rad", "rps_cmd"), "heading": ("t_s", "r_rad_s"),
              "speed": ("t_s", "u_mps"), "run_state": ("t_s", "state")}  # fmt: skip
    cols = {
        name: {f: np.asarray(log.columns(name)[f], dtype=np.float64) for f in fields}
        for name, fields in wanted.items()
    }
    ctl = cols["control"]
    seg = _longest(_running_steady(cols))
    t = ctl["t_s"][seg]
    if t.size < 2:
        return refused("the log has no running stretch at a steady speed"), None, None
    rudder = ctl["rudder_cmd_rad"][seg]
    r = np.interp(t, cols["heading"]["t_s"], cols["heading"]["r_rad_s"])
    u_all = np.interp(t, cols["speed"]["t_s"], cols["speed"]["u_mps"])
    u = float(np.mean(u_all))
    dur = float(t[-1] - t[0])
    excitation = math.degrees(float(np.std(rudder)))
    point = SpeedRpsPoint(source=src.name, speed_mps=u, rps=float(np.mean(ctl["rps_cmd"][seg])),
                          duration_s=dur)  # fmt: skip
    if excitation < MIN_EXCITATION_DEG or dur < t_needed_s:
        why = (
            f"too straight or too short to excite the yaw response: rudder {excitation:.2f}° "
            f"RMS over {dur:.1f} s at a steady speed, a fit needs at least "
            f"{MIN_EXCITATION_DEG:g}° RMS over {t_needed_s:.1f} s"
        )
        return refused(why, t.size, dur, u, excitation), point, None
    fit = RunFit(source=src.name, run_id=src.run_id, samples=t.size, duration_s=dur,
                 speed_mps=u, rudder_excitation_deg=excitation)  # fmt: skip
    return fit, point, YawRecord(t, rudder, ctl["rps_cmd"][seg], float(u_all[0]), r)


def identify_from_logs(profile: ModelProfile, logs: Sequence[RunLogSource]) -> Identification:
    """K, T and speed ↔ rps from ``logs``, and the profile they propose (module docstring)."""
    from onboard.sim.model_quantities import model_quantities

    sources = [s.name for s in logs]
    run_ids = [s.run_id for s in logs if s.run_id is not None]
    speed0 = max(0.1 * profile.limits.max_speed_mps, 1e-3)
    if not logs:
        return Identification(ok=False, reason="no run logs given", sources=[], run_ids=[],
                              excitation_deg=0.0, excitation_needed_deg=MIN_EXCITATION_DEG,
                              runs=[], speed_rps=[])  # fmt: skip
    fits, points, records = [], [], []
    for src in logs:
        t_prof = model_quantities(profile, _log_speed(src) or speed0).nomoto_t_s
        fit, point, record = _stretch(src, MIN_DURATION_T * t_prof)
        fits.append(fit)
        if point is not None:
            points.append(point)
        if record is not None:
            records.append(record)
    best_exc = max((f.rudder_excitation_deg for f in fits), default=0.0)
    common = {"sources": sources, "run_ids": run_ids, "excitation_deg": best_exc,
              "excitation_needed_deg": MIN_EXCITATION_DEG, "runs": fits,
              "speed_rps": points}  # fmt: skip
    if not records:
        why = "; ".join(f"{f.source}: {f.refused}" for f in fits)
        return Identification(ok=False, reason=f"nothing learnt, nothing proposed: {why}", **common)
    yaw = fit_yaw(profile, records)
    if not yaw.r2 >= MIN_R2:
        why = (
            f"the fitted hull explains too little of the yaw rate (r² = {yaw.r2:.2f} < {MIN_R2:g})"
        )
        return Identification(ok=False, reason=f"nothing proposed: {why}", r2=yaw.r2, **common)
    good = [f for f in fits if f.refused is None]
    U = float(np.mean([f.speed_mps for f in good]))
    good_points = [p for p in points if p.source in {f.source for f in good}]
    changes, previous, (K, T) = proposal(profile, U, yaw.changes, good_points)
    data = apply_changes(profile, changes).model_dump(mode="json")
    names = ", ".join(f.source for f in good)
    return Identification(
        ok=True,
        reason=f"K = {K:.4g} 1/s, T = {T:.4g} s at {U:.3f} m/s from {names} (r² = {yaw.r2:.3f})",
        nomoto_k_per_s=K,
        nomoto_t_s=T,
        r2=yaw.r2,
        rms_residual_rad_s=yaw.rms_residual_rad_s,
        rudder_offset_deg=math.degrees(yaw.rudder_offset_rad),
        speed_mps=U,
        previous=previous,
        changes=changes,
        proposed_profile=data,
        **common,
    )


def _log_speed(src: RunLogSource) -> float | None:
    """The run's speed setpoint from the log's header, when it is readable."""
    try:
        run = read_run_log(src.data).header.metadata.get("run", {})
    except RunLogError:
        return None
    value = run.get("speed_setpoint_mps") if isinstance(run, dict) else None
    return float(value) if isinstance(value, int | float) and value > 0 else None
