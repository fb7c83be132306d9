"""The view through the shore's own port: the static client, and a real WebSocket client
through the proxy to viser (uvicorn on a real socket)."""

from __future__ import annotations

import asyncio
import math
import socket
from typing import Any

import httpx
import msgspec
import pytest
import viser
import websockets
from fastapi import FastAPI

from shared.config import load_model, load_tank
from shared.sonar_geometry import Side
from shared.telemetry import Attitude, SonarRange, SonarVerdict, TankPosition
from shore.view.proxy import client_build_dir, mount_view, subprotocol
from shore.view.scene import TankView
from shore.view.wire import camera_report, messages, share_request
from tests.own_loop import run_in_own_loop
from tests.shore.view.conftest import Served, wait_for

STATIC_NODES = {
    "/tank/water",
    "/tank/floor",
    "/tank/wall_port",
    "/tank/wall_starboard",
    "/tank/end_lrf",
    "/tank/end_far",
    "/tank/rail_0",
    "/tank/rail_1",
    "/tank/lrf",
    "/hull/mesh",
    "/hull/sonar_port/beam",
    "/hull/sonar_starboard/beam",
    "/hull/sonar_port/hit",
    "/hull/sonar_starboard/hit",
    "/track_setpoint",
}


def test_the_client_page_is_viser_s_own_build(served: Served) -> None:
    index = (client_build_dir() / "index.html").read_bytes()
    with httpx.Client(base_url=served.http) as http:
        for path in ("/view", "/view/", "/view/index.html", "/view/?darkMode"):
            r = http.get(path, headers={"Accept-Encoding": "identity"})
            assert r.status_code == 200, path
            assert r.content == index and r.headers["content-type"].startswith("text/html")
        raw = http.get("/view/", headers={"Accept-Encoding": "gzip"}, extensions={})
        assert raw.headers["content-encoding"] == "gzip" and raw.content == index
        for bad in (
            "/view/nothing.js",
            "/view/../pyproject.toml",
            "/view/%2e%2e/x",
            "/view/src/App.tsx",
        ):
            assert http.get(bad).status_code == 404, bad
        assert http.get("/").text == "<p>dashboard</p>"  # the dashboard mount is untouched
    # no address outside the page's own origin is written into the page
    assert b"https://cdn" not in index and b"unpkg.com" not in index


async def _first_frames(
    url: str, protocols: list[str], n: int = 1
) -> tuple[str | None, list[dict[str, Any]]]:
    async with websockets.connect(url, subprotocols=protocols, max_size=None) as ws:  # type: ignore[arg-type]
        got: list[dict[str, Any]] = []
        for _ in range(n):
            got += messages(await asyncio.wait_for(ws.recv(), 20))  # type: ignore[arg-type]
        return ws.subprotocol, got


def test_a_websocket_client_gets_the_scene_through_the_proxy(served: Served) -> None:
    proto, msgs = run_in_own_loop(_first_frames(served.ws, [subprotocol()]))
    assert proto == subprotocol() == f"viser-v{viser.__version__}"
    names = {m.get("name") for m in msgs}
    assert names >= STATIC_NODES
    assert served.stats.connections == 1 and served.stats.frames_to_browser >= 1


def test_only_camera_reports_reach_viser(served: Served) -> None:
    async def go() -> None:
        async with websockets.connect(served.ws, subprotocols=[subprotocol()], max_size=None) as ws:  # type: ignore[list-item]
            await ws.recv()
            await ws.send(share_request())
            await ws.send(
                msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": "x", "updates": {}})
            )
            await ws.send(b"\xc1 not msgpack")
            await ws.send(camera_report())
            await asyncio.to_thread(
                wait_for,
                lambda: len(served.view._server.get_clients()) == 1,
                20.0,
                "viser to see the client",
            )

    run_in_own_loop(go())
    assert served.stats.frames_to_viser == 1
    assert served.stats.dropped == {"ShareUrlRequest": 1, "GuiUpdateMessage": 1, "<not msgpack>": 1}


def test_a_client_of_another_version_is_refused_by_viser(served: Served) -> None:
    async def go() -> tuple[int | None, str | None]:
        async with websockets.connect(served.ws, subprotocols=["viser-v0.0.1"]) as ws:  # type: ignore[list-item]
            with pytest.raises(websockets.ConnectionClosed):
                await asyncio.wait_for(ws.recv(), 20)
            return ws.close_code, ws.close_reason

    code, reason = run_in_own_loop(go())
    assert code == 1002 and reason is not None and "Version mismatch" in reason


def test_a_client_without_the_subprotocol_is_told_what_to_offer(served: Served) -> None:
    async def go() -> tuple[int | None, str | None]:
        async with websockets.connect(served.ws) as ws:
            with pytest.raises(websockets.ConnectionClosed):
                await asyncio.wait_for(ws.recv(), 20)
            return ws.close_code, ws.close_reason

    code, reason = run_in_own_loop(go())
    assert code == 1002 and reason == f"offer the subprotocol {subprotocol()}"


