"""The tuning report's figures, as PNG files (matplotlib, Agg backend, imported lazily: the
onboard install has no matplotlib).

- ``identification.png``: the zig-zag record (rudder and heading) and the measured yaw rate
  against the fitted Nomoto model's;
- ``candidates.png``: each candidate's mean cost, split into its terms, best first; the
  ruled-out candidates marked;
- ``best_runs.png``: δ − δ_ref, ψ and the rudder against time for the chosen gains, one
  column per scenario, every seed, with the allowance and the settling time marked.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from onboard.sim.plots import REPORT_DPI, REPORT_WIDTH_IN, pyplot
from onboard.tune.cost import TERM_NAMES
from onboard.tune.pipeline import TuneResult
from onboard.tune.scenarios import SETTLE_S
from shared.track_view import view_half_height_m

TERM_LABELS = {
    "track_max": "max |e_δ| / δ_a",
    "track_rms": "rms e_δ / δ_a",
    "heading_rms": "rms ψ / ψ_a",
    "rudder_rate": "rms θ̇ / θ̇_max",
    "overshoot": "step overshoot",
}


def plot_identification(result: TuneResult, path: str | Path) -> Path:
    """The design zig-zag and the fitted Nomoto yaw rate."""
    plt = pyplot()
    ident = result.identification
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(REPORT_WIDTH_IN, 5.5), sharex=True)
    ax1.plot(ident.t, np.degrees(ident.rudder), label="rudder δ_R")
    ax1.plot(ident.t[: ident.psi.size], np.degrees(ident.psi[: ident.t.size]), label="heading ψ")
    ax1.set_ylabel("δ_R, ψ, + starboard (deg)", fontsize=8)
    ax1.legend(loc="upper right", fontsize=7)
    ax1.grid(True, alpha=0.3)
    ax1.set_title(
        f"model {result.request.profile.name}: {ident.angle_deg:g}°/{ident.angle_deg:g}° "
        f"zig-zag at {ident.speed_mps:.3f} m/s ({ident.rps:.2f} rev/s)",
        fontsize=8,
    )
    ax2.plot(ident.t, np.degrees(ident.rate), label="yaw rate r, MMG model")
    ax2.plot(ident.t, np.degrees(ident.fitted), "--", label="Nomoto T ṙ + r = K δ_R, fitted")
    ax2.set_xlabel("time (s)", fontsize=8)
    ax2.set_ylabel("yaw rate r (deg/s)", fontsize=8)
    ax2.legend(loc="upper right", fontsize=7)
    ax2.grid(True, alpha=0.3)
    ax2.set_title(
        f"K = {ident.K_per_s:.4g} 1/s, T = {ident.T_s:.4g} s (K' {ident.K_nd:.3g}, "
        f"T' {ident.T_nd:.3g}), r² = {ident.r2:.3f}",
        fontsize=8,
    )
    for ax in (ax1, ax2):
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=REPORT_DPI)
    plt.close(fig)
    return out


def plot_candidates(result: TuneResult, path: str | Path) -> Path:
    """Mean cost per candidate, stacked by term, best at the top."""
    plt = pyplot()
    order = list(result.order)
    names = [result.candidates[i].name for i in order]
    height_in = max(3.0, 1.6 + 0.32 * len(order))
    fig, ax = plt.subplots(figsize=(REPORT_WIDTH_IN, height_in))
    y = np.arange(len(order))[::-1]
    feasible_costs = [result.scores[i].cost for i in order if result.scores[i].feasible]
    span = max(feasible_costs) if feasible_costs else 1.0
    left = np.zeros(len(order))
    for name in TERM_NAMES:
        vals = np.array(
            [
                result.scores[i].mean_terms.get(name, 0.0) if result.scores[i].feasible else 0.0
                for i in order
            ]
        )
        ax.barh(y, vals, left=left, label=TERM_LABELS[name])
        left += vals
    for yi, i in zip(y, order, strict=True):
        s = result.scores[i]
        if not s.feasible:
            ax.barh(yi, span, color="0.85", hatch="//", edgecolor="0.5")
            ax.text(0.01 * span, yi, "ruled out: " + s.failures[0][:60], va="center", fontsize=7)
        elif not s.meets_allowances:
            ax.text(s.cost, yi, "  outside allowance", va="center", fontsize=7, color="C3")
    ax.set_xlim(0.0, 1.15 * max(float(left.max()), span))  # room for the "chosen" mark
    ax.set_yticks(y)
    ax.set_yticklabels(names, fontsize=8)
    if result.chosen is not None:
        k = order.index(result.chosen)
        ax.get_yticklabels()[k].set_fontweight("bold")
        ax.annotate(
            "chosen",
            (result.scores[result.chosen].cost, y[k]),
            xytext=(6, 0),
            textcoords="offset points",
            va="center",
            fontsize=8,
            fontweight="bold",
        )
    ax.set_xlabel("mean cost J over the scenario set (–, lower is better)", fontsize=8)
    ax.set_title(f"model {result.request.profile.name}: candidates, best first", fontsize=9)
    ax.tick_params(axis="x", labelsize=7)
    handles, labels = ax.get_legend_handles_labels()
    ax.grid(True, axis="x", alpha=0.3)
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7)
    fig.tight_layout(rect=(0.0, 0.55 / height_in, 1.0, 1.0))  # 0.55 in at the foot: legend
    out = Path(path)
    fig.savefig(out, dpi=REPORT_DPI)
    plt.close(fig)
    return out


def _allowance_label(allowance_m: float, beam_m: float, waves: str) -> str:
    """The allowance in the legend: its fraction of the beam (when it is B/10 or B/4) and
    its value, and the conditions."""
    ratio = beam_m / allowance_m if allowance_m > 0 else float("nan")
    frac = f"B/{ratio:.0f} = " if abs(ratio - round(ratio)) < 1e-6 else ""
    return f"allowance ±{frac}{allowance_m:.3f} m ({'waves' if waves != 'calm' else 'calm'})"


def _zoom(ax: object, err_m: float, allowance_m: float) -> bool:
    """The track panel zoomed to the error by the run figures' rule
    (:func:`shared.track_view.view_half_height_m`). True when the allowance is in view."""
    half = view_half_height_m(err_m, allowance_m)
    ax.set_ylim(-half, half)  # type: ignore[attr-defined]
    return allowance_m <= half


def plot_best_runs(result: TuneResult, path: str | Path) -> Path:
    """δ − δ_ref, ψ and rudder against time for the chosen candidate, per scenario: the track
    zoomed to the error, the allowance and the end of settling named in each legend."""
    plt = pyplot()
    keys = list(result.scenarios.keys)
    width = REPORT_WIDTH_IN * max(1.0, len(keys) / 2.0)  # two columns on a report's width
    fig, axes = plt.subplots(3, len(keys), figsize=(width, 7.0), squeeze=False)
    chosen = result.chosen
    beam = result.request.profile.hull.beam_m
    for col, key in enumerate(keys):
        ax_d, ax_p, ax_r = axes[0, col], axes[1, col], axes[2, col]
        case = next(c for c in result.scenarios.runs if c.key == key)
        err = 0.0
        if chosen is not None:
            for s in result.recommended_runs()[0]:
                if s.key != key or s.t.size == 0:
                    continue
                ax_d.plot(s.t, s.delta, lw=1, label=f"seed {s.seed}")
                ax_p.plot(s.t, np.degrees(s.psi), lw=1)
                ax_r.plot(s.t, np.degrees(s.rudder), lw=0.7)
                finite = np.abs(s.delta[np.isfinite(s.delta)])
                err = max(err, float(finite.max()) if finite.size else 0.0)
        a = case.allowance_m
        waves = case.scenario.waves.kind.value
        in_view = _zoom(ax_d, err, a)
        label = _allowance_label(a, beam, waves) + ("" if in_view else ",\nbeyond the view")
        ax_d.axhline(a, color="C3", ls="--", lw=0.8, label=label)
        ax_d.axhline(-a, color="C3", ls="--", lw=0.8)
        settle = case.scenario.settle_s
        for ax in (ax_d, ax_p, ax_r):
            ax.axvline(settle, color="0.4", ls=":", lw=0.8, label=f"end of settling, {settle:g} s")
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=7)
        ax_d.set_title(key, fontsize=8)
        ax_d.set_ylabel("δ − δ_ref (m)", fontsize=8)
        ax_p.set_ylabel("ψ, + bow to starboard (deg)", fontsize=8)
        ax_r.set_ylabel("rudder δ_R (deg)", fontsize=8)
        ax_r.set_xlabel("time from start of run (s)", fontsize=8)
        ax_d.legend(fontsize=6, loc="best")
    name = result.candidates[chosen].name if chosen is not None else "no candidate chosen"
    if result.speed_check is not None and result.speed_check.use_profile:
        name += " + the profile's speed gains"
    fig.suptitle(
        f"model {result.request.profile.name}, {name}\nδ zoomed to the error; "
        f"metrics after the end of settling ({SETTLE_S:g} s)",
        fontsize=9,
    )
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=REPORT_DPI)
    plt.close(fig)
    return out
