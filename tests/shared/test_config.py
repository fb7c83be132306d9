"""Configuration schemas: the shipped examples load; bad files give one clear message."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from shared.config import (
    ConfigError,
    ModelProfile,
    RunConfig,
    Tank,
    builtin_model_names,
    builtin_tank_names,
    check_model_in_tank,
    check_run,
    load_config,
    load_model,
    load_tank,
    loads_config,
)
from shared.config.builtin import resolve_model_path

KVLCC2_TEXT = resolve_model_path("kvlcc2").read_text()


def _model_with(text_edits: dict[str, str]) -> str:
    text = KVLCC2_TEXT
    for old, new in text_edits.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def test_builtin_examples_load() -> None:
    assert {"kvlcc2", "trawler"} <= set(builtin_model_names())
    assert "etsin-upm" in builtin_tank_names()
    kvlcc2 = load_model("kvlcc2")
    trawler = load_model("trawler")
    tank = load_tank("etsin-upm")
    assert kvlcc2.hull.length_pp_m == 7.0
    assert kvlcc2.hydrodynamics.derivatives.N_vvr == -0.294
    assert not kvlcc2.illustrative
    # the trawler is a placeholder, and says so; its derivatives are left to be estimated
    assert trawler.illustrative
    assert "ILLUSTRATIVE" in resolve_model_path("trawler").read_text()
    assert trawler.hydrodynamics.derivatives.Y_v is None
    assert tank.width_m == 3.8
    check_model_in_tank(kvlcc2, tank)
    check_model_in_tank(trawler, tank)


def test_sonar_mounts_follow_the_paper() -> None:
    m = load_model("kvlcc2")
    assert m.sonars.starboard.gamma_deg - m.sonars.port.gamma_deg == pytest.approx(20.0)
    assert m.sonars.port_mount.gamma_rad == pytest.approx(math.radians(5))


@pytest.mark.parametrize(
    ("edit", "field", "allowed"),
    [
        ({"mass_kg = 3351.75": "mass_kg = -3351.75"}, "hull.mass_kg = -3351.75", "0 < value"),
        ({"beam_m = 1.27": "beam_m = nan"}, "hull.beam_m = nan", "0 < value ≤ 20"),
        ({"area_m2 = 0.0539": "area_m2 = 0.0"}, "rudder.area_m2 = 0.0", "0 < value ≤ 20"),
        (
            {"gamma_deg = 25.0": "gamma_deg = 75.0"},
            "sonars.starboard.gamma_deg = 75.0",
            "-45 ≤ value ≤ 60",
        ),
        ({'law = "paper_pid"': 'law = "fuzzy"'}, "track_control.law = 'fuzzy'", "'paper_pid'"),
        ({"kappa = 0.50": "kapa = 0.50"}, "rudder.kapa", "kappa"),
        ({"max_rps = 25.0": 'max_rps = "fast"'}, "propeller.max_rps = 'fast'", "0 < value ≤ 200"),
    ],
)
def test_bad_field_names_file_field_value_and_range(
    edit: dict[str, str], field: str, allowed: str
) -> None:
    with pytest.raises(ConfigError) as info:
        loads_config(_model_with(edit), ModelProfile, source="boat/kvlcc2.toml")
    msg = str(info.value)
    assert msg.startswith("boat/kvlcc2.toml: ")
    assert field in msg
    assert allowed in msg
    assert "Traceback" not in msg and "pydantic" not in msg.lower()


def test_every_problem_is_listed_once() -> None:
    text = _model_with({"mass_kg = 3351.75": "mass_kg = -1", "beam_m = 1.27": "beam_m = -1"})
    with pytest.raises(ConfigError) as info:
        loads_config(text, ModelProfile, source="x.toml")
    assert len(info.value.problems) == 2
    assert "2 problems" in str(info.value)


def test_missing_section_is_named() -> None:
    text = re.sub(r"\[roll\][^\[]*", "", KVLCC2_TEXT)
    with pytest.raises(ConfigError, match=r"roll: is required but missing"):
        loads_config(text, ModelProfile, source="x.toml")


def test_cross_checks_inside_a_profile() -> None:
    with pytest.raises(ConfigError, match="exceeds the rudder's travel"):
        loads_config(_model_with({"max_rudder_deg = 20.0": "max_rudder_deg = 40.0"}), ModelProfile)
    with pytest.raises(ConfigError, match="check the units"):
        loads_config(_model_with({"mass_kg = 3351.75": "mass_kg = 3.35175"}), ModelProfile)
    with pytest.raises(ConfigError, match="channel"):
        loads_config(_model_with({"channel = 1": "channel = 0"}), ModelProfile)


def test_not_toml_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "broken.toml"
    bad.write_text("name = 'x\n[hull\n")
    with pytest.raises(ConfigError, match=r"broken.toml: is not valid TOML"):
        load_config(bad, ModelProfile)
    with pytest.raises(ConfigError, match=r"nowhere.toml: file not found"):
        load_config(tmp_path / "nowhere.toml", ModelProfile)
    with pytest.raises(ConfigError, match="neither a file nor a built-in model"):
        load_model("no-such-model")


def test_values_are_never_clamped() -> None:
    """An out-of-range value is refused, not silently brought into range."""
    with pytest.raises(ConfigError):
        loads_config(_model_with({"max_deg = 35.0": "max_deg = 50.0"}), ModelProfile)


TANK = """
name = "t"
width_m = 3.8
length_m = 100.0
depth_m = 2.2
wall_top_height_m = 0.6
"""


def test_tank_narrower_than_beam_refused() -> None:
    narrow = loads_config(TANK.replace("width_m = 3.8", "width_m = 1.0"), Tank)
    with pytest.raises(ConfigError, match=r"hull.beam_m = 1.27: the model is wider than tank 't'"):
        check_model_in_tank(load_model("kvlcc2"), narrow)


def test_tank_start_zone_inside_tank() -> None:
    with pytest.raises(ConfigError, match="start_zone_m"):
        loads_config(TANK + "start_zone_m = [10.0, 200.0]\n", Tank)


RUN = """
speed_mps = 1.179
track_offset_m = 0.0
start_x_m = 10.0
end_x_m = 80.0
notes = "calm water reference"
[waves]
kind = "regular"
height_m = 0.05
length_m = 7.0
"""


def test_run_file_and_run_checks(tmp_path: Path) -> None:
    run = loads_config(RUN, RunConfig)
    assert run.waves.length_m == 7.0
    model, tank = load_model("kvlcc2"), load_tank("etsin-upm")
    check_run(model, tank, run)
    too_fast = loads_config(RUN.replace("speed_mps = 1.179", "speed_mps = 3.0"), RunConfig)
    with pytest.raises(ConfigError, match=r"speed_mps = 3.0: faster than model 'kvlcc2'"):
        check_run(model, tank, too_fast)
    off = loads_config(RUN.replace("track_offset_m = 0.0", "track_offset_m = 1.5"), RunConfig)
    with pytest.raises(ConfigError) as refused:
        check_run(model, tank, off)
    # every limit the offset breaks, each with by how much and what is allowed
    said = str(refused.value)
    assert "track_offset_m = 1.5: is beyond limits.max_track_offset_m by 1.000 m" in said
    assert "track_offset_m = 1.5: puts the LRF beam 1.500 m off the centre of its target" in said
    assert re.search(r"puts the hull within the wall margin .* by 0\.553 m", said), said
    assert "(allowed: |track_offset_m| ≤ 0.947)" in said
    # 100 m tank, 7 m model, 3 m margin (kvlcc2.toml): midship may end at x ≤ 93.5 m
    too_far = loads_config(RUN.replace("end_x_m = 80.0", "end_x_m = 94.0"), RunConfig)
    with pytest.raises(ConfigError, match=r"end_x_m = 94.0: puts the bow .* ≤ 93\.50"):
        check_run(model, tank, too_far)
    check_run(model, tank, loads_config(RUN.replace("end_x_m = 80.0", "end_x_m = 93.5"), RunConfig))
    backwards = RUN.replace("end_x_m = 80.0", "end_x_m = 5.0")
    with pytest.raises(ConfigError, match="must be beyond start_x_m"):
        loads_config(backwards, RunConfig)
    no_height = RUN.replace("height_m = 0.05", "height_m = 0.0")
    with pytest.raises(ConfigError, match="regular waves need height_m > 0"):
        loads_config(no_height, RunConfig)
    breaking = RUN.replace("height_m = 0.05", "height_m = 1.5")  # λ = 7 m: H/λ = 0.21
    with pytest.raises(ConfigError, match=r"H/λ = 0.214, which break above 0.142 .*≤ 0.994"):
        loads_config(breaking, RunConfig)


def test_physically_impossible_particulars_refused() -> None:
    with pytest.raises(ConfigError, match=r"K_T at J = 0 must be > 0"):
        loads_config(
            _model_with({"[0.2931, -0.2753, -0.1385]": "[-0.1, -0.2753, -0.1385]"}), ModelProfile
        )
    with pytest.raises(ConfigError, match=r"hull.yaw_gyradius_m = 4.0 is not physical"):
        loads_config(_model_with({"yaw_gyradius_m = 1.75": "yaw_gyradius_m = 4.0"}), ModelProfile)
    with pytest.raises(ConfigError, match=r"roll.roll_gyradius_m = 0.9 is not physical"):
        loads_config(
            _model_with({"roll_gyradius_m = 0.508": "roll_gyradius_m = 0.9"}), ModelProfile
        )


@pytest.mark.parametrize(
    ("edit", "needed", "way", "reach"),
    [
        # the case: 20 µs per rps to 30 rps is 2100 µs against max_us = 2000
        (
            {"us_per_rps = 18.0": "us_per_rps = 20.0", "max_rps = 25.0": "max_rps = 30.0"},
            "2125",
            "ahead",
            "23.75",
        ),
        # astern, the same slope from neutral down: 1500 − 25 − 18·25 = 1025 µs < min_us 1200
        (
            {
                "min_us = 1000.0\nmax_us = 2000.0\nreverse": (
                    "min_us = 1200.0\nmax_us = 2000.0\nreverse"
                )
            },
            "1025",
            "astern",
            "15.28",
        ),
    ],
)
def test_an_esc_that_cannot_reach_max_rps_is_refused(
    edit: dict[str, str], needed: str, way: str, reach: str
) -> None:
    """As the rudder servo's travel is: the ESC pulse of ±max_rps within its end stops."""
    with pytest.raises(ConfigError) as info:
        loads_config(_model_with(edit), ModelProfile, source="kvlcc2.toml")
    msg = str(info.value)
    assert f"propeller.max_rps = 25 {way}" in msg or f"propeller.max_rps = 30 {way}" in msg
    assert f"needs an ESC pulse of {needed} µs" in msg and f"max_rps ≤ {reach}" in msg
    # the same calibration reaching its top rate passes
    ok = {"us_per_rps = 18.0": "us_per_rps = 15.0"}
    assert loads_config(_model_with(ok), ModelProfile).actuators.esc.us_per_rps == 15.0
