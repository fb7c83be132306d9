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
  it is done. The model quantities take seconds (the simulated braking stops): the
  :class:`RebuildWorker` builds them and the new pilot on a thread of its own, so the loop
  keeps stepping (the link, heartbeats and telemetry) meanwhile, and the loop's thread
  adopts the result (:func:`carry_over` carries the setpoints over).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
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


@dataclass(frozen=True, slots=True)
class Rebuilt:
    """A finished rebuild: the profile it was built for, and its pilot and quantities, or why
    the settings cannot be used.

    Attributes:
        profile: the profile the rebuild started from.
        pilot: the new pilot (None when ``error``).
        quantities: its model quantities (None when ``error``).
        error: why the new settings cannot be used ("" when built).
        took_s: real time the build took (s).
    """

    profile: ModelProfile
    pilot: Pilot | None
    quantities: ModelQuantities | None
    error: str
    took_s: float


def _build(
    profile: ModelProfile,
    quantities_for: Callable[[ModelProfile], ModelQuantities],
    make_pilot: Callable[[ModelProfile, ModelQuantities], Pilot],
) -> Rebuilt:
    t0 = time.perf_counter()
    try:
        quantities = quantities_for(profile)
    except ValueError as exc:  # the model cannot hold its design speed
        return Rebuilt(profile, None, None, str(exc), time.perf_counter() - t0)
    pilot = make_pilot(profile, quantities)
    return Rebuilt(profile, pilot, quantities, "", time.perf_counter() - t0)


class RebuildWorker:
    """Builds a new pilot and its model quantities on a thread of its own, one at a time.

    Args:
        quantities_for: the model quantities of a profile (pure; raises ValueError when the
            settings cannot be used).
        make_pilot: a new pilot for a profile and its quantities (pure).
    """

    def __init__(
        self,
        quantities_for: Callable[[ModelProfile], ModelQuantities],
        make_pilot: Callable[[ModelProfile, ModelQuantities], Pilot],
    ) -> None:
        self._quantities_for = quantities_for
        self._make_pilot = make_pilot
        self._executor: ThreadPoolExecutor | None = None
        self._job: Future[Rebuilt] | None = None

    @property
    def busy(self) -> bool:
        """A rebuild is under way or finished and not yet taken (arming is refused)."""
        return self._job is not None

    def start(self, profile: ModelProfile) -> None:
        """Start building for ``profile`` (one rebuild at a time)."""
        if self._job is not None:
            raise RuntimeError("a rebuild is already under way")
        if self._executor is None:
            self._executor = ThreadPoolExecutor(1, thread_name_prefix="tankpilot-rebuild")
        self._job = self._executor.submit(_build, profile, self._quantities_for, self._make_pilot)

    def finished(self) -> Rebuilt | None:
        """The finished rebuild, once (None while none is finished); an unexpected error of
        the build is raised here, on the caller's thread."""
        job = self._job
        if job is None or not job.done():
            return None
        self._job = None
        return job.result()

    def close(self) -> None:
        """Stop taking rebuilds; one under way is dropped (idempotent)."""
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
        self._job = None


def carry_over(old: Pilot, new: Pilot, gcs_heartbeat_s: float | None) -> None:
    """Give ``new`` the setpoints of ``old`` and the newest shore heartbeat."""
    new.status = dataclasses.replace(
        new.status,
        speed_setpoint_mps=old.status.speed_setpoint_mps,
        track_offset_m=old.status.track_offset_m,
    )
    if gcs_heartbeat_s is not None:
        new.on_gcs_heartbeat(gcs_heartbeat_s)
