"""Commands and their answers: what a COMMAND_ACK and the boat's status texts say, in words.

A COMMAND_ACK carries a result and, for Arm, the :class:`~shared.telemetry.PrearmFailure`
flags; the words come as status texts the boat sends right after the ACK (docs/LINK.md):

- a refused arm sends one ``"PreArm: <check>: <value and limit>"`` per failed check;
- any other refusal one ``"<Command> refused: <reason>"`` (``Arm refused: stopping: arm
  again once disarmed``), a handler that failed ``"<Command> failed inside the boat: ..."``,
  and parameters that are no command ``"command ... refused: ..."``.

:func:`reason_texts` picks those texts out of what arrived, :func:`reason_complete` says when
every text the ACK announces has come, and :func:`reason` puts the answer in words — from
the flags when no text arrived (the texts are lossy on the radio; the ACK is retried).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from shared.protocol.mapping import COMMAND_IDS
from shared.telemetry import Arm, Command, CommandAck, CommandResult, PrearmFailure

#: Each pre-arm flag in words, for when the boat's own texts were lost.
PREARM_WORDS: dict[PrearmFailure, str] = {
    PrearmFailure.IMU_STALE: "IMU stale",
    PrearmFailure.SONAR_PORT_STALE: "port sonar stale",
    PrearmFailure.SONAR_STARBOARD_STALE: "starboard sonar stale",
    PrearmFailure.LRF_STALE: "LRF stale",
    PrearmFailure.LRF_OUT_OF_RANGE: "LRF distance out of range",
    PrearmFailure.LINK_DOWN: "the boat does not hear the shore's heartbeat",
    PrearmFailure.PROFILE_INVALID: "the model profile does not fit the tank",
    PrearmFailure.OUTSIDE_START_ZONE: "outside the start zone",
    PrearmFailure.ESTIMATOR_INVALID: "estimator not valid",
    PrearmFailure.LOGGER_FAILED: "run logger not ready",
    PrearmFailure.OUTPUTS_FAILED: "servo controller not answering",
    PrearmFailure.WRONG_STATE: "not in a state that can arm",
}

_RESULT_WORDS: dict[CommandResult, str] = {
    CommandResult.ACCEPTED: "accepted",
    CommandResult.TEMPORARILY_REJECTED: "temporarily rejected",
    CommandResult.DENIED: "denied",
    CommandResult.UNSUPPORTED: "not supported by the boat",
    CommandResult.FAILED: "failed",
    CommandResult.IN_PROGRESS: "in progress",
}


def command_id(cmd: Command) -> int:
    """The MAVLink command id a command travels as (Arm, Disarm and Abort share one)."""
    return COMMAND_IDS[type(cmd)]


def prearm_words(flags: PrearmFailure) -> list[str]:
    """The flags in words, in flag order."""
    return [words for flag, words in PREARM_WORDS.items() if flag in flags]


def _about(cmd: Command, text: str) -> bool:
    name = type(cmd).__name__
    return (
        text.startswith((f"{name} refused", f"{name} failed"))
        or (text.startswith("command ") and " refused" in text)
        or (isinstance(cmd, Arm) and text.startswith("PreArm:"))
    )


def reason_texts(cmd: Command, texts: Sequence[str]) -> list[str]:
    """The status texts among ``texts`` that explain a refusal of ``cmd``."""
    return [t for t in texts if _about(cmd, t)]


def reason_complete(cmd: Command, ack: CommandAck, texts: Sequence[str]) -> bool:
    """Every text the refusal announces has arrived: for an arm, one ``PreArm:`` text per
    flag (or its one ``Arm refused`` text); for anything else, one text."""
    mine = reason_texts(cmd, texts)
    if not mine:
        return False
    if not isinstance(cmd, Arm):
        return True
    if any(not t.startswith("PreArm:") for t in mine):
        return True
    return len(mine) >= bin(ack.detail & 0xFFFFFFFF).count("1")


def reason(cmd: Command, ack: CommandAck, texts: Sequence[str]) -> str:
    """Why ``cmd`` was refused, in words: the boat's texts, else the flags, else the result.
    Empty when the ACK accepted it."""
    if ack.result is CommandResult.ACCEPTED:
        return ""
    mine = reason_texts(cmd, texts)
    if mine:
        prefix = f"{type(cmd).__name__} refused: "
        return "; ".join(t.removeprefix("PreArm: ").removeprefix(prefix) for t in mine)
    flags = PrearmFailure(ack.detail) if isinstance(cmd, Arm) else PrearmFailure(0)
    words = prearm_words(flags)
    if words:
        return "; ".join(words)
    return f"{type(cmd).__name__} {_RESULT_WORDS.get(ack.result, ack.result.name.lower())}"


@dataclass(frozen=True, slots=True)
class CommandReply(CommandAck):
    """The boat's COMMAND_ACK to one command, and what came with it.

    A :class:`~shared.telemetry.CommandAck` (``command``, ``result``, ``detail``: for Arm the
    :class:`~shared.telemetry.PrearmFailure` flags), whose ``command`` is the class of the
    command *sent* (a bare ACK only names the MAVLink id, which arm, disarm and abort share),
    with:

    Attributes:
        reason: why it was refused, in the boat's words (``""`` when accepted).
        texts: the boat's status texts that explain it.
        tries: how many times the command was sent.
        round_trip_s: from the first send to the ACK (s).
    """

    reason: str = ""
    texts: tuple[str, ...] = ()
    tries: int = 0
    round_trip_s: float = 0.0

    @property
    def accepted(self) -> bool:
        return self.result is CommandResult.ACCEPTED

    @property
    def prearm(self) -> PrearmFailure:
        """The pre-arm checks that failed (an arm's ACK detail; empty otherwise)."""
        if self.command is not Arm:
            return PrearmFailure(0)
        return PrearmFailure(self.detail)


__all__ = [
    "PREARM_WORDS",
    "CommandReply",
    "command_id",
    "prearm_words",
    "reason",
    "reason_complete",
    "reason_texts",
]
