"""Precision at UTM scale (issue 13, section 1): every correction is exact at any size.

Two kinds of check, on surveys tens of thousands of fixes long at UTM coordinates
(easting about 4e5 m, northing about 4.2e6 m), where running sums of absolute
coordinates lose their digits:

* against independent references written here on locally centred data (a
  least-squares polynomial fit per window for the linear predictor, an explicit
  tap loop for the low-pass filters, a per-segment low-pass for ``hmm``);
* translation equivariance of every method of :func:`processing.positioning.correct`:
  moving the input by (+50 km, +100 km) moves every output fix by exactly that, and
  the same method run on the survey moved to a local origin near 0, then moved back,
  gives the same fixes (to 1 mm); and of the dipole fits and position searches, whose
  optimisers' step tolerances are relative to the size of the parameters.

``benchmarks/bench_precision.py`` runs the same checks at 300,000 and 1,000,000 fixes.
"""

import dataclasses

import numpy as np
import pytest
from numpy.polynomial import polynomial
from scipy.signal import windows as signal_windows

from processing.dipoles import candidates, emi_response, fit_multi, joint_positions
from processing.positioning import HMM_ORDERS, WINDOWS, correct, linear_predictive, lowpass
from processing.simulation import Terrain, realistic_survey

UTM_ORIGIN = (400000.0, 4200000.0)
SHIFT = (50000.0, 100000.0)
MM = 1e-3  # m


def run_lengths(valid):
    """Valid samples before (left) and after (right) each sample within its run: a loop."""
    n = len(valid)
    left, right = np.zeros(n, int), np.zeros(n, int)
    for i in range(1, n):
        left[i] = left[i - 1] + 1 if valid[i] and valid[i - 1] else 0
    for i in range(n - 2, -1, -1):
        right[i] = right[i + 1] + 1 if valid[i] and valid[i + 1] else 0
    return left, right


def reference_linear_predictive(x, k):
    """Section 3.1.2 by per-window polynomial fits (numpy.polynomial) on centred data.

    The fit at sample i uses the current and up to k previous samples of its run,
    with the origin at (i, x[i]): offsets of centimetres, whatever the coordinates.
    """
    x = np.asarray(x, float)
    valid = np.isfinite(x)
    left, _ = run_lengths(valid)
    npts = np.minimum(left, k) + 1
    out = np.where(valid, x, np.nan)
    for p in range(3, k + 2):
        idx = np.flatnonzero(valid & (npts == p))
        if idx.size == 0:
            continue
        m = np.arange(-p + 1, 1, dtype=float)
        centred = x[idx[None, :] + m[:, None].astype(int)] - x[idx]  # (p, windows)
        intercept = polynomial.polyfit(m, centred, 1)[0]  # the line at m = 0, the current fix
        out[idx] = x[idx] + intercept
    return out


