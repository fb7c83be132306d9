"""The view in a real browser: headless Chromium loads the page from the shore's port, the
client's WebSocket goes through the proxy, and the scene connects (viser counts a client
from its first camera report). Nothing is fetched from another origin."""

from __future__ import annotations

from typing import Any

import pytest

from tests.shore.view.conftest import Served


@pytest.mark.browser
def test_the_page_connects_through_the_proxy(served: Served, browser: Any) -> None:
    requests: list[str] = []
    console: list[str] = []
    page = browser.new_page(viewport={"width": 480, "height": 360})
    try:
        page.on("request", lambda r: requests.append(r.url))
        page.on("console", lambda m: console.append(m.text))
        page.goto(f"{served.http}/view/", wait_until="load", timeout=60_000)
        waited_ms = 0
        while not served.view._server.get_clients():
            assert waited_ms < 90_000, f"no camera report reached viser; console: {console[-10:]}"
            page.wait_for_timeout(100)
            waited_ms += 100
    finally:
        page.close()
    assert served.stats.connections >= 1 and served.stats.frames_to_browser >= 1
    assert served.stats.frames_to_viser >= 1
    assert any(f"Connected! ws://127.0.0.1:{served.port}/view" in line for line in console)
    foreign = [u for u in requests if not u.startswith((served.http, "data:", "blob:"))]
    assert foreign == []
