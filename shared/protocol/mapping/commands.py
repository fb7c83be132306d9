"""Shore commands as COMMAND_LONG (and a third-party track setpoint), and COMMAND_ACK."""

from __future__ import annotations

import math
import struct
from typing import Any

from shared.protocol.mapping.codec import Codec, Target, boot_ms, need_target
from shared.protocol.mavlink import MAVLinkMessage, mavlink2
from shared.telemetry import (
    Abort,
    Arm,
    Command,
    CommandAck,
    CommandResult,
    Disarm,
    SetSpeed,
    SetTrackOffset,
    StartRun,
)

m = mavlink2

#: COMMAND_LONG id of the track-offset command (a MAVLink user command, param1 = offset m).
CMD_SET_TRACK_OFFSET = m.MAV_CMD_USER_1
#: param2 of COMPONENT_ARM_DISARM that forces a disarm now (the ArduPilot/PX4 convention).
FORCE_DISARM_MAGIC = 21196.0


#: MAV_CMD_DO_CHANGE_SPEED param1 (SPEED_TYPE) the boat takes: ground speed.
SPEED_TYPE_GROUND = 1.0


def wire_float(x: float) -> float:
    """The shortest decimal with the same float32 as ``x``: a setpoint as it was typed.

    COMMAND_LONG carries float32, so a shore's 1.2 arrives as 1.2000000476837158 and would
    fail a check ``speed <= 1.2``; this gives back 1.2, so a setpoint is compared with its
    limit at the wire's precision (a value the limit rounds to is the limit).
    """
    if not math.isfinite(x):
        return x
    f32 = struct.unpack("<f", struct.pack("<f", x))[0]
    for digits in range(6, 10):
        candidate = float(f"{f32:.{digits}g}")
        if struct.pack("<f", candidate) == struct.pack("<f", f32):
            return candidate
    return float(f32)


def _command_long(target: Target, command: int, *params: float) -> MAVLinkMessage:
    p = [*params, *([0.0] * (7 - len(params)))]
    return m.MAVLink_command_long_message(target.system, target.component, command, 0, *p)


def _arm_out(v: Arm, to: Target | None) -> MAVLinkMessage:
    return _command_long(need_target(to, v), m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)


def _arm_in(msg: MAVLinkMessage) -> Arm | None:
    ok = msg.command == m.MAV_CMD_COMPONENT_ARM_DISARM and msg.param1 == 1.0
    return Arm() if ok else None


def _disarm_out(v: Disarm, to: Target | None) -> MAVLinkMessage:
    return _command_long(need_target(to, v), m.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)


def _disarm_in(msg: MAVLinkMessage) -> Disarm | None:
    ok = msg.command == m.MAV_CMD_COMPONENT_ARM_DISARM and msg.param1 == 0.0
    return Disarm() if ok and msg.param2 != FORCE_DISARM_MAGIC else None


def _abort_out(v: Abort, to: Target | None) -> MAVLinkMessage:
    return _command_long(
        need_target(to, v), m.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, FORCE_DISARM_MAGIC
    )


def _abort_in(msg: MAVLinkMessage) -> Abort | None:
    ok = msg.command == m.MAV_CMD_COMPONENT_ARM_DISARM and msg.param1 == 0.0
    return Abort() if ok and msg.param2 == FORCE_DISARM_MAGIC else None


def _start_run_out(v: StartRun, to: Target | None) -> MAVLinkMessage:
    return _command_long(need_target(to, v), m.MAV_CMD_MISSION_START, 0.0, 0.0)


def _start_run_in(msg: MAVLinkMessage) -> StartRun | None:
    return StartRun() if msg.command == m.MAV_CMD_MISSION_START else None


def _set_speed_out(v: SetSpeed, to: Target | None) -> MAVLinkMessage:
    # param1 = 1: ground speed; param3 = -1: throttle unchanged (MAV_CMD_DO_CHANGE_SPEED)
    return _command_long(need_target(to, v), m.MAV_CMD_DO_CHANGE_SPEED, 1.0, v.speed_mps, -1.0)


def _set_speed_in(msg: MAVLinkMessage) -> SetSpeed | None:
    if msg.command != m.MAV_CMD_DO_CHANGE_SPEED or msg.param1 != SPEED_TYPE_GROUND:
        return None  # airspeed (0), climb and descent speeds are no setpoint of this boat
    return SetSpeed(wire_float(float(msg.param2)))


def _set_track_offset_out(v: SetTrackOffset, to: Target | None) -> MAVLinkMessage:
    return _command_long(need_target(to, v), CMD_SET_TRACK_OFFSET, v.offset_m)


