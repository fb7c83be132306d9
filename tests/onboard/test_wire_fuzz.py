"""Fuzz of the device line codecs (onboard/drivers/wire): whatever bytes a port delivers, a
parser answers with a reading or its own refusal, never an exception; garbage before genuine
data costs only the garbage; a damaged VN-100 line is never taken for another reading.
Seeded (tests/conftest.py's hypothesis profile)."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from onboard.drivers.wire import lrf, maestro, maxbotix, vn100

junk = st.binary(max_size=200)
splits = st.integers(1, 9)


def _fed(parser: maxbotix.FrameParser | maestro.CommandParser, data: bytes, n: int) -> list:  # type: ignore[type-arg]
    out: list = []  # type: ignore[type-arg]
    for i in range(0, len(data), n):
        out += parser.feed(data[i : i + n])
    return out


@given(junk)
def test_vn100_any_bytes_are_a_reading_with_finite_fields_or_a_line_error(line: bytes) -> None:
    got = vn100.parse_vnymr(line)
    if isinstance(got, vn100.Vnymr):
        values = [
            got.yaw_deg,
            got.pitch_deg,
            got.roll_deg,
            *got.mag_gauss,
            *got.accel_mps2,
            *got.gyro_rad_s,
        ]
        assert all(math.isfinite(v) for v in values)
    else:
        assert isinstance(got, vn100.LineError)


angles = st.floats(-179.0, 179.0)
vec = st.tuples(st.floats(-9.0, 9.0), st.floats(-9.0, 9.0), st.floats(-9.0, 9.0))


@given(angles, angles, angles, vec, vec, vec, st.data())
def test_a_vn100_line_with_any_byte_changed_is_refused_or_reads_the_same(
    yaw: float,
    pitch: float,
    roll: float,
    mag: tuple[float, float, float],
    accel: tuple[float, float, float],
    gyro: tuple[float, float, float],
    data: st.DataObject,
) -> None:
    """The XOR checksum changes with any one byte of the body: a line damaged on the wire is
    refused, never read as another attitude (a byte of the frame, CR LF, or a hex digit's
    case may change and leave the same reading)."""
    line = vn100.format_vnymr(vn100.Vnymr(yaw, pitch, roll, mag, accel, gyro))
    original = vn100.parse_vnymr(line)
    assert isinstance(original, vn100.Vnymr)
    i = data.draw(st.integers(0, len(line) - 1), label="position")
    b = data.draw(st.integers(0, 255).filter(lambda v: v != line[i]), label="byte")
    damaged = line[:i] + bytes([b]) + line[i + 1 :]
    got = vn100.parse_vnymr(damaged)
    assert isinstance(got, vn100.LineError) or got == original, (damaged, got)


@given(junk)
def test_lrf_any_bytes_are_a_finite_distance_or_none(line: bytes) -> None:
    got = lrf.parse_line(line)
    assert got is None or math.isfinite(got)


@given(junk, st.lists(st.integers(0, 9999), min_size=1, max_size=10), splits)
def test_maxbotix_garbage_costs_only_its_own_bytes(
    garbage: bytes, readings: list[int], split: int
) -> None:
    stream = garbage + b"".join(maxbotix.format_frame(r) for r in readings)
    out = _fed(maxbotix.FrameParser(), stream, split)
    assert all(0 <= r <= 9999 for r in out)
    assert out[-len(readings) :] == readings  # every genuine frame after the garbage


@given(junk, st.integers(0, 23), st.floats(500.0, 2500.0), splits)
def test_maestro_garbage_costs_only_its_own_bytes(
    garbage: bytes, channel: int, pulse: float, split: int
) -> None:
    """The compact protocol's data bytes are below 0x80, so a command byte always starts a
    new command: the genuine commands after any garbage all come out."""
    genuine = maestro.set_target(channel, pulse) + maestro.get_position(channel)
    out = _fed(maestro.CommandParser(), garbage + genuine, split)
    assert all(0 <= c.channel <= 23 for c in out)  # the Mini Maestro 24's channels
    tail = [(c.op, c.channel) for c in out[-2:]]
    assert tail == [(maestro.SET_TARGET, channel), (maestro.GET_POSITION, channel)], out
    assert out[-2].value == maestro.us_to_qus(pulse)
