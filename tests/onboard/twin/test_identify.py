"""The twin learns the hull from its runs: a virtual boat whose hull yaws 30 % more readily
than its profile says flies two runs; identification from their onboard logs recovers the
hull's K and T within 10 %, and a preview with the proposed profile predicts the next run
better (RMS track difference) than the old profile's did. Runs too straight teach nothing."""

from __future__ import annotations

import pytest

from onboard.twin.calibrate import zigzag_nomoto
from onboard.twin.identify import MIN_EXCITATION_DEG, identify_from_logs
from onboard.twin.preview import fly, predict, preview_scenario
from shared.config import ModelProfile, RunConfig
from shared.twin import RunLogSource
from shared.twin.compare import compare
from tests.onboard.twin.support import U, boat, straight_log, teaching_logs


def test_two_runs_teach_the_hull_and_the_next_preview_is_better() -> None:
    profile, hull, tank = boat()
    k_hull, t_hull = zigzag_nomoto(hull, U)
    k_prof, t_prof = zigzag_nomoto(profile, U)
    assert k_hull / k_prof == pytest.approx(1.3, abs=0.06)  # the wrong profile: 30 % off
    assert t_hull / t_prof == pytest.approx(1.3, abs=0.06)
    a, b = teaching_logs()
    logs = [
        RunLogSource(name="run 1", run_id=1, data=a),
        RunLogSource(name="run 2", run_id=2, data=b),
    ]
    ident = identify_from_logs(profile, logs)
    assert ident.ok, ident.reason
    assert ident.run_ids == [1, 2] and [r.refused for r in ident.runs] == [None, None]
    assert ident.nomoto_k_per_s == pytest.approx(k_hull, rel=0.10)
    assert ident.nomoto_t_s == pytest.approx(t_hull, rel=0.10)
    assert ident.excitation_deg >= MIN_EXCITATION_DEG and ident.r2 is not None and ident.r2 > 0.9
    assert ident.changes["estimator.nomoto_k_per_s"] == pytest.approx(ident.nomoto_k_per_s)
    assert ident.previous["estimator.nomoto_k_per_s"] is None  # the trawler states none
    assert ident.proposed_profile is not None
    taught = ModelProfile.model_validate(ident.proposed_profile)
    assert taught.estimator.nomoto_t_s == pytest.approx(ident.nomoto_t_s, rel=1e-5)
    # speed ↔ rps: one steady point per run, and the resistance that holds it
    assert [p.source for p in ident.speed_rps] == ["run 1", "run 2"]
    assert all(p.speed_mps == pytest.approx(U, rel=0.05) for p in ident.speed_rps)
    assert "hydrodynamics.derivatives.R_0" in ident.changes

    # the next run, from rest to an offset track, flown by the hull with the new version
    # pushed, its sensor noise from another seed than the previews'
    B = profile.hull.beam_m
    nxt = RunConfig(speed_mps=U, track_offset_m=B / 5, start_x_m=8.0, end_x_m=45.0)
    measured_sc = preview_scenario(taught, tank, nxt).model_copy(update={"seed": 7})
    _, measured = fly(taught, tank, measured_sc, end_x_m=nxt.end_x_m, hull=hull)
    s = measured.series
    old = compare(predict(profile, tank, nxt), s.x, s.delta, s.u, s.rudder_cmd, 8.0, 45.0)
    new = compare(predict(taught, tank, nxt), s.x, s.delta, s.u, s.rudder_cmd, 8.0, 45.0)
    assert old is not None and new is not None
    assert new.rms_track_difference_m < old.rms_track_difference_m, (old, new)
    assert new.within_band


def test_runs_too_straight_teach_nothing_and_say_what_they_lacked() -> None:
    profile = boat()[0]
    ident = identify_from_logs(profile, [RunLogSource(name="run 9", run_id=9, data=straight_log())])
    assert not ident.ok and ident.proposed_profile is None and ident.changes == {}
    why = ident.runs[0].refused or ""
    assert why.startswith("too straight or too short to excite the yaw response: rudder ")
    assert f"a fit needs at least {MIN_EXCITATION_DEG:g}° RMS over" in why
    assert ident.reason.startswith("nothing learnt, nothing proposed: run 9: too straight")
    assert ident.excitation_needed_deg == MIN_EXCITATION_DEG
    assert ident.excitation_deg < MIN_EXCITATION_DEG or ident.runs[0].duration_s < 27.5
