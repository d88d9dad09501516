"""Tests of process_survey and processing.anomalies' picking: lobe merging, fits with
uncertainties. The steps (grouping, dedupe, refit, settings) are in test_anomaly_steps.py;
benchmarks/bench_targets.py scores the fits on held-out surveys."""

import numpy as np
import pandas as pd

from processing.anomalies import background_level, grid, merge_lobes, noise_level, pick
from processing.dipoles import mag_anomaly
from processing.simulation import BuriedTarget, realistic_survey
from processing.workflow import process_survey

FIELD = (65.0, 2.0)


def run(sim):
    return process_survey(
        sim.to_survey(),
        emi_channel="EM61",
        emi_height=0.4,
        mag_channel="MAG",
        mag_height=0.3,
        field_inclination=FIELD[0],
        field_declination=FIELD[1],
    )


def hits(result, truth, kind, horizontal=0.25, vertical=0.15):
    """For each true target, whether a fit of ``kind`` lies within the tolerances."""
    fits = result.fits[result.fits["kind"] == kind]
    out = np.zeros(len(truth), bool)
    for i, t in enumerate(truth.itertuples()):
        if len(fits):
            d = np.hypot(
                fits.target_easting - t.target_easting, fits.target_northing - t.target_northing
            )
            dz = np.abs(fits.depth - t.depth)
            out[i] = bool(((d <= horizontal) & (dz <= vertical)).any())
    return out


def _cart_grid(values_of, noise=0.2, seed=0):
    along = np.arange(0, 8.0001, 0.05)
    e, n = np.meshgrid(along, np.arange(0, 4.0001, 0.5))
    rng = np.random.default_rng(seed)
    v = values_of(e.ravel(), n.ravel()) + rng.normal(scale=noise, size=e.size)
    return e.ravel(), n.ravel(), v, grid(e.ravel(), n.ravel(), v, spacing=0.1)


def test_dense_anomalies_are_all_picked():
    centres = [(1.0, 1.0), (2.2, 1.5), (3.4, 1.0), (4.6, 2.0), (5.8, 1.0), (7.0, 2.5), (2.0, 3.0)]

    def field(e, n):
        return sum(40.0 * np.exp(-((e - a) ** 2 + (n - b) ** 2) / 0.3) for a, b in centres)

    e, _, v, g = _cart_grid(field)
    peaks = pick(g, kind="emi", noise=noise_level(v))
    found = peaks[["easting", "northing"]].to_numpy()
    for c in centres:
        assert np.min(np.hypot(*(found - c).T)) < 0.3
    assert len(peaks) <= len(centres) + 1


def test_pure_noise_gives_no_picks():
    _, _, v, g = _cart_grid(lambda e, n: np.zeros_like(e), noise=0.2)
    assert len(pick(g, kind="emi", noise=noise_level(v))) <= 1
    assert len(pick(g)) <= 1  # noise from the grid itself


def test_background_level_ignores_dense_anomalies():
    rng = np.random.default_rng(3)
    v = np.concatenate([50000 + rng.normal(0, 0.05, 3000), 50000 + rng.uniform(2, 300, 4000)])
    level, sigma = background_level(v)
    assert abs(level - 50000) < 0.02 and sigma < 0.08


def test_magnetic_lobes_are_merged_into_one_pick():
    e, n = np.meshgrid(np.arange(0, 6.0001, 0.05), np.arange(0, 4.0001, 0.5))
    values = mag_anomaly(
        e,
        n,
        0.3,
        target_easting=3.0,
        target_northing=2.0,
        depth=0.6,
        moment=(0.0, 0.6, 0.0),
        field_inclination=65.0,
        field_declination=2.0,
    )
    g = grid(e.ravel(), n.ravel(), values.ravel(), spacing=0.1)
    raw = pick(g, absolute=True, threshold=1.0)
    assert (np.sign(raw.value) > 0).any() and (np.sign(raw.value) < 0).any()
    merged = pick(g, kind="mag", threshold=1.0)
    assert len(merged) == 1 and merged.n_lobes.iloc[0] == 2
    assert np.hypot(merged.easting.iloc[0] - 3.0, merged.northing.iloc[0] - 2.0) < 0.6


