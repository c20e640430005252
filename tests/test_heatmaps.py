"""Keypoint heatmaps: targets and peak extraction (seed 003's keypoint detector)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clothlab.perception.heatmaps import gaussian_heatmap, heatmap_peaks


def test_a_blob_peaks_at_its_keypoint_with_value_one():
    heatmap = gaussian_heatmap([[10.0, 20.0]], (32, 48), sigma=2.0)
    assert heatmap.shape == (32, 48) and heatmap.dtype == np.float32
    assert heatmap[20, 10] == pytest.approx(1.0)
    assert heatmap[20, 12] == pytest.approx(np.exp(-1.0 / 2.0), rel=1e-5)  # 2 px = 1 sigma
    assert np.all(gaussian_heatmap(np.zeros((0, 2)), (8, 8), 2.0) == 0)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(4.0, 59.0), st.floats(4.0, 43.0)), min_size=1, max_size=4).filter(
        lambda points: all(
            np.hypot(a[0] - b[0], a[1] - b[1]) > 12.0
            for n, a in enumerate(points)
            for b in points[n + 1 :]
        )
    )
)
def test_targets_and_peaks_round_trip_within_a_tenth_of_a_pixel(points):
    points = np.asarray(points)
    peaks = heatmap_peaks(gaussian_heatmap(points, (48, 64), sigma=2.0), threshold=0.5)
    assert len(peaks) == len(points)
    for u, v in points:
        nearest = np.min(np.hypot(peaks[:, 0] - u, peaks[:, 1] - v))
        assert nearest < 0.1
    assert np.all(peaks[:, 2] > 0.88)


def test_peaks_are_suppressed_nearby_ranked_and_limited():
    heatmap = gaussian_heatmap([[10, 10], [12, 10], [40, 30]], (48, 64), sigma=2.0)
    heatmap[30, 40] = 0.7  # a weaker peak
    heatmap[31, 40] = heatmap[29, 40] = heatmap[30, 39] = heatmap[30, 41] = 0.6
    peaks = heatmap_peaks(heatmap, threshold=0.3, min_distance=3)
    assert len(peaks) == 2, "two keypoints 2 px apart read as one"
    assert peaks[0, 2] >= peaks[1, 2]
    assert len(heatmap_peaks(heatmap, max_peaks=1)) == 1
    flat = np.full((16, 16), 0.9, dtype=np.float32)  # a plateau: one peak per window
    assert len(heatmap_peaks(flat, threshold=0.5, min_distance=20)) == 1


def test_bad_heatmaps_and_points_are_refused():
    with pytest.raises(ValueError, match="NaN"):
        gaussian_heatmap([[np.nan, 1.0]], (8, 8), 2.0)
    with pytest.raises(ValueError, match="sigma"):
        gaussian_heatmap([[1.0, 1.0]], (8, 8), 0.0)
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        heatmap_peaks(np.zeros((2, 8, 8)))
    with pytest.raises(ValueError, match="NaN"):
        heatmap_peaks(np.full((8, 8), np.nan))
    with pytest.raises(ValueError, match="min_distance"):
        heatmap_peaks(np.zeros((8, 8)), min_distance=0)
