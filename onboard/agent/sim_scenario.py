"""``--sim --scenario FILE``: a closed-loop scenario's world for the virtual boat.

The same files as ``tankpilot sim run`` (:mod:`onboard.sim.scenario`), flown by the real
agent on its device emulators instead of the port-free closed loop. From the scenario the
virtual boat takes its world: the waves, the initial condition (start x, δ, ψ, speed, roll),
the sensors' seed, the ``[[sonar_gaps]]`` and the sensor ``[[faults]]``, each timed from the
run's start as in the closed loop. What the boat flies with — the profile, the tank, the
setpoints — stays the boat's configuration and the shore's commands: the scenario's model,
tank and profile overrides (estimator, track law, sonar aims) must already be the boat's,
and are checked against it, never silently replaced.

A ``link_loss`` fault is refused: the virtual boat's link is its emulated radio, whose
``--outage START:DURATION`` takes the link away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from onboard.agent.config import AgentConfig
from onboard.agent.sim_boat import InitialCondition
from onboard.sim.closed_loop import ROLL_SEED_RAD, scenario_profile
from onboard.sim.scenario import Fault, FaultKind, Scenario, SonarGap, load_scenario
from shared.config import ConfigError, Waves
from shared.config.run import WaveKind


class ScenarioOptionError(ValueError):
    """A scenario the virtual boat cannot fly; ``str()`` names the value and what is allowed."""


@dataclass(frozen=True, slots=True)
class SimWorld:
    """What the virtual boat takes from a scenario."""

    path: Path
    name: str
    initial: InitialCondition
    waves: Waves
    seed: int
    faults: tuple[Fault, ...]
    gaps: tuple[SonarGap, ...]

    def metadata(self) -> dict[str, object]:
        """For the run log's header."""
        return {
            "file": str(self.path),
            "name": self.name,
            "faults": [f.model_dump(mode="json") for f in self.faults],
            "sonar_gaps": [g.model_dump(mode="json") for g in self.gaps],
        }


def initial_of(scenario: Scenario) -> InitialCondition:
    """The scenario's initial condition; in regular waves without an initial roll, the
    closed loop's 1° seed (so parametric roll can start)."""
    if scenario.initial_roll_deg is not None:
        roll_deg = scenario.initial_roll_deg
    elif scenario.waves.kind is WaveKind.REGULAR:
        roll_deg = math.degrees(ROLL_SEED_RAD)
    else:
        roll_deg = 0.0
    return InitialCondition(
        scenario.start_x_m,
        scenario.initial_delta_m,
        scenario.initial_psi_deg,
        scenario.initial_speed_mps,
        roll_deg,
    )


def load_world(path: Path, cfg: AgentConfig) -> SimWorld:
    """The scenario at ``path`` for the boat configured by ``cfg``.

    Raises:
        ScenarioOptionError: the file is bad; its model, tank or overrides are not the
            boat's; it has a link-loss fault; its start is outside what the tank allows.
    """
    where = f"--scenario {path}"
    try:
        scenario = load_scenario(path)
        own, tank = scenario_profile(scenario, path.parent)
        resolved, _ = scenario_profile(scenario, path.parent, profile=cfg.profile)
    except ConfigError as exc:
        raise ScenarioOptionError(f"{where}: {exc}") from None
    except FileNotFoundError as exc:
        raise ScenarioOptionError(f"{where}: {exc}") from None
    if own.name != cfg.profile.name:
        raise ScenarioOptionError(
            f"{where}: model = {scenario.model!r} is {own.name!r}, the boat's profile is "
            f"{cfg.profile.name!r} (allowed: the boat's own model)"
        )
    if tank.name != cfg.tank.name:
        raise ScenarioOptionError(
            f"{where}: tank = {scenario.tank!r} is {tank.name!r}, the boat is in "
            f"{cfg.tank.name!r} (allowed: the boat's own tank)"
        )
    if resolved != cfg.profile:
        raise ScenarioOptionError(
            f"{where}: its estimator, track law or sonar settings differ from the boat's "
            f"profile {cfg.path} (allowed: a scenario whose overrides the boat's profile "
            "already holds; the boat flies its own configuration)"
        )
    for i, f in enumerate(scenario.faults):
        if f.kind is FaultKind.LINK_LOSS:
            raise ScenarioOptionError(
                f"{where}: faults[{i}].kind = link_loss: the virtual boat's link is its "
                "emulated radio (allowed here: imu_loss, lrf_loss, sonar_loss, sonar_stuck; "
                "take the link away with --radio PATH --outage START:DURATION)"
            )
    initial = initial_of(scenario)
    problems = initial.problems(cfg.tank, cfg.profile)
    if problems:
        raise ScenarioOptionError(f"{where}: " + "; ".join(problems))
    return SimWorld(
        path, scenario.name, initial, scenario.waves, scenario.seed, scenario.faults,
        scenario.sonar_gaps,
    )  # fmt: skip


__all__ = ["ScenarioOptionError", "SimWorld", "initial_of", "load_world"]
