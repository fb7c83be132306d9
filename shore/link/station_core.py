"""The shore's link machinery under :class:`~shore.link.station.GroundStation`.

One thread (the *link thread*) owns the reading: it waits on the transport, parses and
judges every frame (:class:`shared.link.receiver.FrameReceiver`: HMAC first, so forged frames
poison nothing), keeps the boat's heartbeat, the radio's RADIO_STATUS, the frame counts and
the TIMESYNC offset, hands every decoded telemetry value to the subscribers, and sends the
station's heartbeats and TIMESYNC requests. Callers on other threads (the API, the run
recorder) ask for commands, parameters and logs (:mod:`shore.link.station_commands`,
:mod:`shore.link.station_params`, :mod:`shore.link.station_logs`); their frames are written
under the same lock as the reads, and their answers reach them through *taps* the link
thread fills.

Signing: every frame is signed with the model's key, link id ``config.link_id``. The
timestamp follows UTC and never goes back, across restarts too: it starts at
max(UTC, the reservation in the state folder) (:mod:`shore.link.signing_state`).

Only authentic frames from the boat (``config.boat_system_id``) are acted on; authentic
frames from other systems are counted and ignored; RADIO_STATUS from system 51 (the shore's
own SiK radio, unsigned by design) is recorded. docs/LINK.md, "The shore's endpoint", has
the whole behaviour.
"""

from __future__ import annotations

import contextlib
import logging
import math
import select
import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Self

from shared.link.rate import RateMeter
from shared.link.receiver import FrameReceiver, Judged, SequenceGaps
from shared.link.sender import SignedSender
from shared.link.timesync import TimeSyncState
from shared.link.transport import (
    Address,
    SerialTransport,
    TransportError,
    TransportStats,
    UdpTransport,
    open_transport,
)
from shared.protocol.mapping import StatusTextAssembler, Target, decode, encode
from shared.protocol.mavlink import MAVLinkMessage
from shared.protocol.signing import Verdict
from shared.telemetry import (
    Attitude,
    Command,
    CommandAck,
    CommandResult,
    GcsHeartbeat,
    Health,
    Heartbeat,
    NamedValue,
    RadioStatus,
    ServoOutputs,
    SonarRange,
    TankPosition,
    TimeSync,
)
from shore.link.config import GcsConfig
from shore.link.errors import LinkConfigError, LinkDown, LinkError
from shore.link.signing_state import SigningState
from shore.link.status import LinkQuality, LinkStatus, Received, RecentLoss

_LOG = logging.getLogger(__name__)

#: Longest wait of the link thread between two looks at the transport (s; assumption: a
#: serial port that is not open is retried this often, and ``close()`` is noticed as soon).
MAX_WAIT_S = 0.05
#: Reads of the transport per pass of the link thread (bounds a pass when bytes flood in).
MAX_READS_PER_PASS = 8
#: A refused or foreign frame this recent is named in the reason the link is down (s).
HINT_WINDOW_S = 5.0

Subscriber = Callable[[Received], None]


def _boat_time(value: object) -> float | None:
    if isinstance(value, Attitude | TankPosition | SonarRange | ServoOutputs | NamedValue):
        return value.time_boot_s
    return None


def _next_due(due: float, period: float, now: float) -> float:
    """The next time a periodic send is due: one period on, or one period from now when it
    fell behind (a busy machine) — never a burst to catch up."""
    nxt = due + period
    return nxt if nxt > now else now + period


class _Tap:
    """Decoded values of some message types, for one caller waiting on them."""

    def __init__(self, kinds: frozenset[str]) -> None:
        self.kinds = kinds
        self.items: deque[object] = deque()


@dataclass
class PendingCommand:
    cmd: Command
    ack: CommandAck | None = None
    ack_t: float = 0.0
    superseded_by: Command | None = None


@dataclass
class _Hints:
    """What the link thread saw that explains a silent boat."""

    refused: dict[Verdict, tuple[float, tuple[int, int]]] = field(default_factory=dict)
    foreign: tuple[float, tuple[int, int]] | None = None
    last_bytes_t: float | None = None


