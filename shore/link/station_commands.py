"""The ground station's commands: a COMMAND_LONG resent until its COMMAND_ACK, and the
answer in words (:mod:`shore.link.commands`)."""

from __future__ import annotations

import math
import time

from shared.protocol.mapping import encode_command
from shared.telemetry import Command, CommandResult, StatusText
from shore.link.commands import CommandReply, command_id, reason, reason_complete, reason_texts
from shore.link.errors import CommandSuperseded, CommandTimeout, LinkDown
from shore.link.station_core import PendingCommand, StationCore


class CommandRequests(StationCore):
    """Commands to the boat (:meth:`command`)."""

    # -- commands -------------------------------------------------------------------------------

    def command(self, cmd: Command, timeout_s: float | None = None) -> CommandReply:
        """Send a command and wait for the boat's COMMAND_ACK.

        The same COMMAND_LONG is resent every ``command_retry_s`` for
        ``command_retry_window_s`` (the boat answers a resend of a command it already took
        with the same ACK, without acting twice), then the call waits out the timeout.

        Args:
            cmd: the command.
            timeout_s: how long to wait in all (s; ``config.command_timeout_s`` when None).

        Returns:
            the boat's answer, accepted or refused, with its reason in words.

        Raises:
            LinkDown: the link is down now: nothing is sent, nothing queued.
            CommandTimeout: no ACK in time (the command may or may not have acted).
            CommandSuperseded: a newer command with the same MAVLink id was sent meanwhile.
            ValueError: a timeout that is not a positive number.
        """
        cfg = self.config
        timeout = cfg.command_timeout_s if timeout_s is None else float(timeout_s)
        if not (math.isfinite(timeout) and timeout > 0.0):
            raise ValueError(f"timeout_s = {timeout_s} (allowed: a time > 0 s)")
        self._require_link()
        cid = command_id(cmd)
        slot = PendingCommand(cmd)
        with self._cond:
            older = self._commands.get(cid)
            if older is not None:
                older.superseded_by = cmd
            self._commands[cid] = slot
            self._cond.notify_all()
        msg = encode_command(cmd, self._target)
        t0 = time.monotonic()
        tries = 0
        next_send = t0
        with self._tap({"STATUSTEXT"}) as texts_tap:
            try:
                while True:
                    now = time.monotonic()
                    with self._cond:
                        if slot.ack is not None or slot.superseded_by is not None:
                            break
                        if self._closed:
                            raise LinkDown("the ground station was closed")
                    if now - t0 >= timeout:
                        raise CommandTimeout(cmd, tries, now - t0)
                    resend = now - t0 <= cfg.command_retry_window_s
                    if resend and now >= next_send:
                        msg.confirmation = min(tries, 255)
                        self._send_msg(msg)
                        tries += 1
                        next_send = now + cfg.command_retry_s
                    wake = t0 + timeout
                    if next_send - t0 <= cfg.command_retry_window_s:
                        wake = min(wake, next_send)
                    with self._cond:
                        self._cond.wait_for(
                            lambda: (
                                slot.ack is not None
                                or slot.superseded_by is not None
                                or self._closed
                            ),
                            timeout=max(0.0, wake - time.monotonic()),
                        )
            finally:
                with self._cond:
                    if self._commands.get(cid) is slot:
                        del self._commands[cid]
            if slot.superseded_by is not None and slot.ack is None:
                raise CommandSuperseded(cmd, slot.superseded_by)
            ack = slot.ack
            assert ack is not None
            rtt = slot.ack_t - t0
            texts: list[str] = []
            if ack.result is not CommandResult.ACCEPTED:
                deadline = time.monotonic() + cfg.reason_wait_s
                while not reason_complete(cmd, ack, texts):
                    item = self._next(texts_tap, deadline)
                    if item is None:
                        break
                    if isinstance(item, StatusText):
                        texts.append(item.text)
        return CommandReply(
            type(cmd),
            ack.result,
            ack.detail,
            reason=reason(cmd, ack, texts),
            texts=tuple(reason_texts(cmd, texts)),
            tries=tries,
            round_trip_s=rtt,
        )


__all__ = ["CommandRequests"]
