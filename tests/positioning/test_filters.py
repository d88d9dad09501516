"""Filters against brute-force loops written straight from the report's definitions."""

import numpy as np
import pytest
from _helpers import brute_linear_predictive, brute_lowpass

from processing import SurveyError
from processing.positioning import WINDOWS, curvature, linear_predictive, lowpass, window_taps


@pytest.fixture
def noisy_track():
    rng = np.random.default_rng(42)
    t = np.arange(300) * 0.05
    x = np.cos(t) * 3 + rng.normal(scale=0.03, size=t.size)
    x[[40, 41, 150, 299]] = np.nan
    return x


@pytest.mark.parametrize("window", WINDOWS)
@pytest.mark.parametrize("order", [0, 2, 6, 12, 20])
def test_lowpass_matches_brute_force(noisy_track, window, order):
    np.testing.assert_allclose(
        lowpass(noisy_track, order, window),
        brute_lowpass(noisy_track, order, window),
        rtol=0,
        atol=1e-12,
    )


@pytest.mark.parametrize("order", [1, 2, 5, 6, 12, 20])
def test_linear_predictive_matches_brute_force(noisy_track, order):
    np.testing.assert_allclose(
        linear_predictive(noisy_track, order),
        brute_linear_predictive(noisy_track, order),
        rtol=0,
        atol=1e-9,
    )


def test_filters_are_columnwise_on_2d(noisy_track):
    stack = np.column_stack([noisy_track, noisy_track[::-1], 2 * noisy_track])
    for j in range(3):
        np.testing.assert_allclose(lowpass(stack, 6)[:, j], lowpass(stack[:, j], 6))
        np.testing.assert_allclose(
            linear_predictive(stack, 6)[:, j], linear_predictive(stack[:, j], 6)
        )


def test_windows_are_normalised_and_symmetric():
    for window in WINDOWS:
        for order in (2, 6, 20):
            w = window_taps(order, window)
            assert w.shape == (order + 1,)
            assert w.sum() == pytest.approx(1.0)
            np.testing.assert_allclose(w, w[::-1])
    # rectangular of order 6 is the plain 7-point average (report Fig. 7a)
    np.testing.assert_allclose(window_taps(6, "rectangular"), np.full(7, 1 / 7))


def test_lowpass_preserves_a_straight_line_exactly():
    # A symmetric normalised window reproduces any linear signal, ends included.
    x = 0.05 * np.arange(100) + 3.0
    for window in WINDOWS:
        np.testing.assert_allclose(lowpass(x, 10, window), x, atol=1e-12)


def test_linear_predictive_is_causal():
    rng = np.random.default_rng(1)
    x = rng.normal(size=60)
    y = x.copy()
    y[40:] += 100.0  # changing the future must not change the past
    np.testing.assert_array_equal(linear_predictive(x, 6)[:40], linear_predictive(y, 6)[:40])


def test_first_value_passes_through_linear_predictor():
    x = np.array([3.0, 7.0, 1.0, 9.0])
    assert linear_predictive(x, 6)[0] == 3.0


@pytest.mark.parametrize("bad", [3, -2, 2.5, True])
def test_bad_lowpass_order_is_a_clear_error(bad):
    with pytest.raises(SurveyError, match="order"):
        lowpass(np.zeros(10), bad)


def test_unknown_window_lists_the_choices():
    with pytest.raises(SurveyError, match="rectangular, triangular, hamming"):
        lowpass(np.zeros(10), 2, "kaiser")


def test_curvature_of_circle_and_line():
    t = np.linspace(0, 2 * np.pi, 1000)
    radius = 4.0
    k = curvature(radius * np.cos(t), radius * np.sin(t))
    np.testing.assert_allclose(k[2:-2], 1 / radius, rtol=1e-4)
    assert np.allclose(curvature(np.arange(10.0), 2 * np.arange(10.0)), 0)
