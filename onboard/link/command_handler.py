"""What the boat does with a command frame: decode it, refuse what it cannot use, answer a
retry without acting twice, run it, acknowledge it.

COMMAND_LONG is decoded by :func:`shared.protocol.mapping.decode`, handed to
``AgentHooks.on_command`` and answered with its COMMAND_ACK in the same step. Retries of an
accepted command are answered again without acting twice (:mod:`onboard.link.commands`); an
abort always acts. Unknown commands get MAV_RESULT_UNSUPPORTED; known ones with unusable
parameters (ARM_DISARM with param1 = 0.5, DO_CHANGE_SPEED of an airspeed) MAV_RESULT_DENIED
and the reason in a status text. COMMAND_INT is not used: UNSUPPORTED.
SET_POSITION_TARGET_LOCAL_NED carries the track offset (y) and has no ACK: a refusal is a
status text. The endpoint has checked that each frame is addressed to this system.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Callable

from onboard.link.commands import DuplicateGuard, command_key
from onboard.link.hooks import AgentHooks
from shared.protocol.mapping import COMMAND_BY_ID, Target, decode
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
    Severity,
    StartRun,
)

_log = logging.getLogger(__name__)


def _unsupported_ack(command_id: int, target: Target) -> MAVLinkMessage:
    """COMMAND_ACK UNSUPPORTED for a command id the mapping has no domain value for (the
    mapping's CommandAck can only name known commands)."""
    return mavlink2.MAVLink_command_ack_message(
        command_id, mavlink2.MAV_RESULT_UNSUPPORTED, 0, 0, target.system, target.component
    )


def _invalid_text(msg: MAVLinkMessage) -> str:
    """Why a known command id with these parameters is no command of this boat."""
    if int(msg.command) == mavlink2.MAV_CMD_DO_CHANGE_SPEED:
        kinds = {0: "airspeed", 2: "climb speed", 3: "descent speed"}
        kind = kinds.get(int(msg.param1), f"speed type {msg.param1:g}")
        return (
            f"DO_CHANGE_SPEED refused: {kind} (param1 = {msg.param1:g}); this boat takes "
            "only a ground speed, param1 = 1 (SPEED_TYPE_GROUNDSPEED)"
        )
    return (
        f"command {int(msg.command)} refused: parameters {msg.param1:g}, {msg.param2:g} "
        "are not a command this boat knows (see docs/LINK.md)"
    )


def _as_command(value: object) -> Command | None:
    if isinstance(value, Arm | StartRun | Disarm | Abort | SetSpeed | SetTrackOffset):
        return value
    return None


def _non_finite(cmd: Command) -> str | None:
    if isinstance(cmd, SetSpeed) and not math.isfinite(cmd.speed_mps):
        return f"speed setpoint {cmd.speed_mps} m/s is not a finite number"
    if isinstance(cmd, SetTrackOffset) and not math.isfinite(cmd.offset_m):
        return f"track offset {cmd.offset_m} m is not a finite number"
    return None


class CommandHandler:
    """Commands from the ground station, one frame at a time (see the module docstring).

    The endpoint gives it its ways out; every answer goes to the station whose frame is
    being handled.

    Args:
        hooks: the agent's hooks; ``on_command`` acts on each new command.
        dups: the retry memory (the endpoint tells it the run state).
        send: answer with a domain value (a CommandAck) for a target.
        send_frame: answer with a raw MAVLink frame (the ACK of an id the mapping lacks).
        say: queue a status text.
        warn: queue a rate-limited warning under a key, at a time (s); True if queued.
        refuse: report a refused request under a kind, at a time (s): told or summarised,
            and on record either way.
    """

    def __init__(
        self,
        hooks: AgentHooks,
        dups: DuplicateGuard,
        *,
        send: Callable[[CommandAck, Target], None],
        send_frame: Callable[[MAVLinkMessage], None],
        say: Callable[[Severity, str], None],
        warn: Callable[[str, str, float], bool],
        refuse: Callable[[str, str, float], None],
    ) -> None:
        self._hooks = hooks
        self._dups = dups
        self._send = send
        self._send_frame = send_frame
        self._say = say
        self._warn = warn
        self._refuse = refuse
        self.counts: Counter[str] = Counter()
        """Commands by outcome: accepted, refused, retry, invalid, unsupported,
        handler_error."""

    def on_command_long(self, msg: MAVLinkMessage, now_s: float) -> None:
        """A COMMAND_LONG addressed to this boat."""
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        to = Target(*sender)
        cmd_id = int(msg.command)
        cmd = _as_command(decode(msg))
        if cmd is None:
            cls = COMMAND_BY_ID.get(cmd_id)
            if cls is None:
                self.counts["unsupported"] += 1
                self._send_frame(_unsupported_ack(cmd_id, to))
            else:
                self.counts["invalid"] += 1
                self._send(CommandAck(cls, CommandResult.DENIED, 0), to)
                self._refuse("command_invalid", _invalid_text(msg), now_s)
            return
        problem = _non_finite(cmd)
        if problem is not None:
            self.counts["invalid"] += 1
            self._send(CommandAck(type(cmd), CommandResult.DENIED, 0), to)
            self._refuse("command_invalid", f"command refused: {problem}", now_s)
            return
        key = command_key(msg)
        if not isinstance(cmd, Abort):
            again = self._dups.retry_ack(sender, key, now_s)
            if again is not None:
                self.counts["retry"] += 1
                self._send(again, to)
                return
        ack = self._run(cmd)
        self._dups.record(sender, key, ack, now_s)
        self._send(ack, to)

    def on_command_int(self, msg: MAVLinkMessage, now_s: float) -> None:
        """A COMMAND_INT addressed to this boat: none is supported."""
        self.counts["unsupported"] += 1
        self._send_frame(
            _unsupported_ack(int(msg.command), Target(msg.get_srcSystem(), msg.get_srcComponent()))
        )

    def on_position_target(self, msg: MAVLinkMessage, now_s: float) -> None:
        """A SET_POSITION_TARGET_LOCAL_NED addressed to this boat: the track offset."""
        cmd = decode(msg)
        if not isinstance(cmd, SetTrackOffset):
            self.counts["invalid"] += 1
            self._warn(
                "position target",
                "SET_POSITION_TARGET_LOCAL_NED ignored: the boat takes frame LOCAL_NED with y "
                "(the track offset, m) used",
                now_s,
            )
            return
        problem = _non_finite(cmd)
        if problem is not None:
            self.counts["invalid"] += 1
            self._refuse("command_invalid", f"track target refused: {problem}", now_s)
            return
        ack = self._run(cmd)
        if ack.result is not CommandResult.ACCEPTED:
            self._say(
                Severity.WARNING,
                f"track offset {cmd.offset_m:g} m refused ({ack.result.name})",
            )

    def _run(self, cmd: Command) -> CommandAck:
        try:
            answer = self._hooks.on_command(cmd)
        except Exception as exc:  # the loop, and its failsafes, must outlive a bad handler
            _log.exception("command handler failed on %r", cmd)
            self.counts["handler_error"] += 1
            self._say(Severity.ERROR, f"{type(cmd).__name__} failed inside the boat: {exc}")
            return CommandAck(type(cmd), CommandResult.FAILED)
        # the ACK names the command that came in, whatever the handler put in it
        ack = CommandAck(type(cmd), answer.result, answer.detail)
        self.counts["accepted" if ack.result is CommandResult.ACCEPTED else "refused"] += 1
        return ack


__all__ = ["CommandHandler"]
