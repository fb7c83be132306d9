"""The run's figures after the paper's figures 3–5, for the shore's report and ``tankpilot sim
run --plot`` alike (one copy of the drawing code, two callers).

:class:`RunFigures` is what the figures need, in SI on one time base: the estimates (and,
from the simulator, the truth), setpoints, commands, roll, and every sonar reading with its
fate. The shore fills it from a run archive (:mod:`shore.export.report`), the simulator's
command line from a closed-loop run (``shore/cli/sim_run.py``). The panels:

- trajectory (paper fig. 3, top): the offset δ along the tank around the track setpoint with
  the allowance band of the run's conditions: ±B/4 in waves (the paper's), ±B/10 in calm
  water, B the model's beam (docs/SCENARIOS.md). The view is zoomed to the error
  (:func:`track_view`); a wall is drawn and named only when it falls inside the view;
- each sonar's raw range against time, the readings the estimator used and those it
  rejected marked apart, no-echo readings at the sensor's maximum (paper figs. 4–5);
- ψ with the track law's desired heading, and δ with its setpoint (paper fig. 3, bottom);
- speed against its setpoint; the rudder command (and the propeller's); the roll.

Every panel marks the end of the settle period when the run has one (the simulator's
``settle_s``: the metrics exclude the time before it). The standalone figures are drawn at
the width a report prints them (:data:`REPORT_WIDTH_IN`), so their text is read at its
nominal size; the title names the model, its scale and the date, and a box gives the key
metrics.

matplotlib is imported when a figure is drawn, through the object API (``Figure`` with the
Agg canvas, no pyplot state), so a server can draw reports on several threads.
"""

from __future__ import annotations

