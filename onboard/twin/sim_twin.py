"""The run's twin the station is given (``shore.twin.ports.Twin``): the checks of
``tankpilot check``, the preview on the virtual tank and the identification from logs."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from onboard.twin.checks import run_check_problems
from onboard.twin.identify import identify_from_logs
from onboard.twin.preview import predict
from shared.config import ConfigProblem, ModelProfile, RunConfig, Tank
from shared.twin import Identification, Prediction, RunLogSource

#: Computing time a preview may take (s): twelve times the 5 s a 100 s run's preview needs
#: on the development machine (docs/TWIN.md), room for a loaded machine and a long tank.
PREVIEW_BUDGET_S = 60.0


class SimTwin:
    """The twin on the virtual tank: the same ``Pilot`` on the MMG ship and its sensors."""

    def __init__(self, *, preview_budget_s: float = PREVIEW_BUDGET_S) -> None:
        self.preview_budget_s = preview_budget_s

    def check(self, profile: ModelProfile, tank: Tank, run: RunConfig) -> list[ConfigProblem]:
        return run_check_problems(profile, tank, run)

    def preview(
        self,
        profile: ModelProfile,
        tank: Tank,
        run: RunConfig,
        progress: Callable[[float], None],
    ) -> Prediction:
        return predict(profile, tank, run, progress=progress, budget_s=self.preview_budget_s)

    def identify(self, profile: ModelProfile, logs: Sequence[RunLogSource]) -> Identification:
        return identify_from_logs(profile, logs)
