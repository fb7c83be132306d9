"""``--sim``: the virtual boat — the virtual tank started for the agent, on its devices' wires.

:class:`SimBoat` runs the simulated model for the unchanged agent:

- :class:`~onboard.sim.ship.ShipSim` (MMG 3-DOF + roll) stepped at 100 Hz in its own thread,
  in real time on the given clock (a :class:`~onboard.clock.ScaledClock` shared with the
  agent makes the whole rehearsal ``speedup`` times faster);
- :class:`VirtualSensors` (the :class:`~onboard.sim.sensors.suite.SensorSuite`, plus the
  faults a test may inject) rendering what each sensor reads;
- the :class:`~onboard.sim.emulators.DeviceBench`: the IMU, both sonars, the LRF modem and
  the Maestro on pseudo-terminals speaking their real protocols. Their paths replace the
  configured device paths (:meth:`SimBoat.devices_config`); the Maestro emulator's pulses,
  through the profile's calibrations, drive the ship.

Simulation time 0 is the clock time at :meth:`SimBoat.start`; the truth record
(:mod:`onboard.agent.truth`) is kept on the onboard clock. The physics thread catches up in
whole steps if it falls behind (a busy machine), so the virtual model never runs slow; a
diverging simulation stops the physics (the sensors fall silent: the agent's sensor-loss
failsafe then acts) and is reported by :meth:`SimBoat.stop`.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from onboard.agent.truth import TruthRecorder
from onboard.clock import Clock
from onboard.samples import LrfSample, Sample, SonarSample
from onboard.sim.emulators import DeviceBauds, DeviceBench
from onboard.sim.errors import SimulationDiverged
from onboard.sim.faults import active_faults, apply_faults
from onboard.sim.scenario import Fault, FaultKind, SonarGap
from onboard.sim.sensors.suite import SensorSuite
from onboard.sim.ship import ShipSim
from onboard.sim.state import TrueState
from shared.config import ModelProfile, Tank
from shared.config.devices import DevicesConfig
from shared.config.run import Waves
from shared.sonar_geometry import Side

_LOG = logging.getLogger(__name__)

#: Physics step (s): the simulator's default 100 Hz (docs/SIMULATOR.md, "Integration").
PHYSICS_STEP_S = 0.01
#: Most physics steps taken in one go when catching up (assumption: 1 s of simulation; a
#: thread further behind than that is starved and reports it instead of stalling the rest).
MAX_CATCH_UP_STEPS = 100


@dataclass(frozen=True, slots=True)
class InitialCondition:
    """Where and how the virtual model starts (tank frame, shared/frames.py).

    Attributes:
        x_m: tank x of midship (m).
        delta_m: offset from the centreline, + starboard (m).
        psi_deg: heading, + bow to starboard (deg).
        speed_mps: surge speed (m/s); above 0 the model starts moving straight ahead, its
            propeller at the equilibrium rate (it coasts down once the ESC is neutral).
        roll_deg: roll angle, + starboard down (deg): a scenario's ``initial_roll_deg``.
    """

    x_m: float = 5.0
    delta_m: float = 0.0
    psi_deg: float = 0.0
    speed_mps: float = 0.0
    roll_deg: float = 0.0

    def problems(self, tank: Tank, profile: ModelProfile) -> list[str]:
        """What is wrong with this start (each names the value and what is allowed)."""
        out = []
        half = (tank.width_m - profile.hull.beam_m) / 2.0
        for name, v in (
            ("x", self.x_m),
            ("delta", self.delta_m),
            ("psi", self.psi_deg),
            ("speed", self.speed_mps),
        ):
            if not math.isfinite(v):
                out.append(f"--initial-{name} = {v} must be a finite number")
        if not 0.0 <= self.x_m <= tank.length_m:
            out.append(f"--initial-x = {self.x_m} m is outside the tank (0 to {tank.length_m:g} m)")
        if not abs(self.delta_m) < half:
            out.append(
                f"--initial-delta = {self.delta_m} m puts the hull into a wall "
                f"(allowed: |δ| < {half:.3f} m, (A − B)/2)"
            )
        if not abs(self.psi_deg) <= 45.0:
            out.append(f"--initial-psi = {self.psi_deg}° (allowed: −45 to 45°)")
        if not 0.0 <= self.speed_mps <= profile.limits.max_speed_mps:
            out.append(
                f"--initial-speed = {self.speed_mps} m/s (allowed: 0 to "
                f"{profile.limits.max_speed_mps:g} m/s, limits.max_speed_mps)"
            )
        return out

    def state(self) -> TrueState:
        """The initial true state at simulation time 0."""
        return TrueState(
            0.0,
            self.x_m,
            self.delta_m,
            math.radians(self.psi_deg),
            self.speed_mps,
            0.0,
            0.0,
            roll_rad=math.radians(self.roll_deg),
        )


class VirtualSensors(SensorSuite):
    """The sensor suite with the faults a rehearsal or a test injects (thread-safe).

    - :meth:`set_no_echo`: a sonar hears nothing (covered or wet transducer, beam lost): it
      keeps answering at its rate, with its maximum reading — a live sensor giving nothing
      to steer on, which the estimator rejects and coasts through.
    - :meth:`set_lrf_reading`: the LRF reads one fixed distance (its beam slipped off the
      model's target onto the tank's far end wall, say) while the radio keeps delivering.
    - :meth:`schedule`: a scenario's ``[[faults]]`` and ``[[sonar_gaps]]``
      (:mod:`onboard.sim.scenario`), timed from the run's start as the closed loop times
      them: the first sample after :meth:`follow_run`'s test says the run is running. An IMU
      loss also unplugs the IMU's port for its duration (``unplug_imu``), as a loose
      connector does; a sonar or LRF loss is silence, a stuck sonar repeats its last range.
    """

    def __init__(self, profile: ModelProfile, tank: Tank, *, seed: int) -> None:
        super().__init__(profile, tank, seed=seed)
        self._lock = threading.Lock()
        self._no_echo: set[Side] = set()
        self._lrf_reading: float | None = None
        self._faults: tuple[Fault, ...] = ()
        self._gaps: tuple[SonarGap, ...] = ()
        self._running: Callable[[], bool] | None = None
        self._run_t0_s: float | None = None
        self._stuck: dict[Side, SonarSample | None] = {Side.PORT: None, Side.STARBOARD: None}
        self._unplugged: set[int] = set()
        self._at_run_start: list[Callable[[], None]] = []
        self.unplug_imu: Callable[[float], None] | None = None
        """Unplugs the IMU's port for the given time (s); set by :class:`SimBoat`."""

    def schedule(self, faults: tuple[Fault, ...], gaps: tuple[SonarGap, ...]) -> None:
        """Faults and sonar gaps from the run's start (each ``start_s`` after it)."""
        with self._lock:
            self._faults, self._gaps = faults, gaps

    def follow_run(self, running: Callable[[], bool]) -> None:
        """``running()`` says whether the run has started (the agent's pilot is RUNNING)."""
        self._running = running

    def at_run_start(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` once, when the run starts (as the fault schedule sees it)."""
        with self._lock:
            self._at_run_start.append(callback)

    @property
    def run_t0_s(self) -> float | None:
        """Simulation time the run started at, as the fault schedule saw it (s)."""
        return self._run_t0_s

    def _scheduled(self, t_s: float, samples: list[Sample]) -> list[Sample]:
        """``samples`` (read at simulation time ``t_s``) as the scheduled faults leave them."""
        if self._run_t0_s is None:
            if self._running is None or not self._running():
                return samples
            self._run_t0_s = t_s
            for callback in self._at_run_start:
                callback()
        t_run = t_s - self._run_t0_s
        active = active_faults(self._faults, t_run)
        for i, f in enumerate(self._faults):
            if f in active and f.kind is FaultKind.IMU_LOSS and i not in self._unplugged:
                self._unplugged.add(i)
                if self.unplug_imu is not None:
                    self.unplug_imu(f.start_s + f.duration_s - t_run)
        sticking = any(f.kind is FaultKind.SONAR_STUCK for f in active)
        gap = any(g.start_s <= t_run < g.start_s + g.duration_s for g in self._gaps)
        top = {
            Side.PORT: self.profile.sonars.port.max_range_m,
            Side.STARBOARD: self.profile.sonars.starboard.max_range_m,
        }
        out: list[Sample] = []
        for raw in samples:
            if isinstance(raw, SonarSample) and not sticking:
                self._stuck[raw.side] = raw  # the last reading before a sonar sticks
            s = apply_faults(raw, active, self._stuck) if active else raw
            if s is None:
                continue
            if gap and isinstance(s, SonarSample):
                s = SonarSample(s.t_s, s.side, top[s.side], no_echo=True)
            out.append(s)
        return out

    def set_lrf_reading(self, distance_m: float | None) -> None:
        """Make every LRF reading ``distance_m`` (m), or ``None`` to read the target again."""
        if distance_m is not None and not (math.isfinite(distance_m) and distance_m >= 0.0):
            raise ValueError(f"LRF reading must be a distance ≥ 0 m, got {distance_m}")
        with self._lock:
            self._lrf_reading = distance_m

    def set_no_echo(self, side: Side, on: bool) -> None:
        """Make one sonar report only "no echo" (``on``), or hear the walls again."""
        with self._lock:
            if on:
                self._no_echo.add(side)
            else:
                self._no_echo.discard(side)

    def step(self, state: TrueState) -> list[Sample]:
        samples = super().step(state)
        with self._lock:
            blind = set(self._no_echo)
            lrf = self._lrf_reading
            scheduled = bool(self._faults or self._gaps or self._at_run_start)
        if scheduled:
            samples = self._scheduled(state.t_s, samples)
        if not blind and lrf is None:
            return samples
        sonars = self.profile.sonars
        top = {Side.PORT: sonars.port.max_range_m, Side.STARBOARD: sonars.starboard.max_range_m}
        out: list[Sample] = []
        for s in samples:
            if isinstance(s, SonarSample) and s.side in blind:
                s = SonarSample(s.t_s, s.side, top[s.side], no_echo=True)
            elif isinstance(s, LrfSample) and lrf is not None:
                s = LrfSample(s.t_s, lrf)
            out.append(s)
        return out


class SimBoat:
    """The virtual model, its sensors and its devices, for one agent (see the module doc).

    Args:
        profile: the model profile (its calibrations turn the Maestro's pulses into rudder
            angle and propeller rate).
        tank: the tank.
        devices: the configured devices: their baud rates pace the emulators.
        clock: the clock the agent runs on.
        initial: the initial condition.
        waves: regular waves (calm by default).
        seed: seeds the sensors' and the emulators' random draws.
        record_truth: keep the truth record (memory: ≈ 100 rows/s).
    """

    def __init__(
        self,
        profile: ModelProfile,
        tank: Tank,
        devices: DevicesConfig,
        clock: Clock,
        *,
        initial: InitialCondition | None = None,
        waves: Waves | None = None,
        seed: int = 1,
        record_truth: bool = True,
    ) -> None:
        self.profile = profile
        self.tank = tank
        self.clock = clock
        self.initial = initial if initial is not None else InitialCondition()
        self.waves = waves
        self.seed = seed
        start = self.initial.state()
        self.ship = ShipSim(
            profile,
            waves,
            initial=start,
            speed_mps=self.initial.speed_mps if self.initial.speed_mps > 0.0 else None,
            dt_s=PHYSICS_STEP_S,
        )
        self.sensors = VirtualSensors(profile, tank, seed=seed)
        self._states: queue.Queue[TrueState] = queue.Queue()
        bauds = DeviceBauds(
            imu=devices.imu.baud,
            sonar_port=devices.sonar_port.baud,
            sonar_starboard=devices.sonar_starboard.baud,
            lrf=devices.lrf.baud,
            maestro=devices.maestro.baud,
        )
        self.bench = DeviceBench(self.sensors, self._states, clock=clock, bauds=bauds, seed=seed)
        self.sensors.unplug_imu = self.bench.imu.vanish_for
        self.truth: TruthRecorder | None = TruthRecorder() if record_truth else None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="tankpilot-sim-boat", daemon=True)
        self.error: BaseException | None = None
        """What stopped the physics, if anything did."""
        self.behind_s = 0.0
        """The largest lag of the physics behind the clock seen so far (clock s)."""
        self._started = False

    def devices_config(self, configured: DevicesConfig) -> DevicesConfig:
        """``configured`` with every device path replaced by its emulator's."""
        p = self.bench.paths
        return configured.model_copy(
            update={
                "imu": configured.imu.model_copy(update={"path": p.imu}),
                "sonar_port": configured.sonar_port.model_copy(update={"path": p.sonar_port}),
                "sonar_starboard": configured.sonar_starboard.model_copy(
                    update={"path": p.sonar_starboard}
                ),
                "lrf": configured.lrf.model_copy(update={"path": p.lrf}),
                "maestro": configured.maestro.model_copy(update={"path": p.maestro}),
            }
        )

    @property
    def state(self) -> TrueState:
        """The true state now (simulation time)."""
        return self.ship.state

    @property
    def t0_s(self) -> float:
        """Clock time of simulation time 0."""
        return self.bench.t0_s

    def start(self) -> None:
        """Start the devices and the physics; simulation time 0 is now."""
        if self._started:
            raise RuntimeError("SimBoat.start() called twice")
        self._started = True
        self.bench.start()
        self._put(self.ship.state)
        self._thread.start()

    def stop(self, truth_csv: str | Path | None = None) -> None:
        """Stop the physics and the devices, write the truth record if asked (idempotent).

        Raises:
            RuntimeError: the physics or the emulators had failed (with the cause).
        """
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        try:
            self.bench.stop()
        finally:
            if truth_csv is not None and self.truth is not None:
                self.truth.write_csv(truth_csv)
        if self.error is not None and not isinstance(self.error, SimulationDiverged):
            raise RuntimeError("the virtual boat's physics failed") from self.error

    def _put(self, state: TrueState) -> None:
        self._states.put(state)
        if self.truth is not None:
            self.truth.add(self.bench.t0_s + state.t_s, state, self.bench.actuator_command())

    def _run(self) -> None:
        clock, ship, h = self.clock, self.ship, PHYSICS_STEP_S
        t0 = self.bench.t0_s
        try:
            while not self._stop.is_set():
                target = clock.now() - t0
                n = 0
                while ship.t_s + h <= target + 1e-9 and n < MAX_CATCH_UP_STEPS:
                    cmd = self.bench.actuator_command()
                    state = ship.step(cmd, h)
                    self._states.put(state)
                    if self.truth is not None:
                        self.truth.add(t0 + state.t_s, state, cmd)
                    n += 1
                self.behind_s = max(self.behind_s, target - ship.t_s)
                clock.sleep_until(t0 + ship.t_s + h)
        except SimulationDiverged as exc:
            self.error = exc
            _LOG.error("virtual boat: %s (the sensors fall silent)", exc)
        except BaseException as exc:  # surfaced by stop()
            self.error = exc
            _LOG.exception("virtual boat: the physics thread failed")