class StationCore:
    """The link thread, the taps and the sending of :class:`~shore.link.station.GroundStation`
    (see the module docstring); the requests are its subclasses' business."""

    def __init__(
        self,
        config: GcsConfig,
        *,
        wall_clock: Callable[[], float] = time.time,
    ) -> None:
        """Check the settings and load the signing state; :meth:`start` opens the link.

        Args:
            config: the settings.
            wall_clock: UTC (POSIX s): signing timestamps, TIMESYNC and arrival times.

        Raises:
            LinkConfigError: a setting is out of range, or the signing state cannot be
                read (each message names what is wrong).
        """
        config.check()
        self.config = config
        self._wall = wall_clock
        self._boat = (config.boat_system_id, config.boat_component_id)
        self._target = Target(*self._boat)
        self._signing = SigningState(
            config.state_dir,
            system=config.system_id,
            component=config.component_id,
            link_id=config.link_id,
        )
        self._tx = SignedSender(
            config.key,
            system=config.system_id,
            component=config.component_id,
            link_id=config.link_id,
            unix_time_s=wall_clock(),
            min_timestamp=self._signing.reserved,
        )
        self._rx = FrameReceiver(config.key, wall_clock())
        self._transport: SerialTransport | UdpTransport | None = None
        self._io = threading.Lock()
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._closed = False
        self._error: BaseException | None = None
        # state kept by the link thread, read under _cond
        self._heartbeat: Heartbeat | None = None
        self._heartbeat_t: float | None = None
        self._radio: RadioStatus | None = None
        self._radio_t: float | None = None
        self._uplink_loss: float | None = None
        self._seq = SequenceGaps()
        self._recent = RecentLoss()
        self._meter = RateMeter()
        self._timesync = TimeSyncState()
        self._texts = StatusTextAssembler()
        self._hints = _Hints()
        self._foreign = 0
        self._frames_in: Counter[str] = Counter()
        self._taps: list[_Tap] = []
        self._commands: dict[int, PendingCommand] = {}
        self._subscribers: list[Subscriber] = []
        self._param_busy = threading.Lock()
        self._log_busy = threading.Lock()
        self._next_heartbeat = -math.inf
        self._next_timesync = -math.inf
        self._send_failures = 0

    # -- life cycle -----------------------------------------------------------------------------

    def start(self) -> None:
        """Open the transport and start the link thread.

        Raises:
            LinkConfigError: the transport cannot be opened as configured (a UDP port in use,
                a spec that is no transport); a serial port that is absent is not an error —
                it is opened once it appears, and :meth:`status` says so meanwhile.
        """
        if self._thread is not None or self._closed:
            raise LinkError("GroundStation.start(): already started or closed")
        try:
            self._transport = open_transport(self.config.transport, self.config.baud)
        except TransportError as exc:
            raise LinkConfigError(f"link transport: {exc}") from None
        self._thread = threading.Thread(target=self._run, name="tankpilot-gcs-link", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the link thread, close the transport (idempotent). Waiting callers get
        :class:`LinkDown`."""
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self._cond.notify_all()
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        with self._io:
            if self._transport is not None:
                self._transport.close()

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # -- what callers read ----------------------------------------------------------------------

    def boat_to_utc(self, boat_t_s: float) -> float | None:
        """UTC (POSIX s) of a boat time (s since its boot), once TIMESYNC has mapped them."""
        offset = self._timesync.offset
        if offset is None:
            return None
        return boat_t_s - offset.offset_ns / 1e9

    def status(self) -> LinkStatus:
        """A snapshot of the link (see :class:`LinkStatus`)."""
        now = time.monotonic()
        with self._cond:
            connected = self._connected(now)
            why = "" if connected else self._down_reason(now)
            offset = self._timesync.offset
            radio, radio_t = self._radio, self._radio_t
            boat_seq = self._boat
            received = self._seq.received.get(boat_seq, 0)
            lost = self._seq.lost.get(boat_seq, 0)
            quality = LinkQuality(
                rssi=None if radio is None else radio.rssi,
                remote_rssi=None if radio is None else radio.remote_rssi,
                noise=None if radio is None else radio.noise,
                remote_noise=None if radio is None else radio.remote_noise,
                tx_buffer_pct=None if radio is None else radio.tx_buffer_pct,
                rx_errors=None if radio is None else radio.rx_errors,
                radio_age_s=None if radio_t is None else now - radio_t,
                frames_received=received,
                frames_lost=lost,
                loss_pct=100.0 * self._seq.loss_fraction(boat_seq),
                recent_loss_pct=self._recent.pct(now),
                uplink_loss_pct=self._uplink_loss,
                bytes_per_s=self._meter.bytes_per_second,
                refused={
                    str(v): n
                    for v, n in self._rx.verifier.counts.items()
                    if v is not Verdict.OK and n
                },
                parse_errors=self._rx.parse_errors,
            )
            hb, hb_t = self._heartbeat, self._heartbeat_t
        with self._io:
            transport = self._transport_stats()
            ts = self._tx.next_timestamp
        return LinkStatus(
            connected=connected,
            reason=why,
            heartbeat=hb,
            heartbeat_age_s=None if hb_t is None else now - hb_t,
            quality=quality,
            clock_synced=offset is not None,
            clock_offset_s=None if offset is None else offset.offset_ns / 1e9,
            clock_rtt_s=None if offset is None else offset.rtt_s,
            signing_timestamp=ts,
            transport=transport,
        )

    # -- helpers for callers --------------------------------------------------------------------

    @contextlib.contextmanager
    def _exclusive(self, lock: threading.Lock, what: str) -> Iterator[None]:
        if not lock.acquire(blocking=False):
            raise LinkError(f"{what} is already in progress on this link")
        try:
            yield
        finally:
            lock.release()

    @contextlib.contextmanager
    def _tap(self, kinds: set[str]) -> Iterator[_Tap]:
        tap = _Tap(frozenset(kinds))
        with self._cond:
            self._taps.append(tap)
        try:
            yield tap
        finally:
            with self._cond:
                self._taps.remove(tap)

    def _next(self, tap: _Tap, deadline: float) -> object | None:
        """The next value of the tap, waiting until ``deadline`` (monotonic s); None then.

        Raises:
            LinkDown: the station was closed meanwhile.
        """
        with self._cond:
            while not tap.items:
                if self._closed:
                    raise LinkDown("the ground station was closed")
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return None
                self._cond.wait(left)
            return tap.items.popleft()

    def _require_link(self) -> None:
        now = time.monotonic()
        with self._cond:
            if self._connected(now):
                return
            why = self._down_reason(now)
        raise LinkDown(why)

    # -- sending --------------------------------------------------------------------------------

    def _send_value(self, value: object) -> None:
        for msg in encode(value, self._target):
            self._send_msg(msg)

    def _send_msg(self, msg: MAVLinkMessage) -> None:
        """Sign and write one frame (any thread).

        Raises:
            LinkDown: the transport is not open (station not started or closed).
            LinkError: the signing state cannot be written (nothing is sent then).
        """
        with self._io:
            transport = self._transport
            if transport is None or self._closed:
                raise LinkDown("the ground station is not running")
            self._tx.advance(self._wall())
            try:
                self._signing.reserve(self._tx.next_timestamp)
            except OSError as exc:
                raise LinkError(
                    f"{self._signing.path}: cannot write the signing state ({exc}); "
                    "nothing is sent without it"
                ) from None
            transport.write(self._tx.pack(msg))

    # -- the link thread ------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                utc = self._wall()
                self._rx.follow_clock(utc)
                received = self._receive(now, utc)
                self._periodic(now, utc)
                self._publish(received)
                self._wait(now)
        except Exception as exc:  # pragma: no cover - surfaced by status() and LinkDown
            _LOG.exception("the link thread failed")
            self._error = exc
            with self._cond:
                self._closed = True
                self._cond.notify_all()

    def _wait(self, now: float) -> None:
        due = min(self._next_heartbeat, self._next_timesync)
        timeout = min(MAX_WAIT_S, max(0.0, due - time.monotonic()))
        with self._io:
            fd = None if self._transport is None else self._transport.fileno()
        if fd is None:
            self._stop.wait(timeout)
            return
        with contextlib.suppress(OSError, ValueError):  # closed meanwhile
            select.select([fd], [], [], timeout)

    def _periodic(self, now: float, utc: float) -> None:
        cfg = self.config
        try:
            if now >= self._next_heartbeat:
                self._send_value(GcsHeartbeat())
                self._next_heartbeat = _next_due(self._next_heartbeat, 1.0 / cfg.heartbeat_hz, now)
            if now >= self._next_timesync:
                with self._cond:
                    request = self._timesync.request(utc)
                self._send_value(request)
                self._next_timesync = _next_due(self._next_timesync, cfg.timesync_interval_s, now)
        except LinkError as exc:
            self._send_failures += 1
            if self._send_failures in (1, 10, 100) or self._send_failures % 1000 == 0:
                _LOG.error("link: cannot send (%d times): %s", self._send_failures, exc)

    def _receive(self, now: float, utc: float) -> list[Received]:
        out: list[Received] = []
        total = 0
        for _ in range(MAX_READS_PER_PASS):
            with self._io:
                units = self._read_units()
            if not units:
                break
            for data, origin in units:
                total += len(data)
                genuine = False
                with self._cond:
                    self._hints.last_bytes_t = now
                    datagram = origin is not None
                    for frame in self._rx.feed(data, datagram=datagram, origin=origin):
                        genuine |= self._handle(frame, now, utc, out)
                    self._cond.notify_all()
                if genuine:
                    with self._io:
                        self._confirm(origin)
        with self._cond:
            self._meter.add(now, total)
        return out

    def _read_units(self) -> list[tuple[bytes, Address | None]]:
        """What arrived: each UDP datagram on its own with its source (so a stranger's
        partial frame never reaches into the next one), or a slice of the serial stream."""
        t = self._transport
        if t is None:
            return []
        if isinstance(t, UdpTransport):
            return [(d, a) for d, a in t.read_datagrams()]
        data = t.read()
        return [(data, None)] if data else []

    def _confirm(self, origin: Address | None) -> None:
        t = self._transport
        if isinstance(t, UdpTransport) and origin is not None:
            t.confirm(origin)
        elif t is not None:
            t.confirm_sender()

    def _handle(self, frame: Judged, now: float, utc: float, out: list[Received]) -> bool:
        """One judged frame (under _cond); True when it was authentic and the boat's."""
        msg, kind = frame.msg, frame.kind
        if frame.from_radio:
            value = decode(msg)
            if isinstance(value, RadioStatus):
                self._radio, self._radio_t = value, now
                out.append(Received(value, None, utc, None))
            return False
        if frame.verdict is not Verdict.OK:
            assert frame.verdict is not None
            if frame.src[0] == self._boat[0]:
                self._hints.refused[frame.verdict] = (now, frame.src)
            return False
        if frame.src != self._boat:
            self._foreign += 1
            self._hints.foreign = (now, frame.src)
            return False
        gap = self._seq.note(frame.src, msg.get_seq())
        self._recent.add(now, gap)
        self._frames_in[kind] += 1
        if kind == "STATUSTEXT":
            text = self._texts.feed(msg)
            if text is not None:
                self._deliver("STATUSTEXT", text)
                out.append(Received(text, None, utc, None))
            return True
        value = decode(msg)
        if value is None:
            return True
        if kind == "COMMAND_ACK":
            self._on_ack(msg, value, now)
        elif kind == "TIMESYNC":
            assert isinstance(value, TimeSync)
            self._on_timesync(value, utc)
        elif kind in ("PARAM_VALUE", "LOG_ENTRY", "LOG_DATA"):
            self._deliver(kind, value)
        else:
            if isinstance(value, Heartbeat):
                self._heartbeat, self._heartbeat_t = value, now
            elif isinstance(value, Health):
                self._uplink_loss = 100.0 * value.link_drop_rate
            boat_t = _boat_time(value)
            mapped = None if boat_t is None else self.boat_to_utc(boat_t)
            out.append(Received(value, boat_t, utc, mapped))
        return True

    def _on_ack(self, msg: MAVLinkMessage, value: object, now: float) -> None:
        if not isinstance(value, CommandAck):
            return
        if int(msg.target_system) not in (0, self.config.system_id):
            return
        pending = self._commands.get(int(msg.command))
        if pending is None or pending.ack is not None:
            return  # a late ACK of a retry, or of a command given up on
        if value.result is CommandResult.IN_PROGRESS:
            return  # MAVLink: a final ACK follows
        pending.ack, pending.ack_t = value, now

    def _on_timesync(self, value: TimeSync, utc: float) -> None:
        answer = TimeSyncState.answer(value, utc)
        if answer is None:
            self._timesync.on_answer(value, utc)
            return
        with contextlib.suppress(LinkError):
            self._send_value(answer)

    def _deliver(self, kind: str, value: object) -> None:
        for tap in self._taps:
            if kind in tap.kinds:
                tap.items.append(value)

    def _publish(self, received: list[Received]) -> None:
        if not received:
            return
        with self._cond:
            subscribers = list(self._subscribers)
        for r in received:
            for callback in subscribers:
                try:
                    callback(r)
                except Exception:
                    _LOG.exception("link: a subscriber failed on %s", type(r.value).__name__)

    # -- the link's state -----------------------------------------------------------------------

    def _connected(self, now: float) -> bool:
        t = self._heartbeat_t
        return (
            not self._closed
            and self._thread is not None
            and t is not None
            and now - t < self.config.heartbeat_timeout_s
        )

    def _transport_stats(self) -> TransportStats:
        if self._transport is not None:
            return self._transport.stats
        return TransportStats(self.config.transport, False, 0, 0, 0, 0, 0, 0, 0, "not started")

    def _down_reason(self, now: float) -> str:
        """Why the link is down, in words (under _cond)."""
        cfg = self.config
        if self._error is not None:
            return f"the link thread failed: {self._error}"
        if self._closed:
            return "the ground station is closed"
        if self._thread is None:
            return "the ground station is not started"
        with self._io:
            ts = self._transport_stats()
        who = f"boat {cfg.boat_system_id}"
        if self._heartbeat_t is None:
            parts = [f"no heartbeat from {who} yet on {ts.name}"]
        else:
            age = now - self._heartbeat_t
            parts = [
                f"no heartbeat from {who} for {age:.1f} s (timeout {cfg.heartbeat_timeout_s:g} s)"
                f" on {ts.name}"
            ]
        if not ts.connected and ts.last_error:
            parts.append(ts.last_error)
        recent = {v: src for v, (t, src) in self._hints.refused.items() if now - t <= HINT_WINDOW_S}
        if Verdict.BAD_SIGNATURE in recent:
            parts.append("its frames fail the signature check: is the key the boat's?")
        if Verdict.UNSIGNED in recent:
            parts.append("its frames arrive unsigned: is signing set up on the boat?")
        if Verdict.STALE_STREAM in recent:
            parts.append("its signing clock is over a minute behind this PC's: set both (NTP)")
        if Verdict.REPLAY in recent:
            parts.append("its frames look replayed (a second boat with the same ids and key?)")
        foreign = self._hints.foreign
        if foreign is not None and now - foreign[0] <= HINT_WINDOW_S:
            sys_, comp = foreign[1]
            parts.append(
                f"signed frames arrive from system {sys_}/{comp}: is boat_system_id "
                f"{cfg.boat_system_id}/{cfg.boat_component_id} right?"
            )
        last = self._hints.last_bytes_t
        if last is None or now - last > HINT_WINDOW_S:
            parts.append("nothing arrives on the transport")
        return "; ".join(parts)


__all__ = ["MAX_WAIT_S", "PendingCommand", "StationCore", "Subscriber"]
