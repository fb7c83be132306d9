"""MAVLink 2 message signing: keys, outgoing timestamps and a verifier that cannot be poisoned.

Why our own verifier: pymavlink's ``check_signature`` records a stream's timestamp *before* it
checks the signature, so one forged frame carrying a far-future timestamp makes every
genuine frame after it look like a replay. :class:`SignatureVerifier` checks the HMAC first
and only then moves the stream's timestamp, so forged frames change nothing. Receivers parse
with a pymavlink ``MAVLink`` object that has no key (it then accepts signed frames without
judging them) and pass every frame through the verifier.

Signature (MAVLink 2 spec, "Message signing"): the first 6 bytes of
SHA-256(secret_key ‖ header ‖ payload ‖ CRC ‖ link_id ‖ timestamp), the timestamp in units of
10 µs since 2015-01-01 00:00 UTC, 48 bits, strictly increasing per (link_id, system,
component) stream.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

from shared.protocol.mavlink import MAVLink

#: Unix time of the MAVLink signing epoch, 2015-01-01 00:00:00 UTC.
SIGNING_EPOCH_UNIX_S = 1_420_070_400
#: A new stream may start at most this far behind our own timestamp (1 minute, as the spec's
#: reference implementation; units of 10 µs).
NEW_STREAM_TOLERANCE = 6_000_000
#: Signed-frame trailer: link id (1) + timestamp (6) + signature (6).
SIGNATURE_BLOCK_LEN = 13
#: Key length (bytes).
KEY_LEN = 32


class KeyFileError(ValueError):
    """A signing key file that is missing, unreadable or malformed."""


def load_key(path: str | Path) -> bytes:
    """Read a 32-byte signing key stored as 64 hexadecimal characters, from a file only its
    owner can read (as ssh insists of a private key: a key others can read is no secret).

    Raises:
        KeyFileError: naming the file and what is wrong with it (for a file its group or
            others can read, the ``chmod 600`` that fixes it).
    """
    p = Path(path)
    try:
        mode = stat.S_IMODE(p.stat().st_mode)
    except FileNotFoundError:
        raise KeyFileError(f"{p}: signing key file not found") from None
    except OSError as exc:
        raise KeyFileError(f"{p}: signing key file cannot be read: {exc}") from None
    if mode & 0o077:
        raise KeyFileError(
            f"{p}: signing key file can be read by its group or others (mode {mode:04o}); "
            f"a key others can read is no secret. Fix it with: chmod 600 {p}"
        )
    try:
        text = p.read_text(encoding="ascii").strip()
    except FileNotFoundError:
        raise KeyFileError(f"{p}: signing key file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise KeyFileError(f"{p}: signing key file cannot be read: {exc}") from None
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise KeyFileError(f"{p}: signing key must be 64 hexadecimal characters") from None
    if len(key) != KEY_LEN:
        raise KeyFileError(
            f"{p}: signing key is {len(key)} bytes; it must be {KEY_LEN} (64 hex characters)"
        )
    return key


def generate_key_file(path: str | Path, overwrite: bool = False) -> bytes:
    """Write a new random key to ``path`` (mode 0600) and return it."""
    return write_key_file(path, secrets.token_bytes(KEY_LEN), overwrite=overwrite)


def write_key_file(path: str | Path, key: bytes, overwrite: bool = False) -> bytes:
    """Write ``key`` to ``path`` as 64 hex characters, readable by its owner only (mode
    0600), and return it; an existing file is kept unless ``overwrite``."""
    if len(key) != KEY_LEN:
        raise ValueError(f"signing key must be {KEY_LEN} bytes")
    p = Path(path)
    if p.exists() and not overwrite:
        raise KeyFileError(f"{p}: exists; refusing to overwrite a signing key")
    p.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, stat.S_IRUSR | stat.S_IWUSR)
    # O_CREAT's mode applies to a new file only: an overwritten one is narrowed too
    os.fchmod(fd, stat.S_IRUSR | stat.S_IWUSR)
    with os.fdopen(fd, "w", encoding="ascii") as f:
        f.write(key.hex() + "\n")
    return key


class PassphraseError(ValueError):
    """A passphrase other ground stations could not turn into the same key."""


def passphrase_key(passphrase: str) -> bytes:
    """The 32-byte signing key MAVProxy's ``signing key PASSPHRASE`` and ``signing setup``
    commands make: the SHA-256 digest of the passphrase's ASCII bytes (MAVProxy's signing
    module encodes the passphrase as ASCII and hashes it once, no salt, no stretching).
    Such a key is only as strong as its passphrase: anyone who overhears one signed frame
    can test guesses against it offline.

    A passphrase MAVProxy cannot type the same way is refused rather than hashed into a key
    it would never reproduce: it must be printable ASCII (MAVProxy encodes ASCII only), with
    no double quote (MAVProxy's command line quotes with it: a passphrase with spaces is
    typed there as ``signing key "two words"``) and no leading or trailing space (MAVProxy
    strips the command line).

    Raises:
        PassphraseError: naming what is wrong and what is allowed.
    """
    if not passphrase:
        raise PassphraseError("the passphrase is empty; type at least one character")
    bad = sorted({c for c in passphrase if not (" " <= c <= "~") or c == '"'})
    if bad:
        shown = ", ".join(repr(c) for c in bad)
        raise PassphraseError(
            f"the passphrase holds {shown}: allowed are printable ASCII characters "
            "(letters, digits, space and punctuation) other than the double quote, which "
            "MAVProxy's command line quotes with"
        )
    if passphrase != passphrase.strip(" "):
        raise PassphraseError(
            "the passphrase begins or ends with a space, which MAVProxy's command line "
            "strips: remove it"
        )
    return hashlib.sha256(passphrase.encode("ascii")).digest()


def signing_timestamp(unix_time_s: float) -> int:
    """A signing timestamp (10 µs units since 2015-01-01 UTC) for a Unix time."""
    return max(0, int((unix_time_s - SIGNING_EPOCH_UNIX_S) * 100_000))


def setup_signed_sender(mav: MAVLink, key: bytes, link_id: int, unix_time_s: float) -> None:
    """Make ``mav`` sign what it sends. Use a *separate* ``MAVLink`` object, without a key,
    to parse what arrives, and judge it with :class:`SignatureVerifier`."""
    if len(key) != KEY_LEN:
        raise ValueError(f"signing key must be {KEY_LEN} bytes")
    mav.signing.secret_key = key
    mav.signing.link_id = link_id & 0xFF
    mav.signing.timestamp = signing_timestamp(unix_time_s)
    mav.signing.sign_outgoing = True


def advance_sender_clock(mav: MAVLink, unix_time_s: float) -> None:
    """Keep the outgoing timestamp at least at the wall clock (it only ever increases)."""
    mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp(unix_time_s))


class Verdict(StrEnum):
    """What the verifier decided about one frame."""

    OK = "ok"
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad_signature"
    REPLAY = "replay"
    STALE_STREAM = "stale_stream"


#: Origins (source addresses) remembered per stream (assumption: far above the few ground
#: stations a tank has; an origin pushed out must then be newer than the whole stream again).
MAX_ORIGINS_PER_STREAM = 8

Stream = tuple[int, int, int]
"""A signing stream: (link id, source system, source component)."""


def frame_stream(frame: bytes | bytearray, src_system: int, src_component: int) -> Stream | None:
    """The signing stream of a signed MAVLink 2 frame; None for an unsigned one."""
    if len(frame) < 12 + SIGNATURE_BLOCK_LEN or frame[0] != 0xFD or not frame[2] & 0x01:
        return None
    return (frame[-SIGNATURE_BLOCK_LEN], src_system, src_component)


def frame_timestamp(frame: bytes | bytearray) -> int:
    """The signing timestamp of a signed frame (10 µs units since 2015-01-01 UTC)."""
    return int.from_bytes(frame[-12:-6], "little")


@dataclass
class SignatureVerifier:
    """Judges incoming signed MAVLink 2 frames, HMAC first, timestamps second.

    ``streams`` holds the newest authentic timestamp of every stream (link id, system,
    component); a frame not newer than it is a replay. A stream seen for the first time may
    start at most ``new_stream_tolerance`` behind ``now_timestamp`` (the wall clock, or the
    newest authentic timestamp if that is ahead). ``floors`` preloads streams from a
    previous boot (:meth:`set_floor`), so a replay across a restart is refused as well.

    ``origin`` (optional, per frame: the UDP source address) keeps one sender's timestamps
    apart from another's on the *same* stream — two ground stations configured with the same
    ids must not make each other's frames look like replays. A frame from an origin that
    has not yet spoken on a stream must be newer than everything the stream has carried, so
    a recorded frame sent from a new address is still a replay.

    ``counts`` holds how many frames got each verdict, for telemetry and the log.
    """

    key: bytes
    now_timestamp: int = 0
    new_stream_tolerance: int = NEW_STREAM_TOLERANCE
    streams: dict[Stream, int] = field(default_factory=dict)
    counts: dict[Verdict, int] = field(default_factory=lambda: dict.fromkeys(Verdict, 0))
    origins: dict[Stream, dict[object, int]] = field(default_factory=dict)

    def set_floor(self, stream: Stream, timestamp: int) -> None:
        """Refuse every frame of ``stream`` not newer than ``timestamp`` (never lowers it)."""
        self.streams[stream] = max(self.streams.get(stream, 0), int(timestamp))

    def verify(
        self,
        frame: bytes | bytearray,
        src_system: int,
        src_component: int,
        origin: object | None = None,
    ) -> Verdict:
        """Judge one complete frame (``msg.get_msgbuf()``) from ``src_system/src_component``,
        arrived from ``origin`` (a source address; None on a point-to-point link)."""
        verdict = self._judge(bytes(frame), src_system, src_component, origin)
        self.counts[verdict] += 1
        return verdict

    def _judge(
        self, frame: bytes, src_system: int, src_component: int, origin: object | None
    ) -> Verdict:
        # MAVLink 2 frame: STX 0xFD, len, incompat_flags (bit 0 = signed), ...
        stream = frame_stream(frame, src_system, src_component)
        if stream is None:
            return Verdict.UNSIGNED
        expected = hashlib.sha256(self.key + frame[:-6]).digest()[:6]
        if not hmac.compare_digest(expected, frame[-6:]):
            return Verdict.BAD_SIGNATURE
        timestamp = frame_timestamp(frame)
        last = self.streams.get(stream)
        known = None if origin is None else self.origins.get(stream)
        if last is None:
            if timestamp + self.new_stream_tolerance < self.now_timestamp:
                return Verdict.STALE_STREAM
        elif known is not None and origin in known:
            if timestamp <= known[origin]:
                return Verdict.REPLAY
        elif timestamp <= last:
            return Verdict.REPLAY
        # only an authentic frame moves the stream and our clock
        self.streams[stream] = max(last or 0, timestamp)
        if origin is not None:
            mine = self.origins.setdefault(stream, {})
            mine.pop(origin, None)
            mine[origin] = timestamp  # newest last: the first is the longest silent
            while len(mine) > MAX_ORIGINS_PER_STREAM:
                del mine[next(iter(mine))]
        self.now_timestamp = max(self.now_timestamp, timestamp)
        return Verdict.OK