def reference_lowpass(x, k, window):
    """Section 3.1.1 by an explicit tap loop on data centred on each output sample."""
    x = np.asarray(x, float)
    valid = np.isfinite(x)
    left, right = run_lengths(valid)
    half = np.minimum(np.minimum(left, right), k // 2)
    out = np.where(valid, x, np.nan)
    for h in range(1, k // 2 + 1):
        idx = np.flatnonzero(valid & (half == h))
        n = 2 * h + 1
        taps = {
            "rectangular": np.ones(n),
            "triangular": signal_windows.triang(n),
            "hamming": signal_windows.hamming(n),
        }[window]
        taps = taps / taps.sum()
        acc = np.zeros(idx.size)
        for j in range(n):  # one tap at a time
            acc += taps[j] * (x[idx + j - h] - x[idx])
        out[idx] = x[idx] + acc
    return out


def utm_series(n, seed=0, gaps=True):
    """A cart-like coordinate at UTM northings: 5 cm steps, turns, 1 cm noise, NaN gaps."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    x = UTM_ORIGIN[1] + 0.05 * t + 3.0 * np.sin(t / 500.0) + rng.normal(0, 0.01, n)
    if gaps:
        x[rng.choice(n, n // 500, replace=False)] = np.nan
        x[1000:1003] = np.nan
    return x


@pytest.mark.parametrize("order", [2, 6, 12])
def test_linear_predictive_equals_a_polyfit_reference_at_utm_scale(order):
    """Running sums of value x index cancel at UTM scale (15 cm off at 30k fixes): not used."""
    x = utm_series(40_000)
    ref = reference_linear_predictive(x, order)
    got = linear_predictive(x, order)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(x))
    assert np.nanmax(np.abs(got - ref)) < 1e-6  # m: rounding only, at any length


def test_linear_predictive_of_many_series_equals_each_series_alone():
    """The Monte Carlo studies filter (n, n_series) at once: the same numbers, column by column."""
    x = np.column_stack([utm_series(30_000, seed=s) for s in range(3)])
    got = linear_predictive(x, 6)
    for s in range(3):
        assert np.nanmax(np.abs(got[:, s] - reference_linear_predictive(x[:, s], 6))) < 1e-6


@pytest.mark.parametrize("window", WINDOWS)
def test_lowpass_equals_an_explicit_tap_loop_at_utm_scale(window):
    x = utm_series(40_000, seed=1)
    for order in (2, 6):
        got = lowpass(x, order, window)
        assert np.nanmax(np.abs(got - reference_lowpass(x, order, window))) < 1e-6


@pytest.fixture(scope="module")
def utm_survey():
    """About 30,000 fixes at UTM coordinates on rough ground, with attitude and elevation.

    A handful of rows carry no fix, so every method also runs across gaps.
    """
    rough = Terrain(grade_along=0.03, grade_across=0.04, undulation=0.04, wavelength=2.5)
    sim = realistic_survey(
        sigma2=1e-4,
        seed=3,
        n_passes=30,
        pass_length=50.0,
        azimuth=30.0,
        origin=UTM_ORIGIN,
        terrain=rough,
        attitude=True,
        antenna_height=1.2,
    )
    survey = sim.to_survey()
    lost = np.random.default_rng(0).choice(len(survey), 40, replace=False)
    fixes = survey.fixes.copy()
    fixes.loc[fixes.index[lost], ["easting", "northing"]] = np.nan
    fixes.loc[fixes.index[lost], "has_fix"] = False
    return dataclasses.replace(survey, fixes=fixes)


def moved(survey, d_east, d_north):
    fixes = survey.fixes.assign(
        easting=survey.fixes["easting"] + d_east, northing=survey.fixes["northing"] + d_north
    )
    return dataclasses.replace(survey, fixes=fixes)


def largest_gap(a, b, d_east=0.0, d_north=0.0):
    """Largest difference (m) between two corrections once ``b`` is moved back."""
    np.testing.assert_array_equal(np.isnan(a.easting), np.isnan(b.easting))
    return max(
        float(np.nanmax(np.abs(b.easting - d_east - a.easting))),
        float(np.nanmax(np.abs(b.northing - d_north - a.northing))),
    )


RUNS = [
    ("raw", {}),
    *[("lpf", {"window": w}) for w in WINDOWS],
    ("linear-predictive", {}),
    ("hmm", {}),
    ("smoother", {}),
    ("smoother", {"antenna_height": 1.2}),  # pitch from the elevation profile
    ("imu", {"antenna_height": 1.2}),
    ("auto", {"antenna_height": 1.2}),
]


@pytest.mark.parametrize(("method", "options"), RUNS, ids=[f"{m}-{o}" for m, o in RUNS])
def test_every_method_is_translation_equivariant_at_utm_scale(utm_survey, method, options):
    here = correct(utm_survey, method, **options)
    if options.get("antenna_height") and method == "smoother":
        assert "elevation profile" in here.parameters["tilt"]
    far = correct(moved(utm_survey, *SHIFT), method, **options)
    assert largest_gap(here, far, *SHIFT) < MM
    # the reference: the same method on the survey moved near (0, 0), then moved back
    local = correct(moved(utm_survey, -UTM_ORIGIN[0], -UTM_ORIGIN[1]), method, **options)
    assert largest_gap(here, local, -UTM_ORIGIN[0], -UTM_ORIGIN[1]) < MM
    if here.segment_id is not None:
        np.testing.assert_array_equal(here.segment_id, far.segment_id)
        np.testing.assert_array_equal(here.segment_id, local.segment_id)


def test_filters_through_correct_equal_their_references(utm_survey):
    ok = utm_survey.has_fix
    for coord in ("easting", "northing"):
        values = getattr(utm_survey, coord)[ok]
        lp = getattr(correct(utm_survey, "linear-predictive", order=6), coord)[ok]
        assert np.max(np.abs(lp - reference_linear_predictive(values, 6))) < 1e-6
        for window in WINDOWS:
            lpf = getattr(correct(utm_survey, "lpf", order=6, window=window), coord)[ok]
            assert np.max(np.abs(lpf - reference_lowpass(values, 6, window))) < 1e-6


def test_hmm_equals_a_low_pass_run_on_each_segment_alone(utm_survey):
    """The segment filter against brute force: each decoded segment filtered by itself."""
    c = correct(utm_survey, "hmm", window="hamming")
    ok = np.isfinite(c.easting)
    seg = c.segment_id[ok]
    states = c.motion_state[ok]
    assert len(np.unique(seg)) > 50  # passes, turns and detours, not one long segment
    for coord in ("easting", "northing"):
        values = getattr(utm_survey, coord)[ok]
        expected = np.empty_like(values)
        for s in np.unique(seg):
            member = seg == s
            order = HMM_ORDERS.get(states[member][0], 2)
            expected[member] = reference_lowpass(values[member], order, "hamming")
        assert np.max(np.abs(getattr(c, coord)[ok] - expected)) < 1e-6


def two_emi_targets():
    """Two EMI targets 0.9 m apart under a cart grid (coordinates relative to the site)."""
    rng = np.random.default_rng(1)
    e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.25), np.arange(-1.5, 1.51, 0.1))
    one = dict(m1=4.0, m2=30.0, axis_inclination=-30.0, axis_azimuth=70.0)
    data = emi_response(e, n, 0.4, target_easting=-0.4, target_northing=0.1, depth=0.5, **one)
    data += emi_response(e, n, 0.4, target_easting=0.45, target_northing=0.35, depth=0.7, **one)
    return e.ravel(), n.ravel(), data.ravel() + rng.normal(0, 0.02 * data.max(), data.size)


def positions(result, d_east=0.0, d_north=0.0):
    return np.array(
        [
            [d.parameters["target_easting"] - d_east, d.parameters["target_northing"] - d_north]
            + [d.parameters["depth"]]
            for d in result.dipoles
        ]
    )


def test_multi_dipole_fit_at_utm_coordinates_equals_the_fit_near_the_origin():
    """Relative step tolerances on UTM-sized positions stop every start after one step.

    The same two targets at (4e5, 4.2e6) come out as three dipoles; near (0, 0), as two.
    """
    e, n, data = two_emi_targets()
    near = fit_multi("emi", e, n, 0.4, data, max_dipoles=3)
    far = fit_multi("emi", e + UTM_ORIGIN[0], n + UTM_ORIGIN[1], 0.4, data, max_dipoles=3)
    assert far.n_dipoles == near.n_dipoles == 2
    np.testing.assert_allclose(positions(far, *UTM_ORIGIN), positions(near), atol=1e-6)


def test_dipole_position_search_is_translation_equivariant():
    e, n, data = two_emi_targets()
    up = np.full(e.size, 0.4)
    seeds = np.array([(-0.5, 0.3, 0.4), (0.1, 0.2, 0.5)])
    near = candidates("emi", e, n, up, data, (0.0, 0.0))[0]
    far = candidates("emi", e + UTM_ORIGIN[0], n + UTM_ORIGIN[1], up, data, UTM_ORIGIN)[0]
    np.testing.assert_allclose(far[:3] - [*UTM_ORIGIN, 0.0], near[:3], atol=1e-6)
    joint_near = np.asarray(joint_positions("emi", e, n, up, data, seeds)[0])
    moved_seeds = seeds + [*UTM_ORIGIN, 0.0]
    joint_far = np.asarray(
        joint_positions("emi", e + UTM_ORIGIN[0], n + UTM_ORIGIN[1], up, data, moved_seeds)[0]
    )
    np.testing.assert_allclose(joint_far - [*UTM_ORIGIN, 0.0], joint_near, atol=1e-6)
