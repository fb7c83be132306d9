"""A scenario's sensor faults applied to the samples: what a silent or stuck sensor lets
through. One definition for the port-free closed loop (:mod:`onboard.sim.closed_loop`) and
the virtual boat behind its real device emulators (:mod:`onboard.agent.sim_boat`).

Times count from the run's start (``Fault.start_s``, docs/SCENARIOS.md).
"""

from __future__ import annotations

from onboard.samples import ImuSample, LrfSample, Sample, SonarSample
from onboard.sim.scenario import Fault, FaultKind, SideName
from shared.sonar_geometry import Side

SIDE = {SideName.PORT: Side.PORT, SideName.STARBOARD: Side.STARBOARD}
"""A fault's side as the sonar model names it."""


def active_faults(faults: tuple[Fault, ...], t_run_s: float) -> list[Fault]:
    """The faults in effect ``t_run_s`` seconds after the run's start."""
    return [f for f in faults if f.start_s <= t_run_s < f.start_s + f.duration_s]


def apply_faults(
    s: Sample, active: list[Fault], stuck: dict[Side, SonarSample | None]
) -> Sample | None:
    """The sample as the faults let it through: None when its sensor is silent; a stuck
    sonar's reading replaced by its last one before the fault (at the new time)."""
    for f in active:
        if f.kind is FaultKind.IMU_LOSS and isinstance(s, ImuSample):
            return None
        if f.kind is FaultKind.LRF_LOSS and isinstance(s, LrfSample):
            return None
        if isinstance(s, SonarSample) and f.side is not None and SIDE[f.side] is s.side:
            if f.kind is FaultKind.SONAR_LOSS:
                return None
            held = stuck.get(s.side)
            if f.kind is FaultKind.SONAR_STUCK and held is not None:
                return SonarSample(s.t_s, s.side, held.range_m, no_echo=held.no_echo)
    return s


__all__ = ["SIDE", "active_faults", "apply_faults"]
