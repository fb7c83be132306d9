"""What the station needs of the run's twin: a typed port, implemented on the virtual tank
(``onboard.twin.sim_twin.SimTwin``) and injected at the composition root (``shore/cli``), so
the station's server code never imports the boat's."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

from shared.config import ConfigProblem, ModelProfile, RunConfig, Tank
from shared.twin import Identification, Prediction, RunLogSource


class TwinUnavailable(RuntimeError):  # noqa: N818 (says what it is: no twin)
    """The station was started without a twin: previews and identification answer 503."""


class Twin(Protocol):
    """The run's twin: the same pilot on the virtual tank."""

    def check(self, profile: ModelProfile, tank: Tank, run: RunConfig) -> list[ConfigProblem]:
        """Every reason the run cannot be made, as ``tankpilot check`` gives them."""
        ...

    def preview(
        self,
        profile: ModelProfile,
        tank: Tank,
        run: RunConfig,
        progress: Callable[[float], None],
    ) -> Prediction:
        """The run flown on the virtual tank; ``progress`` told the share done (0–1).

        Raises:
            RuntimeError: the preview ran past its computing-time budget (in words).
        """
        ...

    def identify(self, profile: ModelProfile, logs: Sequence[RunLogSource]) -> Identification:
        """K, T and speed ↔ rps from archived onboard logs, and the profile they propose
        (``ok`` False, with the reason, when the runs taught nothing)."""
        ...
