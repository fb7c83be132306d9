"""The failsafe matrix (onboard/sim/failsafe_matrix.py): every fault kind at three places along
the tank, on both shipped models, calm and at a steady 25° of roll, each run in closed loop
(faster than real time, a condition per worker, each case branched off the run without faults
at its place): at rest, no side-wall contact, short of the end wall by the tank-end margin.
Seeded: the scenarios' own seeds."""

from __future__ import annotations

from typing import Any

import pytest

from onboard.sim.batch import cpu_count
from onboard.sim.failsafe_matrix import CONDITIONS, KINDS, PLACES, ROLL_DEG, run_matrix

#: about 2 CPU minutes in all (docs/PERFORMANCE.md): a minute on 2 free cores, several on a
#: shared machine, beyond pytest's 300 s default
pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

#: The cases that fail today (docs/PERFORMANCE.md, "The failsafe matrix"), asserted to fail
#: as they do, so that a change that mends one or breaks another is seen: both a model at
#: rest in the 25° roll's waves, slowly driven sideways onto a wall with the rudder centred
#: while its stop waits for the timeout.
KNOWN_FAILURES = {
    ("kvlcc2", "roll 25°", "imu_loss", "after acceleration"): "starboard wall",
    ("trawler", "roll 25°", "lrf_loss", "after acceleration"): "starboard wall",
}


def _key(r: dict[str, Any]) -> tuple[str, str, str, str]:
    return (r["model"], r["condition"], r["fault"], r["place"])


@pytest.fixture(scope="module")
def rows() -> list[dict[str, Any]]:
    return run_matrix(jobs=min(2, cpu_count()))


def test_the_matrix_covers_every_kind_place_model_and_condition(
    rows: list[dict[str, Any]],
) -> None:
    faulted = [r for r in rows if r["fault"] != "none"]
    cells = {(r["model"], r["condition"], r["fault"], r["place"]) for r in faulted}
    assert len(cells) == len(faulted) == len(CONDITIONS) * len(KINDS) * len(PLACES)
    assert {r["fault"] for r in faulted} == {k for k, _, _ in KINDS}
    assert {(r["model"], r["condition"]) for r in rows} == {
        (m, c) for m in ("kvlcc2", "trawler") for c in ("calm", "roll 25°")
    }
    # the places are along the tank, in order, in every condition
    for model, cond in {(r["model"], r["condition"]) for r in faulted}:
        xs = [r["x_fault_m"] for r in faulted if (r["model"], r["condition"]) == (model, cond)]
        firsts = xs[:: len(KINDS)]
        assert firsts == sorted(firsts) and firsts[-1] - firsts[0] > 20.0
    # the rolled runs roll steadily: over the measured part of the run without faults, at
    # least 90 % of the amplitude asked for
    for r in rows:
        if r["condition"] == "roll 25°" and r["fault"] == "none":
            assert r["roll_amplitude_deg"] >= 0.9 * ROLL_DEG, r


def test_every_failsafe_ends_at_rest_off_the_walls_and_short_of_the_end(
    rows: list[dict[str, Any]],
) -> None:
    failed = [
        f"{r['model']} {r['condition']} {r['fault']} {r['place']}: {r['reason']} "
        f"(end gap {r['end_gap_m']:.1f} m, u {r['speed_at_disarm_mps']:.3f} m/s)"
        for r in rows
        if not r["passed"] and _key(r) not in KNOWN_FAILURES
    ]
    assert not failed, "\n".join(failed)
    good = [r for r in rows if _key(r) not in KNOWN_FAILURES]
    assert all(r["min_wall_gap_m"] > 0.0 for r in good)
    assert not any(r["stop_timed_out"] for r in good)
    # each fault tripped its failsafe, but a stuck sonar may go unseen: its reading is still
    # plausible, and the run then ends as planned
    for r in good:
        if r["fault"] not in ("none", "sonar_stuck starboard"):
            assert r["failsafes"], r


def test_the_known_failures_fail_as_recorded(rows: list[dict[str, Any]]) -> None:
    """A ratchet, not a pass: a known failure that is mended, or fails another way, fails
    here, and KNOWN_FAILURES and docs/PERFORMANCE.md must be brought up to date. Each still
    trips its failsafe (the contact comes during the stop, not instead of it)."""
    by_key = {_key(r): r for r in rows}
    for key, wall in KNOWN_FAILURES.items():
        r = by_key[key]
        assert not r["passed"] and wall in r["reason"], r
        assert r["failsafes"], r