import io
import math
import re
import textwrap
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.track_view import view_half_height_m

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: The allowances on the offset from the track: B/4 in waves (the paper's), B/10 in calm
#: water (docs/SCENARIOS.md, docs/TUNING.md), B the model's beam.
WAVES_ALLOWANCE_FRACTION = 0.25
CALM_ALLOWANCE_FRACTION = 0.10
_USED, _REJECTED, _TRUE, _EST = "tab:blue", "tab:red", "tab:blue", "tab:orange"
#: A4 portrait (inches) for the one-page report.
A4_IN = (8.27, 11.69)
#: The width a report prints a figure at (inches): 16 cm, an A4 page's 21 cm less 2.5 cm
#: margins each side (a common report layout), so text is read at the size it is set in.
REPORT_WIDTH_IN = 16.0 / 2.54
#: Resolution of the standalone figures (dots per inch): 300, the usual print resolution.
REPORT_DPI = 300


@dataclass(frozen=True)
class Band:
    """The allowance band around the track setpoint."""

    half_width_m: float
    label: str


def allowance_band(beam_m: float, waves: str) -> Band | None:
    """The band of the run's conditions: ``waves`` is ``regular``, ``calm`` or ``unknown``
    (calm is drawn then, and the label says it was assumed). None without a beam."""
    if not (math.isfinite(beam_m) and beam_m > 0.0):
        return None
    if waves == "regular":
        return Band(WAVES_ALLOWANCE_FRACTION * beam_m, f"±B/4 = ±{0.25 * beam_m:.3f} m (waves)")
    note = "calm water" if waves == "calm" else "calm water assumed: waves not recorded"
    return Band(CALM_ALLOWANCE_FRACTION * beam_m, f"±B/10 = ±{0.1 * beam_m:.3f} m ({note})")


@dataclass(frozen=True)
class Truth:
    """The simulator's true motion on the figures' time base."""

    x_m: FloatArray
    delta_m: FloatArray
    psi_rad: FloatArray
    u_mps: FloatArray


@dataclass(frozen=True)
class Sonar:
    """Every sonar reading: time (s, figures' origin), side (0 port, 1 starboard), range
    (m), used / rejected by the estimator (neither: not judged), no echo."""

    t_s: FloatArray
    side: npt.NDArray[np.int64]
    range_m: FloatArray
    used: BoolArray
    rejected: BoolArray
    no_echo: BoolArray
    judged: bool = True


@dataclass(frozen=True)
class RunFigures:
    """What the figures show. Arrays of the time base ``t_s`` share its length; times are
    seconds from the figures' origin (the start of the run where known)."""

    title: str
    subtitle: str
    tank_width_m: float
    band: Band | None
    t_s: FloatArray
    x_m: FloatArray
    delta_m: FloatArray
    psi_rad: FloatArray
    u_mps: FloatArray
    valid: BoolArray
    track_ref_m: FloatArray
    speed_ref_mps: FloatArray
    psi_ref_rad: FloatArray
    rudder_cmd_rad: FloatArray
    rps_cmd: FloatArray
    roll_rad: FloatArray
    sonar: Sonar
    running_s: tuple[float, float] | None = None
    truth: Truth | None = None
    footer: str = ""
    settle_s: float | None = None
    """End of the settle period, s from the start of the run (None: the run has none)."""
    summary: str = ""
    """The key metrics, a few short lines, for the box on the standalone figures."""


SCALE_PATTERN = re.compile(r"\b1\s*(?::|/)\s*(\d+(?:\.\d+)?)\b")


def model_scale(*texts: object) -> str:
    """The model's scale as ``scale 1/N`` from the first text that states one (a recorded
    ``model_scale`` such as ``"1/15"`` or ``"1:45.714"``, or a profile's description that
    names it), else ``"scale not recorded"``. The profile has no scale field: its hull is
    at model scale, and the scale is only ever stated in words."""
    for text in texts:
        if isinstance(text, (int, float)) and not isinstance(text, bool) and text > 1:
            return f"scale 1/{text:g}"
        m = SCALE_PATTERN.search(text) if isinstance(text, str) else None
        if m:
            return f"scale 1/{m.group(1)}"
    return "scale not recorded"


def track_errors(d: RunFigures) -> FloatArray:
    """Every finite |δ − δ_ref| the track panel draws (estimate where valid, and truth), m."""
    parts = [np.abs(_est(d, d.delta_m) - d.track_ref_m)]
    if d.truth is not None:
        parts.append(np.abs(d.truth.delta_m - d.track_ref_m))
    e: FloatArray = np.concatenate(parts)
    finite: FloatArray = e[np.isfinite(e)]
    return finite


def track_view(d: RunFigures) -> tuple[float, float]:
    """The track panel's y-limits (m): the setpoint's extremes ± the half-height of the zoom
    rule :func:`shared.track_view.view_half_height_m` for the largest error and the band."""
    e = track_errors(d)
    err = float(e.max()) if e.size else 0.0
    half = view_half_height_m(err, d.band.half_width_m if d.band is not None else None)
    ref = d.track_ref_m[np.isfinite(d.track_ref_m)]
    lo, hi = (float(ref.min()), float(ref.max())) if ref.size else (0.0, 0.0)
    return lo - half, hi + half


def settle_x(d: RunFigures) -> float:
    """x along the tank (m) where the settle period ends (NaN when there is none)."""
    if d.settle_s is None or d.t_s.size == 0:
        return math.nan
    x = d.truth.x_m if d.truth is not None else d.x_m
    ok = np.isfinite(x) & np.isfinite(d.t_s)
    if not ok.any() or d.settle_s > float(d.t_s[ok].max()):
        return math.nan
    return float(np.interp(d.settle_s, d.t_s[ok], x[ok]))


def settle_label(d: RunFigures) -> str:
    return f"end of settling, t = {d.settle_s:g} s" if d.settle_s is not None else ""


def offset_summary(d: RunFigures) -> str:
    """The track's key metrics from the figures' data: max and RMS |δ − δ_ref| of the
    estimate (the truth when there is one) while running and after the settle period."""
    delta = d.truth.delta_m if d.truth is not None else _est(d, d.delta_m)
    m = np.isfinite(delta) & np.isfinite(d.track_ref_m)
    if d.running_s is not None:
        m &= (d.t_s >= d.running_s[0]) & (d.t_s <= d.running_s[1])
    if d.settle_s is not None:
        m &= d.t_s >= d.settle_s
    if not m.any():
        return "no track samples while running"
    e = delta[m] - d.track_ref_m[m]
    which = "true" if d.truth is not None else "estimated"
    after = " after settling" if d.settle_s is not None else " while running"
    lines = [
        f"{which} δ{after}:",
        f"max |δ − δ_ref| {1000 * float(np.max(np.abs(e))):.1f} mm",
        f"RMS δ − δ_ref {1000 * float(np.sqrt(np.mean(e**2))):.1f} mm",
    ]
    if d.band is not None:
        inside = float(np.max(np.abs(e))) <= d.band.half_width_m
        lines.append(("within " if inside else "OUTSIDE ") + d.band.label.split(" (")[0])
    return "\n".join(lines)


def _figure(size: tuple[float, float]) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _est(d: RunFigures, a: FloatArray) -> FloatArray:
    """An estimate with its invalid stretches blanked (NaN breaks the line)."""
    return np.where(d.valid, a, np.nan)


def _running(ax: Any, d: RunFigures) -> None:
    if d.running_s is not None:
        ax.axvspan(*d.running_s, color="0.93", zorder=0, lw=0)
    if d.settle_s is not None:
        ax.axvline(d.settle_s, color="0.3", ls=":", lw=1.0, label=settle_label(d))


def _finish(ax: Any, legend: bool = True) -> None:
    ax.grid(alpha=0.3)
    handles, _ = ax.get_legend_handles_labels()
    if legend and handles:
        ax.legend(fontsize=7, loc="best")


def draw_trajectory(ax: Any, d: RunFigures, legend: bool = True) -> None:
    """δ against x, zoomed to the error (:func:`track_view`), the track setpoint, the
    allowance band, the walls when in view and the end of the settle period."""
    lo, hi = track_view(d)
    ax.set_ylim(lo, hi)
    half = d.tank_width_m / 2.0 if math.isfinite(d.tank_width_m) else math.nan
    walls_out = []
    for y, side in ((half, "starboard"), (-half, "port")):
        if not math.isfinite(y):
            continue
        if lo <= y <= hi:
            ax.axhline(y, color="k", lw=1.5)
            ax.annotate(
                f"{side} wall",
                (0.01, y),
                xycoords=("axes fraction", "data"),
                xytext=(0, -9 if y > 0 else 3),
                textcoords="offset points",
                fontsize=7,
            )
        else:
            walls_out.append(y)
    order = np.argsort(d.x_m, kind="stable") if d.x_m.size else np.zeros(0, int)
    x, ref = d.x_m[order], d.track_ref_m[order]
    ax.plot(x, ref, color="0.4", ls="--", lw=0.8, label="track setpoint δ_ref")
    if d.band is not None:
        ax.fill_between(
            x,
            ref - d.band.half_width_m,
            ref + d.band.half_width_m,
            color="tab:green",
            alpha=0.15,
            lw=0,
            label="allowance " + d.band.label,
        )
        for s in (1.0, -1.0):
            ax.plot(x, ref + s * d.band.half_width_m, color="tab:green", lw=0.6)
    if d.truth is not None:
        ax.plot(d.truth.x_m, d.truth.delta_m, color=_TRUE, lw=1.0, label="true δ")
    ax.plot(
        _est(d, d.x_m),
        _est(d, d.delta_m),
        color=_EST if d.truth is not None else _TRUE,
        lw=0.9,
        label="estimated δ",
    )
    xs = settle_x(d)
    if math.isfinite(xs):
        ax.axvline(xs, color="0.3", ls=":", lw=1.0, label=settle_label(d))
    ax.set_xlabel("x along the tank from the LRF (m)")
    ax.set_ylabel("δ, + starboard (m)")
    if walls_out:
        ax.set_title(
            f"zoomed to the error; the walls (δ = ±{abs(walls_out[0]):.2f} m) are outside the view",
            fontsize=7,
            loc="left",
        )
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=6.5, loc="best", ncol=2)


