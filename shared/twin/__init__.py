"""The run's twin's data (docs/TWIN.md): a run's prediction before it is armed, and what the
twin learns from archived onboard logs. The shore asks for these; the onboard side's virtual
tank computes them (``onboard/twin``); this package holds only the values."""

from shared.twin.identification import Identification, RunFit, RunLogSource, SpeedRpsPoint
from shared.twin.prediction import PredictedSeries, Prediction

__all__ = [
    "Identification",
    "PredictedSeries",
    "Prediction",
    "RunFit",
    "RunLogSource",
    "SpeedRpsPoint",
]
