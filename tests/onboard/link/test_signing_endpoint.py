"""Who the endpoint listens to: signed frames from the ground station only; forged, unsigned,
replayed and foreign frames are refused or ignored and counted; a forged frame with a future
timestamp does not lock out the genuine frames after it."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from onboard.link import LinkEndpoint
from shared.link.receiver import SIK_COMPONENT_ID, SIK_SYSTEM_ID
from shared.protocol.mapping import StatusTextAssembler, Target, encode
from shared.protocol.mavlink import MAVLink, mavlink2
from shared.protocol.signing import (
    SignatureVerifier,
    Verdict,
    load_key,
    passphrase_key,
    write_key_file,
)
from shared.telemetry import (
    Arm,
    CommandResult,
    GcsHeartbeat,
    RadioStatus,
    SetSpeed,
)
from tests.onboard.link.support import (
    GCS_COMPONENT,
    GCS_SYSTEM,
    KEY,
    WRONG_KEY,
    FakeAgent,
    Gcs,
    MemoryTransport,
    of_type,
    profile,
)

NOW = 1.8e9  # Unix time, the boat's wall clock in these tests
TEN_YEARS_S = 10 * 365 * 86400


def _boat(agent: FakeAgent | None = None) -> tuple[LinkEndpoint, MemoryTransport, FakeAgent]:
    transport, agent = MemoryTransport(), agent or FakeAgent()
    return LinkEndpoint(transport, profile(), KEY, agent, wall_clock=lambda: NOW), transport, agent


def _acks(gcs: Gcs, transport: MemoryTransport) -> list[Any]:
    return of_type(gcs.parse(transport.take()), "COMMAND_ACK")


def _texts(gcs: Gcs, frames: list[bytes]) -> list[str]:
    joiner = StatusTextAssembler()
    whole = (joiner.feed(m) for m in of_type(gcs.parse(frames), "STATUSTEXT"))
    return [t.text for t in whole if t is not None]


def test_unsigned_and_wrongly_signed_commands_are_refused_and_counted() -> None:
    ep, transport, agent = _boat()
    shore = Gcs(unix_time_s=NOW)
    transport.incoming.append(Gcs(signed=False).value(Arm()))
    transport.incoming.append(Gcs(key=WRONG_KEY, unix_time_s=NOW).value(Arm()))
    ep.service(0.0)
    out = transport.take()
    assert agent.commands == []
    assert of_type(Gcs().parse(out), "COMMAND_ACK") == []  # no answer to the unauthenticated
    s = ep.stats()
    assert s.verdicts["unsigned"] == 1 and s.verdicts["bad_signature"] == 1
    assert s.refused == {"COMMAND_LONG": 2}
    assert s.link_errors == 2
    assert s.audit == {"unsigned": 1, "bad_signature": 1}
    ep.service(0.5)
    assert _texts(shore, transport.take()) == []  # a summary a second, not a text a frame
    ep.service(1.0)
    (text,) = _texts(shore, transport.take())  # one summary says what happened
    assert text.startswith("link refused 2 frames in 1.0 s"), text
    assert "1 unsigned COMMAND_LONG from 255/190" in text
    assert "1 bad signature COMMAND_LONG from 255/190" in text
    # the genuine ground station is still obeyed
    transport.incoming.append(shore.value(Arm()))
    ep.service(1.02)
    (ack,) = _acks(shore, transport)
    assert ack.result == CommandResult.ACCEPTED and agent.commands == [Arm()]


def test_forged_future_timestamp_does_not_block_genuine_commands() -> None:
    """A forger copies the shore's stream identity (system, component, link id) with a
    timestamp ten years ahead. pymavlink's own check would then refuse every genuine frame as
    a replay; through the endpoint, the genuine commands that follow all act."""
    ep, transport, agent = _boat()
    shore = Gcs(unix_time_s=NOW)
    forger = Gcs(key=WRONG_KEY, unix_time_s=NOW + TEN_YEARS_S)
    transport.incoming.append(shore.value(SetSpeed(0.5)))
    ep.service(0.0)
    transport.incoming.append(forger.value(SetSpeed(3.0)))
    ep.service(0.02)
    for i, speed in enumerate((0.75, 1.0, 1.25)):  # exact in float32
        transport.incoming.append(shore.value(SetSpeed(speed)))
        ep.service(0.04 + 0.02 * i)
    assert agent.commands == [SetSpeed(0.5), SetSpeed(0.75), SetSpeed(1.0), SetSpeed(1.25)]
    acks = _acks(shore, transport)
    assert [a.result for a in acks] == [CommandResult.ACCEPTED] * 4
    s = ep.stats()
    assert s.verdicts["bad_signature"] == 1 and s.verdicts["ok"] == 4 and s.verdicts["replay"] == 0


def test_replayed_frame_is_refused() -> None:
    ep, transport, agent = _boat()
    frame = Gcs(unix_time_s=NOW).value(Arm())
    transport.incoming.extend([frame, frame])
    ep.service(0.0)
    assert agent.commands == [Arm()]
    assert ep.stats().verdicts["replay"] == 1


def test_stream_far_behind_the_boat_clock_is_refused_with_advice() -> None:
    ep, transport, agent = _boat()
    transport.incoming.append(Gcs(unix_time_s=NOW - 3 * 3600).value(Arm()))
    ep.service(0.0)
    assert agent.commands == []
    assert ep.stats().verdicts["stale_stream"] == 1
    (text,) = _texts(Gcs(), transport.take())
    assert "10800 s behind" in text and "NTP" in text


def test_frames_from_other_systems_are_ignored_and_counted() -> None:
    ep, transport, agent = _boat()
    other = Gcs(system=200, unix_time_s=NOW)  # has the key, but is not our ground station
    transport.incoming.append(other.value(Arm()))
    transport.incoming.append(other.value(GcsHeartbeat(), None))
    ep.service(0.0)
    assert agent.commands == [] and ep.last_gcs_heartbeat_s is None
    s = ep.stats()
    assert s.foreign_frames == 2 and s.verdicts["ok"] == 2 and s.frames_in == {}


def test_only_signed_ground_station_heartbeats_count() -> None:
    ep, transport, _ = _boat()
    transport.incoming.append(Gcs(signed=False).value(GcsHeartbeat(), None))
    ep.service(1.0)
    assert ep.last_gcs_heartbeat_s is None
    transport.incoming.append(Gcs(unix_time_s=NOW).value(GcsHeartbeat(), None))
    ep.service(2.0)
    assert ep.last_gcs_heartbeat_s == 2.0
    assert transport.confirmed == 1  # the transport is told who proved itself


def test_commands_for_another_system_are_not_acted_on() -> None:
    ep, transport, agent = _boat()
    transport.incoming.append(Gcs(unix_time_s=NOW).value(Arm(), Target(7, 1)))
    ep.service(0.0)
    assert agent.commands == [] and ep.stats().misaddressed == 1


def test_sik_radio_status_is_recorded_unsigned() -> None:
    ep, transport, _ = _boat()
    radio = MAVLink(None, srcSystem=SIK_SYSTEM_ID, srcComponent=SIK_COMPONENT_ID)
    status = RadioStatus(180, 170, 90, 40, 42, 3, 1)
    (msg,) = encode(status)
    transport.incoming.append(bytes(msg.pack(radio)))
    ep.service(5.0)
    assert ep.radio_status == status and ep.radio_status_s == 5.0
    # the same message from anyone else must be signed
    spoof = MAVLink(None, srcSystem=GCS_SYSTEM, srcComponent=GCS_COMPONENT)
    (msg,) = encode(RadioStatus(1, 1, 1, 1, 1, 1, 1))
    transport.incoming.append(bytes(msg.pack(spoof)))
    ep.service(6.0)
    assert ep.radio_status == status and ep.stats().refused == {"RADIO_STATUS": 1}


def test_garbage_and_corrupt_frames_are_counted_never_fatal(rng) -> None:  # type: ignore[no-untyped-def]
    ep, transport, agent = _boat()
    shore = Gcs(unix_time_s=NOW)
    corrupt = bytearray(shore.value(SetSpeed(1.0)))
    corrupt[14] ^= 0xFF  # breaks the checksum
    transport.incoming.append(bytes(rng.integers(0, 256, 300, dtype="u1")))
    transport.incoming.append(bytes(corrupt))
    transport.incoming.append(shore.value(Arm()))
    for i in range(3):
        ep.service(0.02 * i)
    assert agent.commands == [Arm()]
    assert ep.stats().parse_errors >= 2


def test_unknown_message_ids_are_counted() -> None:
    ep, transport, _ = _boat()
    shore = Gcs(unix_time_s=NOW)
    # a well-formed frame of a message the common dialect does not have (id 0xABCDE)
    frame = bytearray(shore.frame(mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)))
    frame[7:10] = (0xABCDE).to_bytes(3, "little")
    transport.incoming.append(bytes(frame))
    ep.service(0.0)
    assert ep.stats().unknown_messages == 1


def test_a_passphrase_key_file_lets_a_pymavlink_station_signing_with_that_passphrase_in(
    tmp_path: Path,
) -> None:
    """The key ``tankpilot keygen --passphrase`` writes is the one a station that hashes the
    passphrase as MAVProxy does signs with: pymavlink's own signing, its key the SHA-256 of
    the passphrase worked out here, its link id pymavlink's default 0 (MAVProxy has no
    setting for it). A station with another passphrase's key is refused."""
    passphrase = "tow-tank-7 orange lathe quartz"
    write_key_file(tmp_path / "boat.key", passphrase_key(passphrase))
    transport, agent = MemoryTransport(), FakeAgent()
    key = load_key(tmp_path / "boat.key")
    ep = LinkEndpoint(transport, profile(), key, agent, wall_clock=lambda: NOW)

    def station(phrase: str, component: int) -> MAVLink:
        tx = MAVLink(None, srcSystem=GCS_SYSTEM, srcComponent=component)
        tx.signing.secret_key = hashlib.sha256(phrase.encode("ascii")).digest()
        tx.signing.link_id = 0
        tx.signing.timestamp = int((NOW - 1_420_070_400) * 100_000)  # 10 µs since 2015
        tx.signing.sign_outgoing = True
        return tx

    def arm(tx: MAVLink) -> bytes:
        (msg,) = encode(Arm(), Target(1, 1))
        return bytes(msg.pack(tx))

    transport.incoming.append(arm(station("tow-tank-7 orange lathe quartZ", 231)))
    ep.service(0.0)
    assert agent.commands == [] and ep.stats().verdicts["bad_signature"] == 1
    transport.incoming.append(arm(station(passphrase, 230)))  # MAVProxy's component
    ep.service(0.02)
    # what the boat sent back is signed with the same key, and holds the ACK
    rx, check = MAVLink(None), SignatureVerifier(hashlib.sha256(passphrase.encode()).digest())
    replies = [m for f in transport.take() for m in rx.parse_buffer(bytearray(f)) or []]
    assert {
        check.verify(m.get_msgbuf(), m.get_srcSystem(), m.get_srcComponent()) for m in replies
    } == {Verdict.OK}
    (ack,) = (m for m in replies if m.get_type() == "COMMAND_ACK")
    assert ack.result == CommandResult.ACCEPTED and agent.commands == [Arm()]
    assert ep.stats().verdicts["ok"] == 1