def test_merge_lobes_keeps_same_sign_neighbours_apart():
    p = pd.DataFrame(
        {
            "easting": [0.0, 0.8],
            "northing": [0.0, 0.0],
            "value": [10.0, 8.0],
            "row": [0, 0],
            "col": [0, 8],
        }
    )
    assert len(merge_lobes(p)) == 2


# ---------------------------------------------------------------------------------
# Fits
# ---------------------------------------------------------------------------------


def test_isolated_targets_are_fitted_with_uncertainties():
    targets = [
        BuriedTarget(2.0, 1.0, 0.6, 8.0, 40.0, 0.0, 330.0, 0.5),
        BuriedTarget(5.0, 1.5, 0.5, 5.0, 25.0, -45.0, 240.0, 0.3),
    ]
    sim = realistic_survey(
        sigma2=1e-5,
        seed=4,
        targets=targets,
        n_passes=6,
        pass_length=7.0,
        azimuth=20.0,
        origin=(500300.0, 4400700.0),
        field=FIELD,
    )
    result = run(sim)
    for kind in ("emi", "mag"):
        assert hits(result, sim.targets, kind).all(), kind
    fits = result.fits
    for name in ("target_easting", "target_northing", "depth"):
        sd = fits[f"{name}_sd"]
        assert np.isfinite(sd).all() and (sd > 0).all()
    assert {"anomaly_id", "reliable", "n_points", "coherence"} <= set(fits.columns)


def test_close_pair_and_deep_neighbour_are_each_fitted():
    # Two targets 0.8 m apart under one anomaly, and a deep one 1.6 m away whose
    # response reaches into their window: the group's joint fit splits the pair,
    # and the backfitting removes each group's model from the other's data.
    targets = [
        BuriedTarget(2.5, 1.0, 0.5, 6.0, 40.0, 0.0, 350.0, 0.4),
        BuriedTarget(3.3, 1.0, 0.6, 5.0, 30.0, -30.0, 260.0, 0.3),
        BuriedTarget(4.9, 1.5, 0.9, 8.0, 60.0, -60.0, 315.0, 0.8),
    ]
    sim = realistic_survey(
        sigma2=1e-5,
        seed=8,
        targets=targets,
        n_passes=8,  # the deep target's magnetic anomaly is 3 m across
        pass_length=7.0,
        azimuth=70.0,
        origin=(500600.0, 4400200.0),
        field=FIELD,
    )
    result = run(sim)
    assert hits(result, sim.targets, "mag").all()
    # the weaker member of the EMI pair needs the joint position search of the
    # close fits (within the group it ends 0.3-0.5 m off)
    assert hits(result, sim.targets, "emi").all()


def test_fits_count_the_position_error_the_correction_leaves():
    """Noisy, wandering GPS heights leave a tilt error the correction estimates
    (``position_error_m``); the fits' data errors take it when above the default, and the
    run records what it used."""
    from processing.anomalies import AnomalySettings
    from processing.simulation import Terrain

    sim = realistic_survey(
        sigma2=1e-4,
        seed=2,
        n_passes=5,
        pass_length=6.0,
        antenna_height=1.2,
        terrain=Terrain(grade_across=0.06, undulation=0.04, wavelength=2.5),
        elevation_sigma2=4e-4,
        elevation_wander=(0.02, 120.0),
        targets=[BuriedTarget(3.0, 1.0, 0.5, 6.0, 30.0, 0.0, 0.0, 0.3)],
        field=FIELD,
    )
    result = process_survey(
        sim.to_survey(), emi_channel="EM61", emi_height=0.4, antenna_height=1.2, lag=0.0
    )
    estimate = result.correction.parameters["position_error_m"]
    default = AnomalySettings()
    assert estimate > default.emi_position_error
    assert result.parameters["emi_position_error"] == estimate
    assert result.parameters["mag_position_error"] == max(estimate, default.mag_position_error)
