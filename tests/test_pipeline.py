"""Tests of processing.workflow._pipeline and processing.anomalies._targets: picking, lobe merging,
fits with uncertainties. benchmarks/bench_targets.py scores the fits on held-out surveys."""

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


# ---- grouping and dedupe -------------------------------------------------------------


def _groups_brute_force(easting, northing, radius):
    """The O(n²) union loop the grouping replaced: the reference partition."""
    n = len(easting)
    group = np.arange(n)
    for i in range(n):
        for j in range(i + 1, n):
            if np.hypot(easting[i] - easting[j], northing[i] - northing[j]) < 2 * radius:
                group[group == group[j]] = group[i]
    return group


def _partition(labels):
    return {frozenset(np.flatnonzero(labels == g).tolist()) for g in np.unique(labels)}


def test_groups_are_the_brute_force_partition():
    from processing.workflow._pipeline import _groups

    rng = np.random.default_rng(4)
    for trial in range(40):
        n = int(rng.integers(0, 60))
        east = 500000.0 + rng.uniform(0, 10, n)
        north = 4400000.0 + rng.uniform(0, 6, n)
        if trial % 4 == 0 and n > 1:  # ties: points exactly 2 radius apart stay apart
            east[1], north[1] = east[0] + 1.0, north[0]
        radius = float(rng.uniform(0.1, 1.0)) if trial % 4 else 0.5
        labels = _groups(east, north, radius)
        assert labels.shape == (n,)
        assert _partition(labels) == _partition(_groups_brute_force(east, north, radius))
        # numbered 0, 1, ... in the order of each group's first pick
        first = [int(labels[k]) for k in sorted(np.unique(labels, return_index=True)[1])]
        assert first == list(range(len(first)))


def _emi_fit(easting, northing, depth, m1):
    """A DipoleFit of an EMI target at the given position (m) and strength (mV·m⁶)."""
    from processing.dipoles import DipoleFit

    parameters = dict(
        target_easting=easting,
        target_northing=northing,
        depth=depth,
        m1=m1,
        m2=2.0 * m1,
        axis_inclination=0.0,
        axis_azimuth=90.0,
    )
    return DipoleFit(
        "emi",
        parameters,
        {name: 0.01 for name in parameters},
        np.eye(len(parameters)),
        tuple(parameters),
        misfit=0.1,
        coherence=0.95,
        n_points=100,
        m2_m1=2.0,
        converged=True,
        n_starts=1,
        cost=1.0,
    )


def test_dedupe_keeps_the_stronger_of_two_close_fits_in_order():
    from processing.workflow._pipeline import DEDUPE_DISTANCE, _dedupe

    weak, strong = _emi_fit(10.0, 5.0, 0.5, 2.0), _emi_fit(10.2, 5.0, 0.5, 8.0)
    far = _emi_fit(12.0, 5.0, 0.5, 1.0)
    assert 0.2 < DEDUPE_DISTANCE
    assert _dedupe([weak, strong, far], 0.4) == [strong, far]
    # a deeper dipole of the same moment gives less signal: the shallow one is the target
    shallow, deep = _emi_fit(10.0, 5.0, 0.3, 5.0), _emi_fit(10.1, 5.1, 0.9, 5.0)
    assert _dedupe([deep, shallow], 0.4) == [shallow]


def test_dedupe_keeps_fits_farther_apart_than_its_distance():
    from processing.workflow._pipeline import _dedupe

    fits = [_emi_fit(0.0, 0.0, 0.5, 5.0), _emi_fit(0.4, 0.0, 0.5, 9.0)]
    assert _dedupe(fits, 0.4, distance=0.3) == fits
    assert _dedupe(fits, 0.4, distance=0.5) == [fits[1]]
    assert _dedupe([], 0.4) == []


def test_dedupe_is_greedy_from_the_strongest():
    # A chain strong - middle - weak, 0.25 m steps: the middle is within 0.3 m of the
    # strong fit and goes; the weak one is 0.5 m from it, and the dropped middle
    # removes nothing, so it stays.
    from processing.workflow._pipeline import _dedupe

    strong, middle, weak = (_emi_fit(0.25 * k, 0.0, 0.5, m) for k, m in enumerate((9, 5, 2)))
    assert _dedupe([weak, middle, strong], 0.4, distance=0.3) == [weak, strong]
