"""Pololu Maestro servo controller, compact protocol (docs/DRIVERS.md).

Set target ``0x84, channel, target & 0x7F, (target >> 7) & 0x7F`` with the target in
quarter-microseconds (1500 µs → 6000); set speed ``0x87`` and set acceleration ``0x89`` have
the same layout; get position ``0x90, channel`` answers two bytes little-endian (quarter-µs);
get errors ``0xA1`` answers two bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

SET_TARGET = 0x84
SET_SPEED = 0x87
SET_ACCELERATION = 0x89
GET_POSITION = 0x90
GET_ERRORS = 0xA1

#: Largest target the 14-bit field can carry (quarter-µs).
MAX_TARGET_QUS = 0x3FFF


def us_to_qus(pulse_us: float) -> int:
    """Microseconds → quarter-microseconds, the Maestro's unit."""
    return round(pulse_us * 4.0)


def _three_byte(command: int, channel: int, value: int) -> bytes:
    if not 0 <= channel <= 23:
        raise ValueError(f"channel must be 0..23, got {channel}")
    if not 0 <= value <= MAX_TARGET_QUS:
        raise ValueError(f"value must be 0..{MAX_TARGET_QUS}, got {value}")
    return bytes([command, channel, value & 0x7F, (value >> 7) & 0x7F])


def set_target(channel: int, pulse_us: float) -> bytes:
    return _three_byte(SET_TARGET, channel, us_to_qus(pulse_us))


def set_speed(channel: int, speed: int) -> bytes:
    return _three_byte(SET_SPEED, channel, speed)


def set_acceleration(channel: int, accel: int) -> bytes:
    return _three_byte(SET_ACCELERATION, channel, accel)


def get_position(channel: int) -> bytes:
    return bytes([GET_POSITION, channel])


def get_errors() -> bytes:
    return bytes([GET_ERRORS])


def decode_u16(reply: bytes) -> int:
    """A two-byte little-endian reply (position in quarter-µs, or the error bits)."""
    if len(reply) != 2:
        raise ValueError(f"a Maestro reply is 2 bytes, got {len(reply)}")
    return reply[0] | (reply[1] << 8)


def encode_u16(value: int) -> bytes:
    return bytes([value & 0xFF, (value >> 8) & 0xFF])


@dataclass(frozen=True, slots=True)
class MaestroCommand:
    """One decoded command: ``op`` is the command byte; ``value`` is quarter-µs for a target."""

    op: int
    channel: int = 0
    value: int = 0


@dataclass
class CommandParser:
    """Incremental decoder of the compact protocol (what the emulated controller reads)."""

    bad_bytes: int = 0
    _buf: bytearray = field(default_factory=bytearray)

    def feed(self, data: bytes) -> list[MaestroCommand]:
        out: list[MaestroCommand] = []
        self._buf += data
        buf = self._buf
        i = 0
        while i < len(buf):
            op = buf[i]
            if op in (SET_TARGET, SET_SPEED, SET_ACCELERATION):
                if len(buf) - i < 4:
                    break
                ch, lo, hi = buf[i + 1], buf[i + 2], buf[i + 3]
                if lo > 0x7F or hi > 0x7F or ch > 23:
                    self.bad_bytes += 1
                    i += 1
                    continue
                out.append(MaestroCommand(op, ch, lo | (hi << 7)))
                i += 4
            elif op == GET_POSITION:
                if len(buf) - i < 2:
                    break
                if buf[i + 1] > 23:  # a command byte (≥ 0x80) or no channel: resync on it
                    self.bad_bytes += 1
                    i += 1
                    continue
                out.append(MaestroCommand(op, buf[i + 1]))
                i += 2
            elif op == GET_ERRORS:
                out.append(MaestroCommand(op))
                i += 1
            else:
                self.bad_bytes += 1
                i += 1
        del buf[:i]
        return out
