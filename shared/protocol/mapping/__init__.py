"""Domain values ⇄ MAVLink 2 messages: the single place the link mapping is written.

Every value in :mod:`shared.telemetry` has one encoding here, and every message the system
understands has one decoding; docs/LINK.md documents the table. The mapping is a table of
codecs (:data:`CODECS`): each :class:`~shared.protocol.mapping.codec.Codec` pairs one value's
encoder with the decoder of its message, written side by side, so a round trip reads in one
place. The codecs live by family: ``streams.py`` (what the boat streams), ``text.py``
(STATUSTEXT), ``commands.py`` (COMMAND_LONG and COMMAND_ACK), ``parameters.py``, ``logs.py``;
:func:`encode` and :func:`decode` here only look the codec up. Quantisation on the wire:

============================  =====================================  =======================
domain value                  MAVLink message                        precision on the wire
============================  =====================================  =======================
Heartbeat                     HEARTBEAT (SURFACE_BOAT, custom_mode   exact
                              = run_state | stop_reason << 8)
GcsHeartbeat                  HEARTBEAT (GCS)                        exact
Health                        SYS_STATUS                             load 0.1 %, V in mV
Attitude                      ATTITUDE (yaw = estimated ψ)           float32, time 1 ms
TankPosition                  LOCAL_POSITION_NED (x along tank,      float32, time 1 ms
                              y = δ, vx = speed)
SonarRange                    DISTANCE_SENSOR (id 0 port, 1 stbd;    1 cm (the log has mm)
                              signal_quality 100 used / 1 rejected)
TrackStatus                   NAV_CONTROLLER_OUTPUT                  headings 1°; errors f32
ServoOutputs                  SERVO_OUTPUT_RAW                       1 µs
StatusText                    STATUSTEXT (chunked beyond 50 chars)   ASCII (symbols spelt)
NamedValue                    NAMED_VALUE_FLOAT                      float32
RadioStatus                   RADIO_STATUS                           exact
TimeSync                      TIMESYNC                               exact
Arm / Disarm / Abort          COMMAND_LONG COMPONENT_ARM_DISARM      exact
                              (abort: param2 = 21196, force)
StartRun                      COMMAND_LONG MISSION_START             exact
SetSpeed                      COMMAND_LONG DO_CHANGE_SPEED           float32
SetTrackOffset                COMMAND_LONG USER_1 (TANKPILOT_TRACK)  float32
                              or SET_POSITION_TARGET_LOCAL_NED (y)
CommandAck                    COMMAND_ACK (result_param2 = detail)   exact
Param*                        PARAM_SET / _VALUE / _REQUEST_*        float32
Log*                          LOG_REQUEST_LIST / LOG_ENTRY /         exact
                              LOG_REQUEST_DATA / LOG_DATA / _END
============================  =====================================  =======================
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from shared.protocol.mapping import commands, logs, parameters, streams, text
from shared.protocol.mapping.codec import Codec, Target
from shared.protocol.mapping.commands import (
    CMD_SET_TRACK_OFFSET,
    COMMAND_BY_ID,
    COMMAND_IDS,
    FORCE_DISARM_MAGIC,
    set_track_target_message,
)
from shared.protocol.mapping.logs import LOG_DATA_CHUNK, log_data_chunks
from shared.protocol.mapping.streams import NAMED_VALUE_NAME, NAMED_VALUES
from shared.protocol.mapping.text import (
    ASCII_SPELLING,
    STATUSTEXT_CHUNK,
    StatusTextAssembler,
    ascii_text,
    statustext_messages,
)
from shared.protocol.mavlink import MAVLinkMessage
from shared.telemetry import (
    Abort,
    Arm,
    Command,
    Disarm,
    SetSpeed,
    SetTrackOffset,
    StartRun,
    StatusText,
)

__all__ = [
    "ASCII_SPELLING",
    "CMD_SET_TRACK_OFFSET",
    "CODECS",
    "COMMAND_BY_ID",
    "COMMAND_IDS",
    "FORCE_DISARM_MAGIC",
    "LOG_DATA_CHUNK",
    "NAMED_VALUES",
    "NAMED_VALUE_NAME",
    "STATUSTEXT_CHUNK",
    "Codec",
    "StatusTextAssembler",
    "Target",
    "ascii_text",
    "decode",
    "encode",
    "encode_command",
    "log_data_chunks",
    "set_track_target_message",
    "statustext_messages",
]

CODECS: tuple[Codec[Any], ...] = (
    *streams.CODECS,
    *text.CODECS,
    *commands.CODECS,
    *parameters.CODECS,
    *logs.CODECS,
)
"""Every value ⇄ message pair the system uses; a message may be decoded by several codecs
(each returns None for a message that is not its own), a value encoded by one."""

_Encoder = Callable[[Any, Target | None], MAVLinkMessage]
_ENCODERS: dict[type, _Encoder] = {}
_DECODERS: dict[str, tuple[Codec[Any], ...]] = {}
for _codec in CODECS:
    if _codec.encode is not None:
        _ENCODERS.setdefault(_codec.value_type, _codec.encode)
    _DECODERS[_codec.message] = (*_DECODERS.get(_codec.message, ()), _codec)


def _encoder(value: object) -> _Encoder:
    for cls in type(value).__mro__:
        if cls in _ENCODERS:
            return _ENCODERS[cls]
    raise TypeError(f"{type(value).__name__} has no MAVLink mapping")


def encode(value: object, target: Target | None = None, text_id: int = 1) -> list[MAVLinkMessage]:
    """The MAVLink message(s) for a domain value.

    Args:
        value: any value of :mod:`shared.telemetry`.
        target: the addressee, for commands and requests (ignored for broadcasts).
        text_id: for a StatusText longer than one chunk, the id its chunks share (a sender
            should use a new one, 1–65535, for each long text).

    Raises:
        TypeError: the value has no MAVLink mapping.
        ValueError: a request needs a ``target`` and none was given.
    """
    if isinstance(value, StatusText):
        return statustext_messages(value, text_id)
    return [_encoder(value)(value, target)]


def encode_command(cmd: Command, target: Target) -> MAVLinkMessage:
    """A shore command as a COMMAND_LONG to ``target``."""
    if not isinstance(cmd, Arm | Disarm | Abort | StartRun | SetSpeed | SetTrackOffset):
        raise TypeError(f"not a command: {cmd!r}")
    return _encoder(cmd)(cmd, target)


def decode(msg: MAVLinkMessage) -> object | None:
    """The domain value a MAVLink message carries, or ``None`` if the system does not use it.

    COMMAND_ACK decodes to a :class:`CommandAck` whose ``command`` is the command class for the
    command id (Arm stands for every COMPONENT_ARM_DISARM: arm, disarm and abort share an id).
    A STATUSTEXT decodes chunk by chunk; join chunks with :class:`StatusTextAssembler`.
    """
    for codec in _DECODERS.get(msg.get_type(), ()):
        value: object | None = codec.decode(msg)
        if value is not None:
            return value
    return None
