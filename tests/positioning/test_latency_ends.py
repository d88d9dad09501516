"""Re-timing at the ends of lines: across a line change logged without a gap, else
extrapolated along the track's last fixes (``ends="extend"``), checked against the truth.

Sign convention: docs/conventions.md ("Time"); a late receiver has lag > 0.
"""

import numpy as np
import pytest

from processing.errors import SurveyError
from processing.positioning import correct, retime_by_distance, retime_positions
from processing.simulation import DEFAULT_TARGETS, Terrain, inject_latency, realistic_survey

# A survey unlike those of the other latency tests (seeds 7, 9, 11, 101, 202, 303): noisy
# fixes (1 cm), a cross slope, the mast 1.2 m; the lag 0.27 s, not a multiple of the step.
SURVEY = dict(seed=404, sigma2=1e-4, antenna_height=1.2, terrain=Terrain(grade_across=0.03))
LAG = 0.27


@pytest.fixture(scope="module")
def late():
    sim = realistic_survey(targets=DEFAULT_TARGETS, **SURVEY)
    return sim, inject_latency(sim, LAG)


def test_line_ends_take_the_track_across_the_line_change(late):
    sim, lagged = late
    d, truth = lagged.data, sim.truth
    antenna = np.column_stack([truth["antenna_easting"], truth["antenna_northing"]])
    keep = retime_positions(d["time"], d["easting"], d["northing"], LAG, segment=d["line"])
    ext = retime_positions(
        d["time"], d["easting"], d["northing"], LAG, segment=d["line"], ends="extend"
    )
    ends = keep.kept
    assert ends.sum() >= 15  # a few rows at the end of every line
    # the same rows, now moved; the survey's very end is extrapolated, the rest bridged
    assert not ext.kept.any()
    np.testing.assert_array_equal(ext.bridged | ext.extrapolated, ends)
    assert 0 < ext.extrapolated.sum() <= 3
    np.testing.assert_array_equal(ext.easting[~ends], keep.easting[~ends])

    def error(r):
        return np.hypot(r.easting - antenna[:, 0], r.northing - antenna[:, 1])[ends]

    # against the simulator's error-free antenna track: the lag's 13 cm down to the noise
    assert np.sqrt(np.mean(error(keep) ** 2)) > 0.10
    assert np.sqrt(np.mean(error(ext) ** 2)) < 0.03
    assert error(ext).max() < 0.06


def test_rows_before_a_gap_are_extrapolated_along_the_track_never_across_it():
    t = np.concatenate([np.arange(0.0, 5.0, 0.1), 20.0 + np.arange(0.0, 5.0, 0.1)])
    east, north = 0.5 * t, 2.0 - 0.3 * t  # straight, so a line through the fixes is exact
    out = retime_positions(t, east, north, 0.25, ends="extend")
    before_gap = (t < 5.0) & (t + 0.25 > 4.9 + 1e-9)
    end = t + 0.25 > t.max() + 1e-9
    np.testing.assert_array_equal(out.extrapolated, before_gap | end)
    assert not out.bridged.any() and not out.kept.any()
    # the analytic position at t + lag: the track beyond the gap's far side is not used
    np.testing.assert_allclose(out.easting, 0.5 * (t + 0.25))
    np.testing.assert_allclose(out.northing, 2.0 - 0.3 * (t + 0.25))
    # an early receiver: the rows at each segment's start are extrapolated backwards
    early = retime_positions(t, east, north, -0.25, ends="extend")
    np.testing.assert_allclose(early.easting, 0.5 * (t - 0.25))
    assert early.extrapolated.sum() == 6


def test_noisy_fixes_extrapolate_within_their_noise():
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 30.0, 0.1)
    line = (t // 10).astype(int)
    gap = np.where(line == 1, 5.0, 0.0) + np.where(line == 2, 10.0, 0.0)  # real gaps
    t = t + gap
    sigma = 0.01
    east = 0.5 * t + rng.normal(0, sigma, t.size)
    out = retime_positions(t, east, np.zeros_like(t), 0.3, segment=line, ends="extend")
    moved = out.extrapolated
    assert moved.sum() == 9
    err = out.easting[moved] - 0.5 * (t[moved] + 0.3)
    # a line through six fixes extrapolated up to 0.3 s beyond them: ~1.3 sigma
    assert np.sqrt(np.mean(err**2)) < 2.5 * sigma


def test_distance_lag_extends_the_same_way():
    east = np.concatenate([np.arange(0.0, 3.0, 0.1), 10 + np.arange(0.0, 2.0, 0.1)])
    out = retime_by_distance(east, np.zeros_like(east), 0.25, ends="extend")
    np.testing.assert_allclose(out.easting, east + 0.25)
    assert out.extrapolated.sum() == 6 and not out.kept.any()


def test_correct_with_the_true_lag_leaves_no_lag_at_line_ends(late):
    sim, lagged = late
    c = correct(lagged.to_survey(), antenna_height=1.2, lag=LAG, lag_ends="extend")
    p = c.parameters
    assert p["latency_rows_kept"] == 0
    assert p["latency_rows_bridged"] >= 12 and p["latency_rows_extrapolated"] > 0
    d = np.hypot(c.easting - sim.truth["true_easting"], c.northing - sim.truth["true_northing"])
    at_ends = retime_positions(
        lagged.data["time"],
        lagged.data["easting"],
        lagged.data["northing"],
        LAG,
        segment=lagged.data["line"],
    ).kept
    # the ground points there against the truth: as good as the rest of the track
    assert np.sqrt(np.mean(d[at_ends] ** 2)) < 0.04
    # and the whole track as good as the same survey's without any latency
    c0 = correct(sim.to_survey(), antenna_height=1.2)
    d0 = np.hypot(c0.easting - sim.truth["true_easting"], c0.northing - sim.truth["true_northing"])
    assert np.sqrt(np.mean(d**2)) < 1.15 * np.sqrt(np.mean(d0**2))


def test_unknown_ends_option_is_refused_by_name():
    with pytest.raises(SurveyError, match="ends"):
        retime_positions([0.0, 0.1, 0.2], [0.0, 1.0, 2.0], [0.0] * 3, 0.1, ends="wrap")
