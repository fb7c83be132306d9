"""``POST /api/models/{id}/identify`` and the proposal's acceptance, in the real application
on a real SQLite store, from onboard logs of a virtual boat whose profile is wrong about its
hull; ``tankpilot identify --run-log`` from the same files."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from onboard.twin.calibrate import zigzag_nomoto
from shore.cli.main import main as cli_main
from shore.store import logs
from shore.store import runs as store_runs
from tests.onboard.twin.support import U, boat, straight_log, teaching_logs
from tests.shore.api.conftest import AUTH, settings


def _run_with_log(c: TestClient, mid: int, tid: int, data: bytes | None) -> int:
    body = {"model_id": mid, "tank_id": tid, "settings": settings(speed_mps=U)}
    r = c.post("/api/runs", json=body, headers=AUTH)
    assert r.status_code == 201, r.text
    run_id = int(r.json()["id"])
    if data is not None:
        station = c.app.state.station  # type: ignore[attr-defined]
        with station.store.session() as s:
            logs.save_log(s, store_runs.get_run(s, run_id), run_id, data)
    return run_id


def test_identify_proposes_and_the_accepted_version_names_its_runs(
    twin_client: tuple[TestClient, int, int],
) -> None:
    c, mid, tid = twin_client
    a, b = teaching_logs()
    r1, r2 = _run_with_log(c, mid, tid, a), _run_with_log(c, mid, tid, b)
    r = c.post(f"/api/models/{mid}/identify", json={"run_ids": [r1, r2]}, headers=AUTH)
    assert r.status_code == 200, r.text
    out = r.json()
    ident = out["identification"]
    assert out["proposal_id"] is not None and out["version"] == 1 and ident["ok"]
    k_hull, t_hull = zigzag_nomoto(boat()[1], U)
    assert ident["nomoto_k_per_s"] == pytest.approx(k_hull, rel=0.10)
    assert ident["nomoto_t_s"] == pytest.approx(t_hull, rel=0.10)
    assert ident["sources"] == [f"run {r1}", f"run {r2}"] and ident["run_ids"] == [r1, r2]
    accepted = c.post(f"/api/models/{mid}/proposals/{out['proposal_id']}/accept", headers=AUTH)
    assert accepted.status_code == 200, accepted.text
    versions = c.get(f"/api/models/{mid}").json()["versions"]
    assert [v["version"] for v in versions][-1] == 2
    comment = versions[-1]["comment"]
    assert comment.startswith(f"taught by run {r1}, run {r2} (twin identification from version 1")
    assert (
        "estimator.nomoto_k_per_s unset → " in comment
        and "hydrodynamics.derivatives.N_R" in comment
    )
    v2 = c.get(f"/api/models/{mid}/versions/2").json()["profile"]
    assert v2["estimator"]["nomoto_k_per_s"] == pytest.approx(ident["nomoto_k_per_s"], rel=1e-5)
    other = c.post(f"/api/models/{mid + 1}/proposals/{out['proposal_id']}/accept", headers=AUTH)
    assert other.status_code == 404


def test_identify_refuses_what_cannot_teach(twin_client: tuple[TestClient, int, int]) -> None:
    c, mid, tid = twin_client
    straight = _run_with_log(c, mid, tid, straight_log())
    r = c.post(f"/api/models/{mid}/identify", json={"run_ids": [straight]}, headers=AUTH)
    assert r.status_code == 200, r.text
    assert r.json()["proposal_id"] is None
    ident = r.json()["identification"]
    assert not ident["ok"] and ident["changes"] == {} and ident["proposed_profile"] is None
    assert "too straight or too short" in ident["runs"][0]["refused"]
    no_log = _run_with_log(c, mid, tid, None)
    r = c.post(f"/api/models/{mid}/identify", json={"run_ids": [no_log]}, headers=AUTH)
    assert r.status_code == 409 and "has no onboard log in the store yet" in r.json()["detail"]
    r = c.post(f"/api/models/{mid}/identify", json={"run_ids": [999]}, headers=AUTH)
    assert r.status_code == 404
    r = c.post(f"/api/models/{mid}/identify", json={"run_ids": []}, headers=AUTH)
    assert r.status_code == 422


def test_identify_without_a_twin_answers_503(seeded: tuple[TestClient, int, int]) -> None:
    c, mid, _ = seeded
    r = c.post(f"/api/models/{mid}/identify", json={"run_ids": [1]}, headers=AUTH)
    assert r.status_code == 503 and r.json()["detail"].startswith("no twin")


def test_the_cli_identifies_from_log_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = teaching_logs()
    files = [tmp_path / "a.tplog", tmp_path / "b.tplog", tmp_path / "straight.tplog"]
    for f, data in zip(files, (a, b, straight_log()), strict=True):
        f.write_bytes(data)
    out = tmp_path / "taught.toml"
    assert cli_main(["identify", "--run-log", str(files[0]), str(files[1]), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("K = ") and "propose estimator.nomoto_k_per_s = " in text
    assert "nomoto_k_per_s = " in out.read_text(encoding="utf-8")
    assert cli_main(["identify", "--run-log", str(files[2])]) == 1
    assert "too straight or too short" in capsys.readouterr().out
    assert cli_main(["identify", "--run-log", str(tmp_path / "none.tplog")]) == 2
    assert "no such file" in capsys.readouterr().err
