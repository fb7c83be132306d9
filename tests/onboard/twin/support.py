"""A virtual boat whose profile is wrong about its hull, and the onboard logs of its runs:
what the twin's identification tests learn from (seeded, made once per test process)."""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

from onboard.sim.closed_loop import ClosedLoopRun, RunResult, run_scenario
from onboard.sim.mmg.params import resolve_mmg
from onboard.sim.scenario import Scenario
from onboard.twin.calibrate import apply_changes
from onboard.twin.sim_log import write_closed_loop_log
from shared.config import ModelProfile, Tank, load_model, load_tank

#: The runs' speed (m/s): the trawler's T ≈ 5.5 s there, so a 60 s run spans ten of them.
U = 0.7
#: The hull's yaw damping N'_R × this: K and T about 30 % above the profile's.
DAMPING_SHARE = 0.89


@functools.cache
def boat() -> tuple[ModelProfile, ModelProfile, Tank]:
    """(the profile, the hull the virtual boat really has, the tank)."""
    profile, tank = load_model("trawler"), load_tank("etsin-upm")
    n_r = resolve_mmg(profile).derivatives["N_R"]
    hull = apply_changes(profile, {"hydrodynamics.derivatives.N_R": n_r * DAMPING_SHARE})
    return profile, hull, tank


def flown(offset_m: float, psi_deg: float, seed: int) -> RunResult:
    """A flying run of the hull under the profile's pilot, the track setpoint off the
    centreline (an offset change to make), started turned a little."""
    profile, hull, tank = boat()
    sc = Scenario(name="learn", model=profile.name, speed_mps=U, initial_speed_mps=U,
                  track_offset_m=offset_m, initial_psi_deg=psi_deg, duration_s=60.0,
                  settle_s=10.0, seed=seed, start_x_m=8.0)  # fmt: skip
    run = ClosedLoopRun(sc, profile=profile, tank=tank, hull=hull)
    while not run.step():
        pass
    return run.result()


def _bytes(result: RunResult, log_id: int) -> bytes:
    folder = Path(tempfile.mkdtemp(prefix="twin-log-"))
    path = write_closed_loop_log(folder / f"run-{log_id}.tplog", result, log_id=log_id)
    data = path.read_bytes()
    path.unlink()
    folder.rmdir()
    return data


@functools.cache
def teaching_logs() -> tuple[bytes, bytes]:
    """Two runs' onboard logs: offset changes to +B/5 and −B/5 (seeds 11, 12)."""
    B = boat()[0].hull.beam_m
    return _bytes(flown(+B / 5, 0.0, seed=11), 1), _bytes(flown(-B / 5, 0.0, seed=12), 2)


@functools.cache
def straight_log() -> bytes:
    """A 20 s run on the centreline: too short and too straight to teach anything."""
    profile = boat()[0]
    sc = Scenario(name="straight", model=profile.name, speed_mps=U, initial_speed_mps=U,
                  duration_s=20.0, settle_s=5.0, seed=3)  # fmt: skip
    return _bytes(run_scenario(sc, profile=profile), 9)