def draw_sonar(ax: Any, d: RunFigures, side: int) -> None:
    """One sonar's raw ranges against time: used, rejected, not judged; no echo marked."""
    name = "port" if side == 0 else "starboard"
    s = d.sonar
    m = s.side == side
    t, r = s.t_s[m], s.range_m[m]
    used, rej, echo = s.used[m], s.rejected[m], s.no_echo[m]
    rest = ~used & ~rej
    if rest.any():
        ax.plot(
            t[rest], r[rest], ".", color="0.5", ms=2, label="raw" if not s.judged else "not judged"
        )
    ax.plot(t[rej & ~echo], r[rej & ~echo], "x", color=_REJECTED, ms=3, label="rejected")
    ax.plot(t[echo], r[echo], "^", color="0.6", ms=3, label="no echo")
    ax.plot(t[used], r[used], ".", color=_USED, ms=2, label="used")
    n = int(m.sum())
    if s.judged:
        pct = 100.0 * float(rej.sum()) / max(n, 1)
        ax.set_title(
            f"{name} sonar: {n} readings, {int(rej.sum())} rejected ({pct:.1f} %)", fontsize=8
        )
    else:
        ax.set_title(f"{name} sonar: {n} readings (no verdicts recorded)", fontsize=8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{name} range (m)")
    _running(ax, d)
    _finish(ax)


def draw_heading(ax: Any, d: RunFigures) -> None:
    """ψ (estimate, truth) and the track law's desired heading, in degrees."""
    if d.truth is not None:
        ax.plot(d.t_s, np.degrees(d.truth.psi_rad), color=_TRUE, lw=0.9, label="true ψ")
    ax.plot(
        d.t_s,
        np.degrees(_est(d, d.psi_rad)),
        color=_EST if d.truth is not None else _TRUE,
        lw=0.8,
        label="estimated ψ",
    )
    if np.isfinite(d.psi_ref_rad).any():
        ax.plot(d.t_s, np.degrees(d.psi_ref_rad), color="0.4", ls="--", lw=0.7, label="desired ψ")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("ψ, + bow to starboard (deg)")
    _running(ax, d)
    _finish(ax)


def draw_offset(ax: Any, d: RunFigures) -> None:
    """δ against time, its setpoint and the allowance band."""
    ax.plot(d.t_s, d.track_ref_m, color="0.4", ls="--", lw=0.8, label="setpoint")
    if d.band is not None:
        ax.fill_between(
            d.t_s,
            d.track_ref_m - d.band.half_width_m,
            d.track_ref_m + d.band.half_width_m,
            color="tab:green",
            alpha=0.15,
            lw=0,
            label="allowance " + d.band.label.split(" (")[0],
        )
    ax.set_ylim(*track_view(d))
    if d.truth is not None:
        ax.plot(d.t_s, d.truth.delta_m, color=_TRUE, lw=0.9, label="true δ")
    ax.plot(
        d.t_s,
        _est(d, d.delta_m),
        color=_EST if d.truth is not None else _TRUE,
        lw=0.8,
        label="estimated δ",
    )
    ax.set_xlabel("t (s)")
    ax.set_ylabel("δ, + starboard (m)")
    _running(ax, d)
    _finish(ax)


def draw_speed(ax: Any, d: RunFigures) -> None:
    """Speed along the tank against its setpoint."""
    if d.truth is not None:
        ax.plot(d.t_s, d.truth.u_mps, color=_TRUE, lw=0.9, label="true u")
    ax.plot(
        d.t_s,
        _est(d, d.u_mps),
        color=_EST if d.truth is not None else _TRUE,
        lw=0.8,
        label="estimated u",
    )
    ax.plot(d.t_s, d.speed_ref_mps, color="0.4", ls="--", lw=0.8, label="setpoint")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("speed along the tank (m/s)")
    _running(ax, d)
    _finish(ax)


def draw_rudder(ax: Any, d: RunFigures, with_propeller: bool = True) -> None:
    """The rudder command in degrees (+ turns to starboard), the propeller's on the right."""
    ax.plot(d.t_s, np.degrees(d.rudder_cmd_rad), color="tab:purple", lw=0.8, label="rudder command")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("rudder, + to starboard (deg)")
    _running(ax, d)
    _finish(ax)
    if with_propeller and np.isfinite(d.rps_cmd).any():
        ax2 = ax.twinx()
        ax2.plot(d.t_s, d.rps_cmd, color="tab:brown", lw=0.7, alpha=0.8)
        ax2.set_ylabel("propeller command (rev/s)", color="tab:brown", fontsize=8)
        ax2.tick_params(axis="y", labelcolor="tab:brown", labelsize=7)


def draw_roll(ax: Any, d: RunFigures) -> None:
    """Roll φ in degrees (+ starboard down)."""
    ax.plot(d.t_s, np.degrees(d.roll_rad), color="tab:purple", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("roll φ, + stbd down (deg)")
    _running(ax, d)
    _finish(ax, legend=False)


def _small(fig: Any) -> None:
    for ax in fig.axes:
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(8)
        ax.yaxis.label.set_size(8)


def report_figure(d: RunFigures) -> Any:
    """The one-page report: trajectory; both sonars; ψ and δ; speed and rudder; roll."""
    fig = _figure(A4_IN)
    grid = fig.add_gridspec(
        5, 2, left=0.09, right=0.91, top=0.92, bottom=0.07, hspace=0.55, wspace=0.32
    )
    draw_trajectory(fig.add_subplot(grid[0, :]), d)
    draw_sonar(fig.add_subplot(grid[1, 0]), d, 0)
    draw_sonar(fig.add_subplot(grid[1, 1]), d, 1)
    draw_heading(fig.add_subplot(grid[2, 0]), d)
    draw_offset(fig.add_subplot(grid[2, 1]), d)
    draw_speed(fig.add_subplot(grid[3, 0]), d)
    draw_rudder(fig.add_subplot(grid[3, 1]), d)
    draw_roll(fig.add_subplot(grid[4, 0]), d)
    notes = fig.add_subplot(grid[4, 1])
    notes.axis("off")
    notes.text(0.0, 1.0, d.footer, va="top", ha="left", fontsize=7, family="monospace", wrap=True)
    fig.suptitle(d.title, fontsize=11, y=0.985)
    fig.text(0.5, 0.945, d.subtitle, ha="center", fontsize=8)
    _small(fig)
    return fig


def _header(fig: Any, d: RunFigures) -> None:
    """Title (wrapped to the width) and subtitle at the top of a standalone figure."""
    h = fig.get_figheight()
    width_chars = int(fig.get_figwidth() * 12)  # ≈ 12 characters an inch at 9 pt
    title = "\n".join(textwrap.wrap(d.title, width_chars)) or " "
    fig.text(0.5, 1.0 - 0.06 / h, title, ha="center", va="top", fontsize=9, weight="bold")
    if d.subtitle:
        sub = "\n".join(textwrap.wrap(d.subtitle, int(width_chars * 1.2)))
        fig.text(0.5, 1.0 - (0.1 + 0.16 * (title.count("\n") + 1)) / h, sub, ha="center",
                 va="top", fontsize=7.5)  # fmt: skip


def _summary_box(ax: Any, d: RunFigures) -> None:
    if d.summary:
        ax.text(
            0.01,
            0.03,
            d.summary,
            transform=ax.transAxes,
            fontsize=6.5,
            va="bottom",
            ha="left",
            family="monospace",
            bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": "0.6", "alpha": 0.9},
        )


def _legends_above(fig: Any) -> None:
    """Each panel's legend in a row above it, clear of the lines (standalone figures)."""
    for ax in fig.axes:
        if ax.get_legend() is not None:
            handles, labels = ax.get_legend_handles_labels()
            ax.legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=4,
                      fontsize=6.5, frameon=False, borderaxespad=0.2)  # fmt: skip
            if ax.get_title():  # the panel's title goes above its legend's row
                ax.set_title(ax.get_title(), fontsize=8, pad=14)


def _layout(fig: Any, top_in: float) -> None:
    h = fig.get_figheight()
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - top_in / h))


