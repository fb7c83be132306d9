"""schemathesis against the station's own OpenAPI schema: no input makes it answer 500.

The real application in its lifespan (``TestClient``), on a real SQLite file and on a real
PostgreSQL database (the shared archive; tests/postgres.py), with a model and a tank stored
so that generated ids can hit real rows. For every operation of ``/openapi.json``,
schemathesis generates requests from the schema — valid ones, and ones that break it — and
each is sent with the operator token. Every answer must be a clear one: nothing in the 5xx
range but the documented 503 of a station without a link. Seeded (derandomized) and bounded
(a few dozen requests an operation) so it runs in seconds.

What it found, fixed with 4xx answers: ids beyond what the database holds (a 64-bit number
SQLite cannot bind, a 32-bit one beyond PostgreSQL's ids) and run-list offsets beyond them
(now 422, naming the field and the range), and notes with a NUL character, which
PostgreSQL's text cannot hold (now 422, naming the character).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from schemathesis.core.result import Ok

from shore.api.app import build_app
from tests.shore.api.conftest import (
    AUTH,
    TANK_TOML,
    TOKEN,
    TOML,
    TRAWLER_TOML,
    station_config,
)
from tests.shore.api.conftest import settings as run_settings

#: Requests per operation (about 30 operations: a few hundred requests per database).
EXAMPLES = 12
#: The only 5xx the station gives on purpose: the link is down (here there is none).
LINK_DOWN = 503


@schemathesis.serializer("application/toml")
def _toml(_ctx: Any, value: Any) -> bytes:
    """A TOML body as schemathesis generated it: text as it is (bytes that may not parse)."""
    text = value if isinstance(value, str) else str(value)
    return text.encode("utf-8", "surrogatepass")


@pytest.fixture(params=["sqlite", "postgresql"])
def client(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[TestClient]:
    extra = "[view]\nenabled = false\n"
    if request.param == "postgresql":
        url = request.getfixturevalue("postgres").new_database()
        extra = f'database_url = "{url}"\n' + extra
    app = build_app(station_config(tmp_path, extra), TOKEN)
    with TestClient(app, raise_server_exceptions=False) as c:
        for path, text in (("/api/models", TRAWLER_TOML), ("/api/tanks", TANK_TOML)):
            r = c.post(path, content=text, headers=TOML)
            assert r.status_code == 201, r.text
        yield c


def _send(c: TestClient, case: Any) -> Any:
    kw = case.as_transport_kwargs(base_url="http://testserver", headers=AUTH)
    kw.pop("cookies", None)
    if "data" in kw and not isinstance(kw["data"], dict):
        kw["content"] = kw.pop("data")  # raw bytes: httpx calls them content
    return c.request(**kw), kw


def _checker(c: TestClient, op: Any, failures: list[str], sent: list[int]) -> Any:
    """A seeded, bounded hypothesis test of one operation: valid and schema-breaking cases."""
    cases = st.one_of(
        op.as_strategy(),
        op.as_strategy(generation_mode=schemathesis.GenerationMode.NEGATIVE),
    )

    @settings(
        max_examples=EXAMPLES,
        derandomize=True,
        database=None,
        deadline=None,
        phases=[Phase.explicit, Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(case=cases)
    def check(case: Any) -> None:
        r, kw = _send(c, case)
        sent.append(r.status_code)
        if r.status_code >= 500 and r.status_code != LINK_DOWN:
            failures.append(f"{op.label} {kw} -> {r.status_code} {r.text[:200]}")

    return check


def test_no_input_makes_the_station_answer_500(client: TestClient) -> None:
    schema = schemathesis.openapi.from_dict(client.get("/openapi.json").json())
    failures: list[str] = []
    sent: list[int] = []
    operations = 0
    for result in schema.get_all_operations():
        assert isinstance(result, Ok), result  # the station's own schema is valid
        _checker(client, result.ok(), failures, sent)()
        operations += 1
    assert operations >= 25 and len(sent) > 10 * operations  # every operation exercised
    assert failures == [], "\n".join(failures[:10])


def test_huge_ids_and_nul_characters_are_refused_with_what_is_allowed(
    client: TestClient,
) -> None:
    """The inputs schemathesis found answering 500, each now a 422 naming what is wrong."""
    huge = 2**63
    r = client.get(f"/api/runs/{huge}")
    assert r.status_code == 422 and "run_id" in r.text and "2147483647" in r.text, r.text
    r = client.get(f"/api/runs?offset={huge}")
    assert r.status_code == 422 and "offset" in r.text, r.text
    body = {"model_id": huge, "tank_id": 1, "settings": run_settings()}
    r = client.post("/api/runs", json=body, headers=AUTH)
    assert r.status_code == 422 and "model_id" in r.text, r.text
    body = {"model_id": 1, "tank_id": 1, "settings": run_settings(notes="tow\x00tank")}
    r = client.post("/api/runs", json=body, headers=AUTH)
    assert r.status_code == 422 and "NUL character" in r.json()["detail"], r.text
    body = {"model_id": 1, "tank_id": 1, "settings": run_settings()}
    rid = client.post("/api/runs", json=body, headers=AUTH).json()["id"]
    r = client.post(f"/api/runs/{rid}/notes", json={"text": "a\x00b"}, headers=AUTH)
    assert r.status_code == 422 and "NUL character" in r.json()["detail"], r.text
    r = client.post(f"/api/runs/{rid}/notes", json={"text": "a\tb\nc"}, headers=AUTH)
    assert r.status_code == 201, r.text  # tabs and new lines are text