def _set_track_offset_in(msg: MAVLinkMessage) -> SetTrackOffset | None:
    if msg.command != CMD_SET_TRACK_OFFSET:
        return None
    return SetTrackOffset(wire_float(float(msg.param1)))


# SET_POSITION_TARGET_LOCAL_NED type_mask with only y (position) used
_TYPE_MASK_Y_ONLY = (
    m.POSITION_TARGET_TYPEMASK_X_IGNORE
    | m.POSITION_TARGET_TYPEMASK_Z_IGNORE
    | m.POSITION_TARGET_TYPEMASK_VX_IGNORE
    | m.POSITION_TARGET_TYPEMASK_VY_IGNORE
    | m.POSITION_TARGET_TYPEMASK_VZ_IGNORE
    | m.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | m.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | m.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    | m.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    | m.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)


def set_track_target_message(
    offset_m: float, target: Target, time_boot_s: float = 0.0
) -> MAVLinkMessage:
    """SET_POSITION_TARGET_LOCAL_NED asking for a track offset, as third-party ground stations
    send it; the boat accepts it like the TANKPILOT_TRACK command."""
    return m.MAVLink_set_position_target_local_ned_message(
        boot_ms(time_boot_s),
        target.system,
        target.component,
        m.MAV_FRAME_LOCAL_NED,
        _TYPE_MASK_Y_ONLY,
        0.0,
        offset_m,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    )


def _track_target_in(msg: MAVLinkMessage) -> SetTrackOffset | None:
    """A SET_POSITION_TARGET_LOCAL_NED using y (the local NED frame): the track offset."""
    if msg.coordinate_frame != m.MAV_FRAME_LOCAL_NED:
        return None
    if msg.type_mask & m.POSITION_TARGET_TYPEMASK_Y_IGNORE:
        return None
    return SetTrackOffset(wire_float(float(msg.y)))


#: The COMMAND_LONG id of each command (arm, disarm and abort share one).
COMMAND_IDS: dict[type[Command], int] = {
    Arm: int(m.MAV_CMD_COMPONENT_ARM_DISARM),
    Disarm: int(m.MAV_CMD_COMPONENT_ARM_DISARM),
    Abort: int(m.MAV_CMD_COMPONENT_ARM_DISARM),
    StartRun: int(m.MAV_CMD_MISSION_START),
    SetSpeed: int(m.MAV_CMD_DO_CHANGE_SPEED),
    SetTrackOffset: int(CMD_SET_TRACK_OFFSET),
}
#: The command class a COMMAND_ACK's id stands for (Arm for every COMPONENT_ARM_DISARM).
COMMAND_BY_ID: dict[int, type[Command]] = {
    int(m.MAV_CMD_COMPONENT_ARM_DISARM): Arm,
    int(m.MAV_CMD_MISSION_START): StartRun,
    int(m.MAV_CMD_DO_CHANGE_SPEED): SetSpeed,
    int(CMD_SET_TRACK_OFFSET): SetTrackOffset,
}


def _command_ack_out(v: CommandAck, to: Target | None) -> MAVLinkMessage:
    command_id = COMMAND_IDS.get(v.command)
    if command_id is None:
        raise TypeError(f"not a command: {v.command!r}")
    t = to or Target(0, 0)
    return m.MAVLink_command_ack_message(
        command_id, int(v.result), 0, int(v.detail), t.system, t.component
    )


def _command_ack_in(msg: MAVLinkMessage) -> CommandAck | None:
    cmd_cls = COMMAND_BY_ID.get(msg.command)
    if cmd_cls is None:
        return None
    try:
        result = CommandResult(msg.result)
    except ValueError:
        result = CommandResult.FAILED
    return CommandAck(cmd_cls, result, int(msg.result_param2))


CODECS: tuple[Codec[Any], ...] = (
    Codec(Arm, "COMMAND_LONG", _arm_out, _arm_in),
    Codec(Disarm, "COMMAND_LONG", _disarm_out, _disarm_in),
    Codec(Abort, "COMMAND_LONG", _abort_out, _abort_in),
    Codec(StartRun, "COMMAND_LONG", _start_run_out, _start_run_in),
    Codec(SetSpeed, "COMMAND_LONG", _set_speed_out, _set_speed_in),
    Codec(SetTrackOffset, "COMMAND_LONG", _set_track_offset_out, _set_track_offset_in),
    Codec(SetTrackOffset, "SET_POSITION_TARGET_LOCAL_NED", None, _track_target_in),
    Codec(CommandAck, "COMMAND_ACK", _command_ack_out, _command_ack_in),
)