def trajectory_figure(d: RunFigures) -> Any:
    """``trajectory.png`` of ``sim run --plot``: the track in the tank, zoomed to the error,
    at a report's width; the legend and the key metrics beside it, clear of the lines."""
    fig = _figure((REPORT_WIDTH_IN, 3.4))
    grid = fig.add_gridspec(1, 2, width_ratios=(2.6, 1.0))
    ax = fig.add_subplot(grid[0, 0])
    draw_trajectory(ax, d, legend=False)
    side = fig.add_subplot(grid[0, 1])
    side.axis("off")
    handles, labels = ax.get_legend_handles_labels()
    side.legend(
        handles,
        ["\n".join(textwrap.wrap(x, 24)) for x in labels],
        loc="upper left",
        fontsize=6.5,
        frameon=False,
        borderaxespad=0.0,
    )
    if d.summary:
        side.text(0.0, 0.0, d.summary, fontsize=6, va="bottom", ha="left", family="monospace",
                  transform=side.transAxes)  # fmt: skip
    _small(fig)
    _header(fig, d)
    _layout(fig, 0.75)
    return fig


def sonar_figure(d: RunFigures) -> Any:
    """``sonar.png``: each sonar's readings, used and rejected, and the roll."""
    fig = _figure((REPORT_WIDTH_IN, 7.0))
    axes = [fig.add_subplot(3, 1, i + 1) for i in range(3)]
    draw_sonar(axes[0], d, 0)
    draw_sonar(axes[1], d, 1)
    draw_roll(axes[2], d)
    _legends_above(fig)
    _small(fig)
    _header(fig, d)
    _layout(fig, 0.75)
    return fig


