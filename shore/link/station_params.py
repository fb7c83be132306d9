"""The ground station's parameter transfers: reading every parameter, and a push read back
(:mod:`shore.link.params` says what each entry came to)."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

from shared.protocol.params import PARAMS, PARAMS_BY_NAME
from shared.telemetry import ParamRequestList, ParamRequestRead, ParamValue, StatusText
from shore.link.errors import ParamTimeout
from shore.link.params import (
    PushReport,
    entry_for,
    param_set,
    refusal_reason,
    same_on_the_wire,
    unknown_names,
)
from shore.link.station_core import StationCore

#: Parameter requests in flight at once (assumption: 16 PARAM_SET or PARAM_REQUEST_READ of
#: ≈ 40 bytes, ≈ 0.6 kB, fit any radio buffer and the boat's 4 reads per step).
PARAM_WINDOW = 16


class ParamRequests(StationCore):
    """Parameters of the boat (:meth:`read_params`, :meth:`push_params`)."""

    # -- parameters -----------------------------------------------------------------------------

    def read_params(self, timeout_s: float = 10.0) -> dict[str, float]:
        """Every parameter of the boat's profile (names → wire values, in index order).

        PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for whatever the listing lost.

        Raises:
            LinkDown: the link is down now.
            ParamTimeout: parameters still missing after ``timeout_s``.
            LinkError: another parameter transfer is in progress.
        """
        self._require_link()
        with self._exclusive(self._param_busy, "a parameter transfer"):
            return self._read_all(timeout_s)

    def _read_all(self, timeout_s: float) -> dict[str, float]:
        retry = self.config.request_retry_s
        t0 = time.monotonic()
        deadline = t0 + timeout_s
        got: dict[int, ParamValue] = {}
        count: int | None = None
        with self._tap({"PARAM_VALUE"}) as tap:
            self._send_value(ParamRequestList())
            progress = time.monotonic()
            while time.monotonic() < deadline:
                item = self._next(tap, min(deadline, progress + retry))
                if isinstance(item, ParamValue):
                    if 0 <= item.index < item.count and item.index not in got:
                        got[item.index] = item
                        count = item.count
                        progress = time.monotonic()
                    if count is not None and len(got) >= count:
                        return {got[i].name: got[i].value for i in sorted(got)}
                    continue
                if item is not None:
                    continue
                # no progress for a while: ask again
                if count is None:
                    self._send_value(ParamRequestList())
                else:
                    for i in [i for i in range(count) if i not in got][:PARAM_WINDOW]:
                        self._send_value(ParamRequestRead("", i))
                progress = time.monotonic()
        total = count if count is not None else len(PARAMS)
        missing = [
            PARAMS[i].name if i < len(PARAMS) else f"#{i}" for i in range(total) if i not in got
        ]
        raise ParamTimeout("reading the parameters", missing, time.monotonic() - t0)

    def push_params(self, values: Mapping[str, float], timeout_s: float = 30.0) -> PushReport:
        """Set parameters on the boat, read them back, and report each one.

        Every known name goes out as a PARAM_SET (16 in flight at once, each resent when its
        PARAM_VALUE does not come); then each is read back with PARAM_REQUEST_READ. An entry
        is accepted when the value read back is the one sent (float32); otherwise its reason
        is the boat's status text for the refusal. Names that are no parameter are reported
        refused without being sent.

        Raises:
            LinkDown: the link is down now.
            LinkError: another parameter transfer is in progress.
        """
        self._require_link()
        with self._exclusive(self._param_busy, "a parameter transfer"):
            deadline = time.monotonic() + timeout_s
            bad = set(unknown_names(values))
            known = {n: float(v) for n, v in values.items() if n not in bad}
            with self._tap({"STATUSTEXT"}) as texts_tap:
                echoed = self._each_param(
                    known,
                    lambda n: self._send_value(param_set(PARAMS_BY_NAME[n], known[n])),
                    deadline,
                )
                read_back = self._each_param(
                    known, lambda n: self._send_value(ParamRequestRead(n)), deadline
                )

                def unexplained() -> list[str]:
                    return [
                        n
                        for n, v in known.items()
                        if not (n in read_back and same_on_the_wire(read_back[n].value, v))
                        and not refusal_reason(n, texts)
                    ]

                # a refusal's text follows its echo: wait a moment for any still on the way
                texts: list[str] = []
                end = time.monotonic() + self.config.reason_wait_s
                while True:
                    item = self._next(texts_tap, end if unexplained() else time.monotonic())
                    if item is None:
                        break
                    if isinstance(item, StatusText):
                        texts.append(item.text)
            entries = tuple(
                entry_for(
                    n,
                    float(v),
                    echoed[n].value if n in echoed else None,
                    read_back[n].value if n in read_back else None,
                    texts,
                )
                for n, v in values.items()
            )
            return PushReport(entries)

    def _each_param(
        self, names: Mapping[str, float], send: Callable[[str], None], deadline: float
    ) -> dict[str, ParamValue]:
        """Send one request per name (at most PARAM_WINDOW waiting), resend those without a
        PARAM_VALUE of that name, until all answered or the deadline."""
        retry = self.config.request_retry_s
        todo = list(names)
        sent_at: dict[str, float] = {}
        answers: dict[str, ParamValue] = {}
        with self._tap({"PARAM_VALUE"}) as tap:
            while (todo or sent_at) and time.monotonic() < deadline:
                now = time.monotonic()
                while todo and len(sent_at) < PARAM_WINDOW:
                    n = todo.pop(0)
                    send(n)
                    sent_at[n] = now
                for n, t in list(sent_at.items()):
                    if now - t >= retry:
                        send(n)
                        sent_at[n] = now
                wake = min([deadline, *(t + retry for t in sent_at.values())])
                item = self._next(tap, wake)
                if isinstance(item, ParamValue) and item.name in sent_at:
                    answers[item.name] = item
                    del sent_at[item.name]
        return answers


__all__ = ["PARAM_WINDOW", "ParamRequests"]
