"""The twin on the demo stack (``tankpilot demo``: the virtual boat as its own process behind
the emulated radio): a run previewed, then flown on the virtual boat; the twin and the boat
share the model, so the measured track lies within the preview's stated band. Short: the
demo's 6 m run (docs/TWIN.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.integration.support import wait_for
from tests.integration.test_shore_demo import LOG_S, RUN_END_X_M, RUN_S, START_S, demo

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]


def test_the_flown_run_lies_within_its_preview_band(tmp_path: Path) -> None:
    with demo(tmp_path) as d, httpx.Client(base_url=d.url, timeout=120.0) as c:
        wait_for("the boat's heartbeat", lambda: c.get("/api/health").json()["link"]["connected"],
                 START_S)  # fmt: skip
        model, tank = c.get("/api/models").json()[0], c.get("/api/tanks").json()[0]
        settings = {"speed_mps": 0.5, "track_offset_m": 0.02, "start_x_m": 6.0,
                    "end_x_m": RUN_END_X_M}  # fmt: skip
        body = {"model_id": model["id"], "tank_id": tank["id"], "settings": settings}
        rid = c.post("/api/runs", json=body, headers=d.auth).json()["id"]
        r = c.post(f"/api/runs/{rid}/preview?wait=true", headers=d.auth)
        assert r.status_code == 200, r.text
        p = r.json()["prediction"]
        assert p["completed"] and p["warnings"] == [], p["warnings"]
        assert p["braking_start_x_m"] == pytest.approx(RUN_END_X_M, abs=0.5)

        assert c.post(f"/api/runs/{rid}/arm", headers=d.auth).status_code == 200
        assert c.post(f"/api/runs/{rid}/start", headers=d.auth).status_code == 200

        def merged() -> dict[str, Any] | None:
            run: dict[str, Any] = c.get(f"/api/runs/{rid}").json()
            return run if run["stage"] == "merged" else None

        wait_for("the run's end", lambda: c.get(f"/api/runs/{rid}").json()["status"]
                 in ("completed", "aborted"), RUN_S)  # fmt: skip
        run = wait_for("the onboard log merged", merged, LOG_S)
        assert run["status"] == "completed", run["end_reason"]
        r = c.get(f"/api/runs/{rid}/compare")
        assert r.status_code == 200, r.text
        cmp = r.json()["comparison"]
        assert cmp is not None and cmp["points"] > 60  # x 6 → 11 m every 5 cm where both ran
        assert cmp["within_band"], cmp
        assert cmp["max_track_difference_m"] <= p["band_m"]
        assert abs(cmp["speed_bias_mps"]) < 0.1, cmp