def estimates_figure(d: RunFigures) -> Any:
    """``estimates.png``: ψ, δ and speed (estimate and truth), and the commands."""
    fig = _figure((REPORT_WIDTH_IN, 8.5))
    axes = [fig.add_subplot(4, 1, i + 1) for i in range(4)]
    draw_heading(axes[0], d)
    draw_offset(axes[1], d)
    draw_speed(axes[2], d)
    draw_rudder(axes[3], d)
    _legends_above(fig)
    _small(fig)
    _header(fig, d)
    _layout(fig, 0.75)
    return fig


def render(fig: Any, fmt: str, dpi: int = 110) -> bytes:
    """A figure's bytes as ``png`` or ``pdf``."""
    if fmt not in ("png", "pdf"):
        raise ValueError(f"format {fmt!r}: allowed png, pdf")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, metadata=_file_metadata(fmt))
    return buf.getvalue()


def _file_metadata(fmt: str) -> dict[str, Any]:
    # reproducible files: no creation date stamped in (the same run gives the same bytes)
    return (
        {"Software": "tankpilot"}
        if fmt == "png"
        else {"Creator": "tankpilot", "CreationDate": None}
    )


def empty_sonar() -> Sonar:
    e = np.zeros(0)
    return Sonar(e, e.astype(np.int64), e, e.astype(bool), e.astype(bool), e.astype(bool), False)
