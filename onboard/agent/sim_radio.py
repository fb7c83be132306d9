"""``--sim --radio PATH``: the virtual boat's telemetry radio, as a real boat has one.

The boat owns a pair of emulated SiK-class radios (:class:`onboard.sim.radio.EmulatedRadio`)
and talks MAVLink through them: its link transport becomes the boat-side pseudo-terminal at
the profile's ``link.baud``, whatever ``[onboard] link`` says. The shore's end is a
pseudo-terminal too, reachable at the stable path ``PATH`` (a symlink this module makes, and
removes when the boat stops) — for the shore station to open as it would open its own radio,
``serial:PATH``. The radio's link quality comes from the command line: ``--radio-loss``
(share of frames lost on the air, each direction), ``--radio-ber`` (bit error rate) and
``--outage START:DURATION`` (every frame lost, both directions, from START for DURATION
seconds of the boat's clock after the boat started; repeatable) and ``--run-outage
START:DURATION`` (the same, START counted from the run's start: scheduled when the pilot
first says RUNNING, :meth:`SimRadio.run_started`).
"""

from __future__ import annotations

import contextlib
import math
import os
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from onboard.clock import Clock
from onboard.sim.radio import EmulatedRadio, Outage, RadioConfig, RadioDirection, RadioStats


class RadioOptionError(ValueError):
    """A radio option that cannot be used; ``str()`` names it, its value and what is allowed."""


def parse_outage(
    text: str, option: str = "--outage", since: str = "the boat starts"
) -> tuple[float, float]:
    """``START:DURATION`` (seconds) as (start, duration); ``option`` and what START counts
    from (``since``) name it in messages.

    Raises:
        RadioOptionError: not two numbers, a start below 0, a duration not above 0.
    """
    allowed = f"allowed: START:DURATION in seconds after {since}, e.g. 30:5"
    start_text, sep, duration_text = text.partition(":")
    try:
        if not sep:
            raise ValueError
        start, duration = float(start_text), float(duration_text)
    except ValueError:
        raise RadioOptionError(f"{option} {text!r} is not START:DURATION ({allowed})") from None
    if not (math.isfinite(start) and 0.0 <= start <= 1.0e6):
        raise RadioOptionError(f"{option} {text!r}: start {start} s ({allowed}, start ≥ 0)")
    if not (math.isfinite(duration) and 0.0 < duration <= 1.0e6):
        raise RadioOptionError(f"{option} {text!r}: duration {duration} s ({allowed}, > 0)")
    return start, duration


@dataclass(frozen=True, slots=True)
class RadioOptions:
    """What the command line asks of the radio.

    Attributes:
        shore_link: the path of the shore's end (a symlink made at start).
        frame_loss: share of frames lost on the air per direction (None: the emulator's
            default of a gentle link, 1 %).
        bit_error_rate: probability that a bit arrives flipped.
        outages: (start, duration) in seconds of the boat's clock after it started.
        run_outages: (start, duration) in seconds after the run's start.
    """

    shore_link: Path
    frame_loss: float | None = None
    bit_error_rate: float = 0.0
    outages: tuple[tuple[float, float], ...] = ()
    run_outages: tuple[tuple[float, float], ...] = ()

    def config(self, baud: int) -> RadioConfig:
        """The emulated link at the boat's serial rate.

        Raises:
            RadioOptionError: a value out of range, named as its option.
        """
        if self.frame_loss is not None and not (
            math.isfinite(self.frame_loss) and 0.0 <= self.frame_loss <= 1.0
        ):
            raise RadioOptionError(
                f"--radio-loss = {self.frame_loss} (allowed: 0 to 1, the share of frames lost)"
            )
        if not (math.isfinite(self.bit_error_rate) and 0.0 <= self.bit_error_rate <= 0.5):
            raise RadioOptionError(
                f"--radio-ber = {self.bit_error_rate} (allowed: 0 to 0.5, a bit error rate)"
            )
        if not 1200 <= baud <= 2_000_000:
            raise RadioOptionError(
                f"link.baud = {baud}: the emulated radio runs at 1200 to 2 000 000 baud"
            )
        loss = {} if self.frame_loss is None else {"frame_loss": self.frame_loss}
        try:
            direction = RadioDirection(baud=baud, bit_error_rate=self.bit_error_rate, **loss)
            outages = tuple(Outage(start_s=s, duration_s=d) for s, d in self.outages)
            return RadioConfig(boat_to_shore=direction, shore_to_boat=direction, outages=outages)
        except ValidationError as exc:  # pragma: no cover - the checks above cover the ranges
            raise RadioOptionError(f"radio options: {exc.errors()[0]['msg']}") from None


class SimRadio:
    """The boat's emulated radio and the stable path of its shore end."""

    def __init__(self, options: RadioOptions, baud: int, clock: Clock, *, seed: int) -> None:
        """Build the radio (not started) and the shore-end symlink.

        Raises:
            RadioOptionError: bad options, or ``shore_link`` exists and is not a symlink, or
                its folder does not exist.
        """
        config = options.config(baud)
        link = options.shore_link
        if not link.parent.is_dir():
            raise RadioOptionError(f"--radio {link}: the folder {link.parent} does not exist")
        if os.path.lexists(link) and not link.is_symlink():
            raise RadioOptionError(
                f"--radio {link}: exists and is not a symlink (give a new path for the "
                "shore's end of the radio)"
            )
        self.options = options
        self.config = config
        self.radio = EmulatedRadio(config, clock=clock, seed=seed)
        self.shore_link = link
        self._clock = clock
        self._t0_s = math.nan
        self._run_scheduled = False
        tmp = link.with_name(f".{link.name}.{os.getpid()}.tmp")
        try:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self.radio.shore_path)
            os.replace(tmp, link)  # atomic: a stale link of an earlier boat is replaced
        except OSError as exc:
            self.radio.stop()
            raise RadioOptionError(f"--radio {link}: cannot make the symlink: {exc}") from None

    @property
    def boat_path(self) -> str:
        """The boat's side: its link transport."""
        return self.radio.boat_path

    def start(self) -> None:
        """Start relaying; outage times count from now."""
        self._t0_s = self._clock.now()
        self.radio.start()

    def run_started(self) -> None:
        """The run has started: its ``run_outages`` are scheduled from now (once)."""
        if self._run_scheduled:
            return
        self._run_scheduled = True
        since = self._clock.now() - self._t0_s
        for start, duration in self.options.run_outages:
            self.radio.add_outage(since + start, duration)

    def stats(self) -> RadioStats:
        return self.radio.stats()

    def stop(self) -> None:
        """Stop the radio and remove the shore-end symlink if it is still ours (idempotent).

        Raises:
            RuntimeError: the radio's thread had failed.
        """
        with contextlib.suppress(OSError):
            if os.readlink(self.shore_link) == self.radio.shore_path:
                self.shore_link.unlink()
        self.radio.stop()

    def metadata(self) -> dict[str, object]:
        """The radio's settings, for the run log's header."""
        up = self.config.boat_to_shore
        return {
            "shore_link": str(self.shore_link),
            "baud": up.baud,
            "frame_loss": up.frame_loss,
            "bit_error_rate": up.bit_error_rate,
            "outages": [[s, d] for s, d in self.options.outages],
            "run_outages": [[s, d] for s, d in self.options.run_outages],
        }


__all__ = ["RadioOptionError", "RadioOptions", "SimRadio", "parse_outage"]
