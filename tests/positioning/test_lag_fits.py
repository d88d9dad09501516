"""The lag from the fitted dipoles' residuals, against the injected truth and a brute force.

A lag > 0 is a late receiver (docs/conventions.md, "Time"): the reading taken at t sits at
the logged track's t + lag. Here the logged track lags the sensor by ``lag`` along each
pass's direction of travel.
"""

import numpy as np
import pytest

from processing.dipoles import emi_response, fit_emi, fit_mag, mag_anomaly
from processing.positioning import FittedChannel, estimate_lag, estimate_lag_from_fits

SPEED, RATE, SPACING, LENGTH, N_PASSES = 0.8, 10.0, 0.5, 10.0, 6
FIELD = dict(field_inclination=65.0, field_declination=2.0)


def passes(lag, both_ways=True):
    """Boustrophedon passes north-south: true east/north, logged north, time, line."""
    east, north, time, line, logged = [], [], [], [], []
    t0 = 0.0
    for p in range(N_PASSES):
        n = int(LENGTH / SPEED * RATE)
        along = np.arange(n) * SPEED / RATE
        sign = -1.0 if (both_ways and p % 2) else 1.0
        if sign < 0:
            along = along[::-1]
        east.append(np.full(n, p * SPACING))
        north.append(along)
        # the fix logged with the reading of time t is the antenna's at t - lag
        logged.append(along - sign * SPEED * lag)
        time.append(t0 + np.arange(n) / RATE)
        line.append(np.full(n, p))
        t0 += n / RATE + 5.0
    return tuple(map(np.concatenate, (east, north, logged, time, line)))


def random_target(rng):
    """An inclined EMI target and a magnetic dipole at the same place (report's ranges)."""
    place = dict(
        target_easting=rng.uniform(0.9, 1.6),
        target_northing=rng.uniform(3.5, 6.5),
        depth=rng.uniform(0.3, 0.9),
    )
    m1 = rng.uniform(3, 10)
    emi = dict(place, m1=m1, m2=m1 * rng.uniform(2, 10))
    emi.update(axis_inclination=rng.uniform(-80, 80), axis_azimuth=rng.uniform(0, 360))
    moment = rng.normal(size=3)
    return emi, dict(place, moment=moment * rng.uniform(0.1, 1) / np.linalg.norm(moment))


def channel(kind, target, lag, rng, both_ways=True):
    """One channel's readings at the true places, its fit at the logged ones."""
    east, north, logged, time, line = passes(lag, both_ways)
    if kind == "emi":
        values = emi_response(east, north, 0.4, **target)
    else:
        values = mag_anomaly(east, north, 0.3, **target, **FIELD)
    noise = 2e-3 * np.abs(values).max()
    data = values + rng.normal(0, noise, values.size)
    near = np.hypot(east - target["target_easting"], logged - target["target_northing"]) < 1.2
    if kind == "emi":
        fit = fit_emi(east[near], logged[near], 0.4, data[near], seed=1)
    else:
        fit = fit_mag(east[near], logged[near], 0.3, data[near], seed=1, **FIELD)
    height = 0.4 if kind == "emi" else 0.3
    sd = np.full(data.size, noise)
    fitted = FittedChannel(kind, data, sd, height, (fit,), 1.2, east, logged)
    return fitted, time, line, data


@pytest.mark.parametrize("kind", ["emi", "mag"])
def test_no_lag_reads_as_none_where_the_peaks_read_one(kind):
    rng = np.random.default_rng(7)
    fits_err, peak_err = [], []
    for _ in range(8):
        target = random_target(rng)[0 if kind == "emi" else 1]
        fitted, time, line, data = channel(kind, target, 0.0, rng)
        est = estimate_lag_from_fits(time, [fitted], segment=line)
        assert est.estimated and est.method == "dipole fits"
        low, high = est.interval
        assert low <= est.lag <= high
        fits_err.append(est.lag)
        peaks = estimate_lag(time, fitted.easting, fitted.northing, data, segment=line)
        peak_err.append(peaks.lag)
    fits_err, peak_err = np.abs(fits_err), np.abs(peak_err)
    # one target's peaks drift along track in a curve across passes: ±0.03 s of false lag
    assert fits_err.max() < 0.003, fits_err
    assert np.nanmax(peak_err) > 5 * fits_err.max()


@pytest.mark.parametrize("kind", ["emi", "mag"])
def test_an_injected_lag_is_recovered_and_matches_a_brute_force_refit(kind):
    rng = np.random.default_rng(11)
    target = random_target(rng)[0 if kind == "emi" else 1]
    lag = 0.06
    fitted, time, line, data = channel(kind, target, lag, rng)
    est = estimate_lag_from_fits(time, [fitted], segment=line)
    assert est.significant
    assert est.lag == pytest.approx(lag, abs=0.012)
    # brute force: re-time the logged track by each lag, refit, and take the best misfit
    east, _, logged, _, _ = passes(lag)
    lags = np.arange(0.0, 0.121, 0.01)
    cost = []
    for c in lags:
        north = logged + np.where(line % 2 == 1, -1.0, 1.0) * SPEED * c
        near = np.hypot(east - target["target_easting"], north - target["target_northing"]) < 1.2
        fit = (fit_emi if kind == "emi" else _fit_mag)(
            east[near], north[near], fitted.height, data[near], seed=1
        )
        cost.append(np.sum((fit.predict(east[near], north[near], fitted.height) - data[near]) ** 2))
    best = lags[int(np.argmin(cost))]
    assert abs(est.lag - best) <= 0.015


def _fit_mag(*args, **kwargs):
    return fit_mag(*args, **kwargs, **FIELD)


@pytest.mark.parametrize("kind", ["emi", "mag"])
def test_refitting_with_the_estimate_converges_to_the_truth(kind):
    # from a first lag 0.04 s off, as the herringbone of peaks leaves it (from much further
    # off, a fit can settle on another dipole whose misfit has its own minimum in the lag)
    rng = np.random.default_rng(5)
    lag, fit_one = 0.1, fit_emi if kind == "emi" else _fit_mag
    for _ in range(3):
        target = random_target(rng)[0 if kind == "emi" else 1]
        fitted, time, line, data = channel(kind, target, lag, rng)
        total, step = 0.06, None
        for _ in range(3):
            east, _, logged, _, _ = passes(lag)
            north = logged + np.where(line % 2 == 1, -1.0, 1.0) * SPEED * total
            near = np.hypot(east - target["target_easting"], north - target["target_northing"])
            near = near < 1.2
            fit = fit_one(east[near], north[near], fitted.height, data[near], seed=1)
            fitted = FittedChannel(kind, data, fitted.sd, fitted.height, (fit,), 1.2, east, north)
            step = estimate_lag_from_fits(time, [fitted], segment=line).lag
            total += step
        assert total == pytest.approx(lag, abs=0.002)
        assert abs(step) < 1e-3


def test_passes_one_way_only_hold_no_lag():
    rng = np.random.default_rng(3)
    fitted, time, line, _ = channel("emi", random_target(rng)[0], 0.0, rng, both_ways=False)
    est = estimate_lag_from_fits(time, [fitted], segment=line)
    assert not est.estimated
    assert "both directions" in est.reason


def test_no_fits_give_a_reason():
    est = estimate_lag_from_fits(np.arange(5.0), [])
    assert not est.estimated and "no fitted dipole" in est.reason
