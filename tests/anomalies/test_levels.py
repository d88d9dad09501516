"""The background level: running along each line and each sensor of an array, and the pick noise.

Checked against the simulated truth (the drift and offsets put in), and end to end on a
simulated EM61-MK2 verification strip (:func:`processing.simulation.verification_strip`).
"""

import numpy as np
import pandas as pd
import pytest

from processing import Survey, read_survey
from processing.anomalies import (
    level_groups,
    level_window,
    levelled_readings,
    remove_level,
    running_level,
)
from processing.simulation import STRIP_HEIGHT, verification_strip
from processing.workflow import process_survey


def _profile(rng, n=3000, step=0.1):
    """A line's readings: drift (mV), three anomalies, white noise; and the drift alone."""
    x = np.arange(n) * step
    drift = 6.0 * np.sin(2 * np.pi * x / 150.0) + 0.02 * x
    bumps = sum(a * np.exp(-((x - c) ** 2) / 0.3) for a, c in ((80, 40), (15, 120), (40, 220)))
    return x, drift + bumps + rng.normal(0.0, 0.2, n), drift


def test_running_level_follows_a_drift_under_anomalies_a_constant_level_does_not():
    rng = np.random.default_rng(3)
    x, values, drift = _profile(rng)
    window = level_window(x, np.zeros(x.size), 15.0)
    inside = (x > 10) & (x < x[-1] - 10)  # a running median's ends lag a slope
    running = values - running_level(values, window)
    constant = remove_level(values)
    background = values - drift
    assert np.abs((running - background)[inside]).max() < 0.5
    assert np.abs((constant - background)[inside]).max() > 4.0
    # under each anomaly the level stays on the drift: the anomalies keep their peaks
    for centre, amplitude in ((40, 80), (120, 15), (220, 40)):
        at = np.argmin(np.abs(x - centre))
        assert running[at] == pytest.approx(amplitude, abs=0.8)


def test_level_window_counts_readings_over_the_length_at_the_median_step():
    e = np.r_[np.arange(0.0, 30.0, 0.12), np.arange(0.0, 30.0, 0.12)]
    n = np.r_[np.zeros(250), np.full(250, 50.0)]
    groups = np.repeat(["a", "b"], 250)
    assert level_window(e, n, 15.0, groups) == 125  # 15 / 0.12, odd
    assert level_window(e, n, 0.1) == 5  # never fewer than 5
    assert level_window(np.full(5, np.nan), np.full(5, np.nan), 15.0) is None


def _array_survey(rng, offsets, n=2000):
    """Two sensors of one line with their own background offsets (mV) and a shared drift."""
    x = np.arange(n) * 0.1
    rows = []
    for sensor, offset in offsets.items():
        y = 0.6 * float(sensor)
        values = offset + 0.03 * x + rng.normal(0.0, 0.2, n)
        values += 50.0 * np.exp(-((x - 70.0) ** 2 + y**2) / 0.3)
        rows.append(pd.DataFrame({"easting": x, "northing": y, "line": "L1", "sensor": sensor,
                                  "EM": values, "drift": offset + 0.03 * x}))  # fmt: skip
    table = pd.concat(rows, ignore_index=True)
    fixes = table[["easting", "northing", "line", "sensor"]].assign(has_fix=True)
    return Survey(fixes, table=table[["EM"]], crs="EPSG:32616"), table


def test_each_sensor_of_an_array_is_levelled_on_its_own():
    rng = np.random.default_rng(5)
    survey, table = _array_survey(rng, {"0": -7.0, "1": -3.0})
    assert level_groups(survey).tolist()[:1] == ["L1|0"]
    clean, _ = levelled_readings(survey, survey.easting, survey.northing, "EM")
    for sensor in ("0", "1"):
        quiet = (table.sensor == sensor).to_numpy() & (np.abs(table.easting - 70.0) > 3)
        assert np.median(clean[quiet]) == pytest.approx(0.0, abs=0.1)
    # one survey-wide level (as before) leaves each sensor ±2 mV off, and its drift
    old = remove_level(table.EM.to_numpy())
    assert abs(np.median(old[(table.sensor == "0").to_numpy()])) > 1.5


def test_the_noise_stays_the_instruments_over_dense_anomalies():
    """Anomalies covering most of a short survey: the levelled data's spread there is
    theirs (tens of times the noise), so the noise is taken from second differences only."""
    rng = np.random.default_rng(8)
    x = np.arange(1200) * 0.05  # 60 m of readings, an anomaly every 2 m
    values = sum(30.0 * np.exp(-((x - c) ** 2) / 0.5) for c in np.arange(1.0, 60, 2.0))
    values = values + rng.normal(0.0, 0.2, x.size)
    fixes = pd.DataFrame({"easting": x, "northing": 0.0, "has_fix": True})
    survey = Survey(fixes, table=pd.DataFrame({"EM": values}), crs="EPSG:32616")
    clean, noise = levelled_readings(survey, survey.easting, survey.northing, "EM")
    assert noise == pytest.approx(0.2, rel=0.25)
    assert np.std(clean) > 20 * noise  # what a spread-based noise would have taken


@pytest.mark.slow
def test_a_simulated_verification_strip_fits_every_seed_the_array_passes_over(tmp_path):
    """Issue 16's strip acceptance on one simulated strip (development seed 7).

    With one level for the whole array, three of the six seeds the array passes within
    0.15 m of had no fit within 0.25 m (0.36 m off, split in two dipoles, dropped at the
    shallowest depth); with each sensor's running level, the effective-size BIC and
    strong shallow fits kept, one (split in two) stays off.
    """
    strip = verification_strip(7)
    strip.data.to_csv(tmp_path / "strip.csv", index=False)
    survey = read_survey(tmp_path / "strip.csv", crs="EPSG:32616")  # split by line suffix
    result = process_survey(survey, emi_channel="Ch1", emi_height=STRIP_HEIGHT)
    fits = result.fits
    passed = strip.items[strip.items.pass_distance <= 0.15]
    assert len(passed) >= 4
    miss = np.hypot(
        passed.easting.to_numpy()[:, None] - fits.target_easting.to_numpy()[None],
        passed.northing.to_numpy()[:, None] - fits.target_northing.to_numpy()[None],
    ).min(axis=1)
    assert np.mean(miss <= 0.25) >= 0.8, miss.round(2)
    # the drift is not fitted as targets: every fit lies by a seed
    nearest_seed = np.hypot(
        fits.target_easting.to_numpy()[:, None] - strip.items.easting.to_numpy()[None],
        fits.target_northing.to_numpy()[:, None] - strip.items.northing.to_numpy()[None],
    ).min(axis=1)
    assert nearest_seed.max() < 1.0, nearest_seed.round(2)


def test_a_line_shorter_than_the_window_takes_its_own_median():
    """Fewer readings than a quarter window (a short line, a few gates' rows): the level is
    the line's median, not NaN (it raised numpy's All-NaN warning inside the fits)."""
    values = np.r_[np.arange(60.0), np.nan]
    level = running_level(values, 301)
    assert np.all(level == 29.5)
    clean = remove_level(values, line=np.zeros(values.size), window=301)
    assert clean[0] == -29.5 and np.isnan(clean[-1])
