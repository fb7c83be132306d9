"""Framing that strangers cannot poison: ``fd ff`` and other false starts cost only their own
bytes, on a byte stream and per datagram; a fuzz of random bytes between genuine frames."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from shared.link.framer import Framer, Unknown
from shared.link.receiver import FrameReceiver
from shared.link.sender import SignedSender
from shared.protocol.mapping import Target, encode
from shared.protocol.signing import Verdict
from shared.telemetry import GcsHeartbeat, ParamRequestRead, SetSpeed

KEY = bytes(range(32))
NOW = 1.8e9
POISON = b"\xfd\xff"


def _sender() -> SignedSender:
    return SignedSender(KEY, system=255, component=190, link_id=1, unix_time_s=NOW)


def _frames(n: int) -> list[bytes]:
    tx = _sender()
    values = [GcsHeartbeat(), SetSpeed(0.5), ParamRequestRead(name="HULL_B")]
    return [tx.pack(encode(values[i % 3], Target(2, 1))[0]) for i in range(n)]


def _kinds(found: list[object]) -> list[str]:
    return [m.get_type() for m in found if not isinstance(m, Unknown)]  # type: ignore[attr-defined]


def test_fd_ff_datagrams_poison_no_genuine_datagram() -> None:
    framer = Framer()
    frames = _frames(20)
    got: list[object] = []
    for f in frames:
        got += framer.feed_datagram(POISON)
        got += framer.feed_datagram(f)
    assert len(_kinds(got)) == 20
    assert framer.bad_events == 20 and framer.bad_bytes == 40


def test_fd_ff_in_a_byte_stream_costs_its_own_two_bytes() -> None:
    """pymavlink would wait for a 255-byte payload and swallow the frames behind it."""
    framer = Framer()
    frames = _frames(6)
    got = framer.feed(POISON + b"".join(frames[:3]))
    assert len(_kinds(got)) == 3 and framer.bad_bytes == 2
    got = framer.feed(POISON)  # at the end of what arrived: it waits...
    assert got == [] and framer.pending == 2
    got = framer.feed(frames[3])  # ...and the next frame shows it was garbage
    assert len(_kinds(got)) == 1 and framer.pending == 0 and framer.bad_bytes == 4


def test_a_bad_checksum_resyncs_from_the_byte_after_its_start() -> None:
    framer = Framer()
    a, b, c = _frames(3)
    bad = bytearray(a)
    bad[1] = len(a) - 25 + len(b)  # its length byte claims the next frame too
    bad[12] ^= 0x55
    got = framer.feed(bytes(bad) + b + c)
    assert len(_kinds(got)) == 2  # b and c, though bad claimed b's bytes
    assert framer.bad_events >= 1


def test_an_implausible_length_is_dropped_at_once() -> None:
    framer = Framer()
    (hb,) = _frames(1)
    fake = bytearray(hb[:10])
    fake[1] = 200  # HEARTBEAT's payload is 9 bytes
    got = framer.feed(bytes(fake))
    assert got == [] and framer.pending == 0


def test_a_datagram_holds_whole_frames_and_its_leftovers_are_dropped() -> None:
    framer = Framer()
    a, b = _frames(2)
    got = framer.feed_datagram(a + b[:15])
    assert len(_kinds(got)) == 1 and framer.bad_bytes >= 15
    got = framer.feed_datagram(b[15:])  # the rest of b never joins its head
    assert got == []


def test_fuzz_random_bytes_between_genuine_frames_lose_under_one_percent() -> None:
    rng = np.random.default_rng(11)
    frames = _frames(2000)
    stream = bytearray()
    for f in frames:
        n = int(rng.integers(0, 40))
        junk = bytearray(rng.integers(0, 256, n, dtype=np.uint8).tobytes())
        if rng.random() < 0.3:  # a false start of a real message with a long length
            junk += bytes([0xFD, int(rng.integers(1, 256))])
        stream += junk + f
    for datagram in (False, True):
        rx = FrameReceiver(KEY, NOW)
        ok = 0
        if datagram:  # each genuine frame with the junk before it, in one datagram
            pos = 0
            for f in frames:
                end = stream.index(f, pos) + len(f)
                ok += sum(
                    j.verdict is Verdict.OK for j in rx.feed(bytes(stream[pos:end]), datagram=True)
                )
                pos = end
        else:
            for k in range(0, len(stream), 57):  # arbitrary read sizes
                ok += sum(j.verdict is Verdict.OK for j in rx.feed(bytes(stream[k : k + 57])))
        assert ok >= 0.99 * len(frames), (datagram, ok)


@given(st.binary(max_size=600), st.integers(1, 64))
def test_any_bytes_in_any_reads_never_raise_and_never_pile_up(data: bytes, split: int) -> None:
    """Property: whatever arrives, the framer answers with frames (decoded or unknown) and
    keeps at most one frame's worth of bytes waiting (a MAVLink 2 frame is at most 280)."""
    fr = Framer()
    for k in range(0, len(data), split):
        for m in fr.feed(data[k : k + split]):
            assert isinstance(m, Unknown) or hasattr(m, "get_type")
        assert fr.pending <= 280
    for m in Framer().feed_datagram(data):
        assert isinstance(m, Unknown) or hasattr(m, "get_type")


@given(st.binary(max_size=120), st.integers(0, 2), st.booleans())
def test_a_genuine_frame_after_any_garbage_is_found(
    garbage: bytes, which: int, datagram: bool
) -> None:
    """Property: garbage before a genuine frame, in one datagram or on a byte stream read
    in one piece, never hides the frame."""
    frame = _frames(3)[which]
    rx = FrameReceiver(KEY, NOW)
    got = rx.feed(garbage + frame, datagram=datagram)
    assert any(j.verdict is Verdict.OK for j in got), (garbage, [j.verdict for j in got])