def _updates(msgs: list[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    return [m for m in msgs if m.get("name") == name]


def test_live_values_move_the_hull_and_colour_the_sonar_hits(served: Served) -> None:
    view = served.view

    async def go() -> list[dict[str, Any]]:
        async with websockets.connect(served.ws, subprotocols=[subprotocol()], max_size=None) as ws:  # type: ignore[list-item]
            await ws.recv()
            view.update(TankPosition(10.0, 12.5, 0.2, 1.0))
            view.update(Attitude(10.0, 0.1, -0.02, 0.05, 0.0, 0.0, 0.0))
            view.update(SonarRange(10.0, Side.PORT, 2.1, 0.3, 5.0, SonarVerdict.ACCEPTED))
            view.update(SonarRange(10.0, Side.STARBOARD, 1.7, 0.3, 5.0, SonarVerdict.REJECTED))
            view.flush()
            got: list[dict[str, Any]] = []
            while not any(
                m.get("name") == "/hull/sonar_starboard/hit"
                and m["type"] == "SceneNodeUpdateMessage"
                for m in got
            ):
                got += messages(await asyncio.wait_for(ws.recv(), 20))  # type: ignore[arg-type]
            return got

    msgs = run_in_own_loop(go())
    pos = [m for m in _updates(msgs, "/hull") if m["type"] == "SetPositionMessage"]
    assert pos and tuple(pos[-1]["position"]) == pytest.approx((12.5, 0.2, 0.0))
    colours = {
        m["name"]: tuple(m["updates"]["color"])
        for m in msgs
        if m["type"] == "SceneNodeUpdateMessage" and "color" in m.get("updates", {})
    }
    assert colours["/hull/sonar_port/hit"] == (40, 190, 70)  # used
    assert colours["/hull/sonar_starboard/hit"] == (225, 40, 40)  # rejected


def test_the_view_binds_localhost_and_reports_the_port_it_got() -> None:
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    taken = busy.getsockname()[1]
    try:
        with TankView(load_tank("etsin-upm"), load_model("trawler"), port=taken) as view:
            assert view.host() == "127.0.0.1"
            assert view.port() != taken and view.port() > 0  # viser moved on to a free port
            url = f"ws://127.0.0.1:{view.port()}"
            _, msgs = run_in_own_loop(_first_frames(url, [subprotocol()]))
            assert "/tank/wall_port" in {m.get("name") for m in msgs}
    finally:
        busy.close()


def test_prefixes_are_checked() -> None:
    with TankView(load_tank("etsin-upm"), load_model("trawler")) as view:
        for bad in ("view", "/view/", "//view"):
            with pytest.raises(ValueError, match="prefix"):
                mount_view(FastAPI(), view, bad)


def test_the_track_grows_in_chunks_and_a_new_run_clears_it(served: Served) -> None:
    view = served.view
    expected = 1 + math.ceil((300 - 32) / 31)  # 32-point chunks sharing their ends

    def track_nodes(msgs: list[dict[str, Any]], kind: str) -> set[str]:
        return {
            m["name"]
            for m in msgs
            if m["type"] == kind and str(m.get("name", "")).startswith("/trajectory/")
        }

    async def go() -> tuple[set[str], set[str]]:
        async with websockets.connect(served.ws, subprotocols=[subprotocol()], max_size=None) as ws:  # type: ignore[list-item]
            await ws.recv()
            got: list[dict[str, Any]] = []
            for k in range(300):
                view.update(TankPosition(0.1 * k, 5.0 + 0.1 * k, 0.001 * k, 1.0))
                if k % 5 == 4:
                    view.flush()
            while len(track_nodes(got, "LineSegmentsMessage")) < expected:
                got += messages(await asyncio.wait_for(ws.recv(), 20))  # type: ignore[arg-type]
            # every chunk is on the client: now a new run removes them
            view.new_run()
            view.flush()
            removed: list[dict[str, Any]] = []
            while len(track_nodes(removed, "RemoveSceneNodeMessage")) < expected:
                removed += messages(await asyncio.wait_for(ws.recv(), 20))  # type: ignore[arg-type]
            return track_nodes(got, "LineSegmentsMessage"), track_nodes(
                removed, "RemoveSceneNodeMessage"
            )

    sent, removed = run_in_own_loop(go())
    stats = view.stats()
    assert stats.trajectory_points == 0 and stats.trajectory_chunks == 0  # cleared
    assert len(sent) == expected and removed == sent
    assert stats.trajectory_chunks_sent >= expected
    assert (
        stats.trajectory_bytes_last <= 31 * 2 * 3 * 4 + 31 * 2 * 3
    )  # one chunk: float32 points, rgb
