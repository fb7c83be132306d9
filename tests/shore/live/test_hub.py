"""The live hub: newest value per key, a slow client coalesced to the newest values and never
holding the others up, publishers on other threads."""

from __future__ import annotations

import asyncio
import json
import threading

from shared import telemetry as tm
from shared.sonar_geometry import Side
from shore.live.hub import LiveHub
from shore.live.keys import TEXTS_KEPT, TextLog, as_json, key_of
from tests.own_loop import run_in_own_loop


def test_snapshot_keeps_the_newest_per_key() -> None:
    hub = LiveHub()
    hub.publish("a", 1)
    hub.publish("b", {"x": 2})
    hub.publish("a", 3)
    assert hub.snapshot() == {"a": 3, "b": {"x": 2}}


def test_a_slow_client_gets_the_newest_values_and_never_holds_the_fast_one() -> None:
    async def scenario() -> tuple[list[int], list[dict[str, int]], int]:
        hub = LiveHub()
        hub.bind(asyncio.get_running_loop())
        fast_seen: list[int] = []
        slow_msgs: list[dict[str, int]] = []
        slow_may_read = asyncio.Event()
        fast_done = asyncio.Event()
        n = 200

        async def fast() -> None:
            async for text in hub.messages():
                values = json.loads(text)["values"]
                if "counter" in values:
                    fast_seen.append(values["counter"])
                if fast_seen and fast_seen[-1] == n - 1:
                    fast_done.set()
                    return

        async def slow() -> None:
            async for text in hub.messages():
                await slow_may_read.wait()  # stuck (a frozen tab) until the fast one is done
                slow_msgs.append(json.loads(text)["values"])
                if slow_msgs[-1].get("counter") == n - 1:
                    return

        tasks = [asyncio.create_task(fast()), asyncio.create_task(slow())]
        await asyncio.sleep(0)
        for i in range(n):
            hub.publish("counter", i)
            hub.publish("other", -i)
            while not fast_seen or fast_seen[-1] != i:  # the fast one takes each value
                await asyncio.sleep(0)
        await asyncio.wait_for(fast_done.wait(), timeout=30)
        slow_may_read.set()
        await asyncio.wait_for(asyncio.gather(*tasks), timeout=30)
        return fast_seen, slow_msgs, hub.clients

    fast_seen, slow_msgs, clients = run_in_own_loop(scenario())
    assert fast_seen == list(range(200))  # every value, in order: nothing held it up
    # the slow client: the message it was stuck on, then one with the newest of each key
    assert len(slow_msgs) <= 3
    assert slow_msgs[-1] == {"counter": 199, "other": -199}
    assert clients == 0  # both left; the hub forgot them


def test_publishing_from_threads_wakes_the_clients() -> None:
    async def scenario() -> dict[str, int]:
        hub = LiveHub()
        hub.bind(asyncio.get_running_loop())
        got: dict[str, int] = {}

        async def client() -> None:
            async for text in hub.messages():
                got.update(json.loads(text)["values"])
                if all(got.get(f"t{k}") == 999 for k in range(4)):
                    return

        task = asyncio.create_task(client())
        await asyncio.sleep(0)

        def feed(k: int) -> None:
            for i in range(1000):
                hub.publish(f"t{k}", i)

        threads = [threading.Thread(target=feed, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()

        def join_all() -> None:
            for t in threads:
                t.join()

        await asyncio.to_thread(join_all)
        await asyncio.wait_for(task, timeout=30)
        return got

    assert run_in_own_loop(scenario()) == {"t0": 999, "t1": 999, "t2": 999, "t3": 999}


def test_a_new_client_first_gets_every_key() -> None:
    async def first_message() -> dict[str, object]:
        hub = LiveHub()
        hub.bind(asyncio.get_running_loop())
        hub.publish("a", 1)
        hub.publish("b", 2)
        async for text in hub.messages():
            return json.loads(text)  # type: ignore[no-any-return]
        raise AssertionError

    msg = run_in_own_loop(first_message())
    assert msg["values"] == {"a": 1, "b": 2} and msg["seq"] == 2


class _R:
    def __init__(self, value: object) -> None:
        self.value, self.recv_utc_s, self.utc_s, self.boat_t_s = value, 10.0, 9.5, 3.25


def test_keys_and_json_of_telemetry() -> None:
    assert key_of(tm.SonarRange(1.0, Side.PORT, 1.5, 0.3, 5.0)) == "sonar.port"
    assert key_of(tm.NamedValue(1.0, "nis_port", 0.3)) == "named.nis_port"
    assert key_of(tm.Attitude(1.0, 0, 0, 0, 0, 0, 0)) == "attitude"
    assert key_of(tm.ParamValue("X", 1.0, False, 0, 1)) is None
    health = tm.Health(tm.Subsystem.GYRO, tm.Subsystem.GYRO, 0.2)  # battery NaN
    data = as_json(_R(health))
    assert data["battery_v"] is None and data["present"] == 1
    assert (data["recv_utc_s"], data["utc_s"], data["boat_t_s"]) == (10.0, 9.5, 3.25)
    json.dumps(data, allow_nan=False)
    texts = TextLog()
    for i in range(TEXTS_KEPT + 5):
        kept = texts.add(_R(tm.StatusText(tm.Severity.INFO, f"t{i}")))
    assert [t["text"] for t in kept] == [f"t{i}" for i in range(5, TEXTS_KEPT + 5)]
