"""``tankpilot init``: three made-up hulls, each written, checked, run and armed.

For each hull the profile ``init`` writes must pass ``tankpilot check`` (the CLI's own main),
hold a calm-water run within B/10 of its track after the settle period on the closed-loop
simulator, and pass every pre-arm check (onboard/control/prearm.py, the function the boat
runs) on the virtual boat at the end of its warm-up.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import pytest

from onboard.control.prearm import prearm_report
from onboard.control.run_context import RunContext
from onboard.sim.closed_loop import WARMUP_S, ClosedLoopRun, run_scenario
from onboard.sim.scenario import Scenario
from shared.config import load_model, load_tank
from shore.cli.main import main

#: Made-up hulls (name, L, B, d, C_b): a container ship, a tanker, a fast slender hull.
HULLS = [
    ("box2", 2.0, 0.30, 0.11, 0.65),
    ("tanker15", 1.5, 0.27, 0.10, 0.80),
    ("fast12", 1.2, 0.16, 0.055, 0.50),
]


def _init(tmp_path: Path, name: str, L: float, B: float, d: float, cb: float) -> Path:
    out = tmp_path / f"{name}.toml"
    argv = ["init", "model", name, "--length", str(L), "--beam", str(B), "--draught", str(d)]
    assert main([*argv, "--cb", str(cb), "--out", str(out), "--tank", "etsin-upm"]) == 0
    return out


@pytest.mark.parametrize(("name", "L", "B", "d", "cb"), HULLS)
def test_a_new_hull_checks_runs_within_b_over_10_and_arms(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    name: str,
    L: float,
    B: float,
    d: float,
    cb: float,
) -> None:
    path = _init(tmp_path, name, L, B, d, cb)
    text = path.read_text(encoding="utf-8")
    # every value line says where its value comes from
    values = [ln for ln in text.splitlines() if "=" in ln and not ln.startswith("#")]
    assert values and all("#" in ln for ln in values), [ln for ln in values if "#" not in ln]
    data = tomllib.loads(text)
    assert "hydrodynamics" not in data  # left to the estimate from the particulars
    assert data["hull"]["length_pp_m"] == L and data["hull"]["block_coefficient"] == cb
    capsys.readouterr()

    assert main(["check", "--model", str(path), "--tank", "etsin-upm"]) == 0
    out = capsys.readouterr().out
    assert f"model {name}: ok" in out and f"model {name} fits tank etsin-upm" in out

    u = round(0.15 * math.sqrt(9.80665 * L), 3)  # Fn 0.15, the design speed of the gains
    scenario = Scenario(
        name=f"calm-{name}",
        model=str(path),
        speed_mps=u,
        # 40 s to settle from half a beam off: the 2 m hull's track pole is its slowest
        # (ω_t ≤ U/(1.5 L), design.py); measured from 0.5 B: max |e_δ| 0.033 m after 30 s,
        # 0.013 m after 40 s (B/10 = 0.03 m)
        duration_s=80.0,
        settle_s=40.0,
        initial_speed_mps=u,  # a flying start, as from a tow: the run is short
        initial_delta_m=0.5 * B,  # an offset to take out, so the band means something
        initial_psi_deg=1.0,
        seed=7,
    )
    result = run_scenario(scenario)
    m = result.metrics
    assert m["completed"], (m["reason"], result.events)
    assert m["evaluated_s"] > 35.0
    assert m["max_abs_delta_m"] < B / 10.0, m

    run = ClosedLoopRun(scenario)
    while run.sim.state.t_s < WARMUP_S - 0.05:  # the warm-up, up to the shore's Arm
        run.step()
    now = run.sim.state.t_s
    pilot = run.pilot
    context = RunContext(
        run.profile,
        run.tank,
        pilot.health(),
        pilot.stopping,
        track_offset_m=0.0,
        speed_setpoint_mps=u,
    )
    assert prearm_report(context, now) == ()
    # the same checks refuse what is wrong: a track offset into the wall
    refused = prearm_report(replace(context, track_offset_m=1.8), now)
    assert refused and any("track_offset" in text for _, text in refused), refused


def test_bad_input_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base = ["init", "model", "x", "--beam", "0.3", "--draught", "0.1", "--out"]
    out = str(tmp_path / "x.toml")
    assert main([*base, out, "--length", "-2", "--cb", "0.6"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--length = -2: must be a number > 0" in err
    assert main([*base, out, "--length", "2", "--cb", "0.95"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--cb = 0.95: allowed 0.45 ≤ cb ≤ 0.85" in err
    assert not Path(out).exists()
    Path(out).write_text("mine\n", encoding="utf-8")
    assert (
        main(["init", "tank", "t", "--length", "50", "--width", "3", "--depth", "2", "--out", out])
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists: give --force" in err
    assert Path(out).read_text(encoding="utf-8") == "mine\n"  # nothing overwritten


def test_init_tank_checks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "pool.toml"
    argv = ["init", "tank", "pool", "--length", "60", "--width", "4", "--depth", "1.8"]
    assert main([*argv, "--out", str(out)]) == 0
    tank = load_tank(str(out))
    assert (tank.length_m, tank.width_m, tank.depth_m) == (60.0, 4.0, 1.8)
    assert tank.start_zone_m == (0.0, 12.0)
    capsys.readouterr()
    assert main(["check", "--tank", str(out), "--model", "trawler"]) == 0
    assert "tank pool: ok" in capsys.readouterr().out
    assert main([*argv, "--out", str(out), "--width", "-1", "--force"]) == 2
    assert "--width = -1: must be a number > 0" in capsys.readouterr().err
    assert load_model("trawler").hull.beam_m < tank.width_m
