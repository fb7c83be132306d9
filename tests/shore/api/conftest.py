"""The API under test: the real application in its lifespan, on a real SQLite file."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from onboard.twin.sim_twin import SimTwin
from shared.config import loads_config
from shared.config.builtin import resolve_model_path, resolve_tank_path
from shared.config.shore import ShoreConfig, resolve_shore_paths
from shore.api.app import build_app

TOKEN = "test-operator-token-0123456789"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
TOML = {**AUTH, "Content-Type": "application/toml"}
TRAWLER_TOML = resolve_model_path("trawler").read_text(encoding="utf-8")
KVLCC2_TOML = resolve_model_path("kvlcc2").read_text(encoding="utf-8")
TANK_TOML = resolve_tank_path("etsin-upm").read_text(encoding="utf-8")


def station_config(folder: Path, extra: str = "") -> ShoreConfig:
    text = f'[store]\ndata_dir = "{folder}"\n{extra}'
    return resolve_shore_paths(loads_config(text, ShoreConfig), folder / "shore.toml")


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    """A station without a link (its commands answer 503)."""
    with TestClient(build_app(station_config(tmp_path), TOKEN)) as c:
        yield c


@pytest.fixture
def seeded(client: TestClient) -> tuple[TestClient, int, int]:
    """The client with the trawler and the ETSIN tank stored: (client, model id, tank id)."""
    m = client.post("/api/models", content=TRAWLER_TOML, headers=TOML)
    t = client.post("/api/tanks", content=TANK_TOML, headers=TOML)
    assert m.status_code == 201 and t.status_code == 201, (m.text, t.text)
    return client, m.json()["id"], t.json()["id"]


@pytest.fixture
def twin_client(tmp_path: Path) -> Iterator[tuple[TestClient, int, int]]:
    """A station with the twin (the virtual tank's ``SimTwin``), the trawler and the ETSIN
    tank stored: (client, model id, tank id)."""
    with TestClient(build_app(station_config(tmp_path), TOKEN, twin=SimTwin())) as c:
        m = c.post("/api/models", content=TRAWLER_TOML, headers=TOML)
        t = c.post("/api/tanks", content=TANK_TOML, headers=TOML)
        assert m.status_code == 201 and t.status_code == 201, (m.text, t.text)
        yield c, m.json()["id"], t.json()["id"]


def settings(**kw: object) -> dict[str, object]:
    base: dict[str, object] = {"speed_mps": 0.5, "start_x_m": 2.0, "end_x_m": 30.0}
    return {**base, **kw}
