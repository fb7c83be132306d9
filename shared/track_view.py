"""The zoom rule of a track panel (the offset from the track against time or distance), one
rule for the shore's run figures (:func:`shore.export.figures.track_view`) and the tuner's
best-run plots (``onboard/tune/plots.py``): the view is zoomed to the largest error, so a
track held to a few millimetres is seen as such, and the allowance band is brought into view
only when it is not so wide that the error would shrink to a line.

Pure arithmetic on metres; no plotting library is imported here.
"""

from __future__ import annotations

#: The track view's half-height over the largest error on it: 30 % of headroom so the
#: peak does not touch the frame (a choice, not a standard).
VIEW_MARGIN = 1.3
#: The smallest half-height of the track view (m): 5 mm, so a track held to a fraction of a
#: millimetre does not magnify the estimator's noise into a scare.
MIN_VIEW_HALF_M = 0.005
#: The band is brought into view, with its edges, when it is at most this many times the
#: largest error: the error then still fills at least a third of the panel.
BAND_IN_VIEW_RATIO = 3.0


def view_half_height_m(max_error_m: float, band_half_width_m: float | None) -> float:
    """The track view's half-height (m) around the setpoint: :data:`VIEW_MARGIN` × the
    largest |error| ``max_error_m`` (at least :data:`MIN_VIEW_HALF_M`), widened to show the
    band's edges (± ``band_half_width_m``) when the band is at most
    :data:`BAND_IN_VIEW_RATIO` times the error. ``None``: no band to show."""
    half = max(VIEW_MARGIN * max_error_m, MIN_VIEW_HALF_M)
    if band_half_width_m is not None and band_half_width_m <= BAND_IN_VIEW_RATIO * max(
        max_error_m, 1e-12
    ):
        half = max(half, VIEW_MARGIN * band_half_width_m)
    return half
