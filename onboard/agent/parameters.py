"""The parameter-change policy: which changes the boat takes over the link, when, and how.

The link validates every PARAM_SET into a whole new profile (shared/protocol/params.py); the
agent then asks :func:`judge_profile_change` whether to adopt it:

- only while DISARMED (a run's settings are those it armed with);
- never the servo controller's wiring (``SRV_CH``, ``ESC_CH``): that changes in the
  configuration file, with a restart;
- the servo and ESC calibration (``SRV_*``, ``ESC_*``) at once: the servo driver adopts it and
  sends the new neutral; but whether the ESC may reverse (``ESC_REVERSE``) also decides how
  the model stops (the braking table or the coast, stopping.py), the tank-end room and the
  dead-reckoned stop, so it needs the rebuild too;
- the gains and the link's own settings (``SPD_*``, ``TRK_*``, ``LINK_*``) live, by the pilot;
- anything else (the hull, the estimator, the failsafes...) needs the estimators and the model
  quantities rebuilt: :class:`PendingRebuild` waits until the shore has been quiet for
  :data:`REBUILD_SETTLE_S`, so a profile upload rebuilds once, and arming is refused until
  it is done (:func:`rebuilt_pilot` carries the setpoints over).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

from onboard.model_quantities import ModelQuantities
from onboard.pilot import Pilot
from shared.config import ModelProfile
from shared.protocol.params import profile_to_params
from shared.telemetry import RunState

#: A parameter change rebuilds the estimators and the model quantities once the shore has
#: been quiet this long (clock s). Assumption: a profile upload sends its PARAM_SETs back to
#: back; one rebuild after the last is enough.
REBUILD_SETTLE_S = 1.0
#: Parameter sections the pilot can take without a rebuild (gains; the link adopts its own).
LIVE_PREFIXES = ("SPD_", "TRK_", "LINK_")
#: Parameter sections of the servo and ESC calibration: taken over the link while disarmed
#: (the servo driver adopts them and sends the new neutral at once), except the channels.
CALIBRATION_PREFIXES = ("SRV_", "ESC_")
#: Parameters refused over the link: the servo controller's wiring changes in the file,
#: with a restart.
FILE_ONLY_PARAMS = ("SRV_CH", "ESC_CH")
#: Calibration parameters that also need the rebuild: the ESC's reverse chooses the stopping
#: model (the simulated braking stops, or the coast on R'_0) the tank-end failsafe and the
#: dead-reckoned stop are built on.
REBUILD_CALIBRATION_PARAMS = ("ESC_REVERSE",)


def changed_params(old: ModelProfile, new: ModelProfile) -> dict[str, float]:
    """The parameters whose wire values differ between two profiles (NaN equals NaN)."""
    a, b = profile_to_params(old), profile_to_params(new)
    return {
        k: v
        for k, v in b.items()
        if not (a.get(k) == v or (math.isnan(v) and math.isnan(a.get(k, 0.0))))
    }


@dataclass(frozen=True, slots=True)
class ProfileChange:
    """An accepted profile change and what adopting it takes.

    Attributes:
        changes: the parameters that change, with their new wire values.
        recalibrate: the servo or ESC calibration changes: the servo driver must adopt it.
        rebuild: a parameter outside the live and calibration sections changes: the
            estimators and the model quantities must be rebuilt before the next arm.
    """

    changes: dict[str, float]
    recalibrate: bool
    rebuild: bool


def judge_profile_change(
    state: RunState, old: ModelProfile, new: ModelProfile
) -> ProfileChange | str:
    """The change from ``old`` to ``new`` in run state ``state``, or why it is refused."""
    if state is not RunState.DISARMED:
        return f"parameters change only while disarmed (the boat is {state.name}); disarm first"
    if new.onboard != old.onboard:  # pragma: no cover - params never touch it
        return "the onboard section is not a parameter: edit the configuration file"
    changes = changed_params(old, new)
    fixed = sorted(p for p in changes if p in FILE_ONLY_PARAMS)
    if fixed:
        return (
            f"{', '.join(fixed)}: the servo controller's wiring changes in the "
            "configuration file, with a restart"
        )
    rebuild = any(
        p in REBUILD_CALIBRATION_PARAMS or not p.startswith(LIVE_PREFIXES + CALIBRATION_PREFIXES)
        for p in changes
    )
    return ProfileChange(changes, new.actuators != old.actuators, rebuild)


class PendingRebuild:
    """A rebuild of the estimators and model quantities, due once the shore is quiet.

    Args:
        speedup: the clock's speed-up (the settle time is in real seconds).
    """

    def __init__(self, speedup: float) -> None:
        self._speedup = speedup
        self.due_s: float | None = None
        """Clock time the rebuild is due; None when none is pending."""

    @property
    def pending(self) -> bool:
        """A rebuild is waiting (arming is refused until it is done)."""
        return self.due_s is not None

    def schedule(self, now_s: float) -> None:
        """Another change arrived: the rebuild waits :data:`REBUILD_SETTLE_S` from now."""
        self.due_s = now_s + REBUILD_SETTLE_S * self._speedup

    def take(self, now_s: float, state: RunState) -> bool:
        """True, once, when the rebuild is due and the boat is DISARMED."""
        if self.due_s is None or now_s < self.due_s or state is not RunState.DISARMED:
            return False
        self.due_s = None
        return True


def rebuilt_pilot(
    old: Pilot,
    profile: ModelProfile,
    quantities_for: Callable[[ModelProfile], ModelQuantities],
    make_pilot: Callable[[ModelProfile, ModelQuantities], Pilot],
    gcs_heartbeat_s: float | None,
) -> tuple[Pilot, ModelQuantities]:
    """A new pilot for ``profile``, with ``old``'s setpoints and the newest shore heartbeat.

    Raises:
        ValueError: the new settings cannot be used (the model cannot hold its design speed).
    """
    quantities = quantities_for(profile)
    new = make_pilot(profile, quantities)
    new.status = dataclasses.replace(
        new.status,
        speed_setpoint_mps=old.status.speed_setpoint_mps,
        track_offset_m=old.status.track_offset_m,
    )
    if gcs_heartbeat_s is not None:
        new.on_gcs_heartbeat(gcs_heartbeat_s)
    return new, quantities
