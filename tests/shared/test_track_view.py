"""The track panels' zoom rule (shared by the shore's run figures and the tuner's plots)."""

from __future__ import annotations

import pytest

from shared.track_view import view_half_height_m


def test_the_view_is_the_error_with_headroom_and_never_under_5_mm() -> None:
    assert view_half_height_m(0.02, None) == pytest.approx(1.3 * 0.02)
    assert view_half_height_m(0.0004, None) == pytest.approx(0.005)
    assert view_half_height_m(0.0, None) == pytest.approx(0.005)


def test_a_band_up_to_three_errors_is_brought_into_view_a_wider_one_is_not() -> None:
    # band 0.05 m, error 0.02 m: 0.05 <= 3 × 0.02, so the view shows the band's edges
    assert view_half_height_m(0.02, 0.05) == pytest.approx(1.3 * 0.05)
    # band 0.07 m > 3 × 0.02: the view stays on the error, the band runs off it
    assert view_half_height_m(0.02, 0.07) == pytest.approx(1.3 * 0.02)
    # a band narrower than the error does not shrink the view
    assert view_half_height_m(0.02, 0.01) == pytest.approx(1.3 * 0.02)
    # no error at all: a band is never "at most 3 × 0", the view is the 5 mm floor
    assert view_half_height_m(0.0, 0.002) == pytest.approx(0.005)
