"""The anomaly fits at scale: k-d tree look-ups against brute force, and fits that do not
depend on how many workers fit the groups, nor on whether a Dask cluster does."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from processing.anomalies import (
    AnomalySettings,
    FixTree,
    fit_anomalies,
    grid,
    join_picks,
    model_near,
    sweep_layers,
    window,
)
from processing.dipoles import EMI_PARAMETERS, DipoleFit, emi_response
from processing.errors import ValueRangeError

HEIGHT = 0.4
ORIGIN = (500000.0, 4400000.0)
BIN = Path(sys.executable).parent


def _scattered(rng, n=20000, size=60.0):
    """Random fixes at UTM-sized coordinates, a few unusable, some on a lattice (ties)."""
    e = ORIGIN[0] + rng.uniform(0, size, n)
    nn = ORIGIN[1] + rng.uniform(0, size, n)
    # a lattice of exact quarter metres: distances equal to the radius happen
    e[:2000] = ORIGIN[0] + 0.25 * rng.integers(0, 4 * size, 2000)
    nn[:2000] = ORIGIN[1] + 0.25 * rng.integers(0, 4 * size, 2000)
    ok = rng.random(n) > 0.05
    return e, nn, ok


def _fit(easting, northing, depth=0.5, m1=5.0):
    values = (easting, northing, depth, m1, 2.0 * m1, 0.0, 90.0)
    parameters = dict(zip(EMI_PARAMETERS, values, strict=True))
    return DipoleFit(
        "emi",
        parameters,
        dict.fromkeys(parameters, 0.01),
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


def test_windows_are_those_of_the_distance_to_every_fix():
    rng = np.random.default_rng(7)
    e, n, ok = _scattered(rng)
    tree = FixTree(e, n, ok)
    for _ in range(200):
        k = rng.integers(1, 5)
        centres = np.column_stack(
            [ORIGIN[0] + 0.25 * rng.integers(0, 240, k), ORIGIN[1] + rng.uniform(0, 60, k)]
        )
        radius = float(rng.choice([0.5, 1.0, 1.25, rng.uniform(0.1, 3.0)]))
        fast = window(e, n, ok, centres, radius, tree)
        assert np.array_equal(fast, window(e, n, ok, centres, radius))
    assert window(e, n, ok, [], 1.0, tree).size == 0


def test_the_model_near_a_window_is_that_of_every_fit_to_the_last_bit():
    rng = np.random.default_rng(8)
    e, n, ok = _scattered(rng)
    tree = FixTree(e, n, ok)
    fits = [
        _fit(*p)
        for p in zip(
            rng.uniform(e.min(), e.max(), 60), rng.uniform(n.min(), n.max(), 60), strict=True
        )
    ]
    for centre in rng.uniform(0, 60, (20, 2)) + ORIGIN:
        index = window(e, n, ok, [centre], 2.0, tree)
        fast = model_near(fits, e, n, HEIGHT, index, 1.5, tree)
        assert np.array_equal(fast, model_near(fits, e, n, HEIGHT, index, 1.5))
    everything = tree.usable
    fast = model_near(fits, e, n, HEIGHT, everything, 1.5, tree)
    assert np.array_equal(fast, model_near(fits, e, n, HEIGHT, everything, 1.5))
    assert np.count_nonzero(fast) > 1000


def _join_brute_force(found, more, distance, fresh):
    """The residual picks' groups as the loop over every old pick decided them."""
    out = fresh.copy()
    pe, pn = found.easting.to_numpy(float), found.northing.to_numpy(float)
    for k, (e0, n0) in enumerate(zip(more.easting, more.northing, strict=True)):
        gap = np.hypot(pe - e0, pn - n0)
        if gap.size and gap.min() < distance:
            out[k] = int(found.group_id.iloc[int(np.argmin(gap))])
    return out


def test_residual_picks_join_the_groups_the_brute_force_loop_chose():
    rng = np.random.default_rng(9)
    found = pd.DataFrame(
        {
            "easting": 0.5 * rng.integers(0, 200, 400),
            "northing": rng.uniform(0, 100, 400),
            "group_id": rng.integers(0, 150, 400),
        }
    )
    more = pd.DataFrame(
        {"easting": 0.5 * rng.integers(0, 200, 300), "northing": rng.uniform(0, 100, 300)}
    )
    for distance in (0.5, 1.0, 2.5):
        joined = join_picks(found, more, distance)
        fresh = join_picks(found.iloc[:0].assign(group_id=[]), more, distance)
        fresh = fresh + int(found.group_id.max()) + 1
        assert np.array_equal(joined, _join_brute_force(found, more, distance, fresh))
        assert (joined <= found.group_id.max()).any() and (joined > found.group_id.max()).any()


TARGETS = [  # seven groups, one of them a close pair; deep ones reach past their windows
    (1.0, 1.0, 0.5, 6.0),
    (3.5, 1.2, 0.8, 8.0),
    (6.0, 0.8, 0.4, 4.0),
    (1.5, 3.2, 0.6, 5.0),
    (4.2, 3.0, 0.5, 6.0),
    (4.85, 3.3, 0.55, 3.0),
    (7.0, 3.0, 1.0, 9.0),
]


@pytest.fixture(scope="module")
def channel():
    """An EMI channel over the targets: passes 0.25 m apart, 5 cm along track, noise."""
    e, n = np.meshgrid(np.arange(0, 8.001, 0.05), np.arange(0, 4.001, 0.25))
    e, n = e.ravel() + ORIGIN[0], n.ravel() + ORIGIN[1]
    data = np.zeros(e.size)
    for a, b, depth, m1 in TARGETS:
        parameters = _fit(ORIGIN[0] + a, ORIGIN[1] + b, depth, m1).parameters
        data += emi_response(e, n, HEIGHT, **parameters)
    rng = np.random.default_rng(3)
    data += rng.normal(0, 0.05, e.size)
    data[::97] = np.nan  # unusable readings
    keep = np.isfinite(data)
    g = grid(e[keep], n[keep], data[keep], spacing=0.1)
    return e, n, data, g


def _fits(channel, **where):
    e, n, data, g = channel
    fitted = fit_anomalies(
        "emi", "EM", e, n, data, 0.05, g, height=HEIGHT, settings=AnomalySettings(), **where
    )
    return fitted.fits.select_dtypes("number").to_numpy(float), fitted


@pytest.fixture(scope="module")
def one_worker(channel):
    return _fits(channel, workers=1)


@pytest.mark.slow
def test_fits_are_the_same_with_one_and_with_two_workers(channel, one_worker):
    serial, fitted = one_worker
    two, _ = _fits(channel, workers=2)
    assert serial.shape == two.shape and serial.shape[0] >= 6
    np.testing.assert_allclose(two, serial, rtol=1e-9, atol=1e-9)
    # and the fits found the targets (within the acceptance's 0.25 m)
    found = fitted.fits[["target_easting", "target_northing"]].to_numpy() - ORIGIN
    for a, b, _, _ in TARGETS:
        assert np.min(np.hypot(*(found - (a, b)).T)) < 0.25


def test_progress_counts_the_groups_fitted(channel):
    e, n, data, g = channel
    seen = []
    settings = AnomalySettings(sweeps=1, residual_rounds=0)
    fit_anomalies(
        "emi", "EM", e, n, data, 0.05, g, height=HEIGHT, settings=settings,
        progress=lambda fraction, message: seen.append((fraction, message)), workers=2,
    )  # fmt: skip
    counted = [m for _, m in seen if "groups fitted" in m]
    groups = int(seen[0][1].split(" in ")[1].split()[0])
    assert groups >= 5
    assert counted[:groups] == [f"EM: {k} of {groups} groups fitted" for k in range(1, groups + 1)]
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0


def test_workers_must_be_a_whole_number_of_one_or_more(channel):
    e, n, data, g = channel
    for bad in (0, 1.5, "two"):
        with pytest.raises(ValueRangeError, match="workers"):
            fit_anomalies("emi", "EM", e, n, data, 0.05, g, height=HEIGHT, workers=bad)


@pytest.mark.slow
def test_fits_are_the_same_on_a_dask_cluster(channel, one_worker, cluster):
    serial, _ = one_worker
    remote, _ = _fits(channel, scheduler=cluster)
    np.testing.assert_allclose(remote, serial, rtol=1e-9, atol=1e-9)


def _blas_threads():
    from threadpoolctl import threadpool_info

    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def test_groups_are_fitted_with_one_blas_thread_and_the_limit_is_lifted_after():
    # OpenBLAS rounds long products by its thread count: one thread, with 1 or N workers
    from threadpoolctl import threadpool_limits

    from processing.anomalies import GroupMap

    if not _blas_threads():
        pytest.skip("no BLAS that threadpoolctl controls")
    with threadpool_limits(limits=2, user_api="blas"):
        for workers in (1, 2):
            with GroupMap(workers=workers) as groups:
                seen = groups.map(lambda _: _blas_threads(), [0, 1, 2])
            assert all(set(threads) == {1} for threads in seen), (workers, seen)
            assert set(_blas_threads()) == {2}  # the caller's limit again


def _survey_of_both_channels():
    """A cart survey over 8 random targets, with an EMI and a magnetic channel."""
    from processing.simulation import BuriedTarget, realistic_survey

    rng = np.random.default_rng(23)
    targets = []
    while len(targets) < 8:
        a, c = rng.uniform(1.0, 7.0), rng.uniform(0.3, 3.2)
        if all(np.hypot(a - t.along, c - t.across) >= 1.5 for t in targets):
            m1 = rng.uniform(3, 10)
            targets.append(
                BuriedTarget(
                    a, c, rng.uniform(0.3, 0.9), m1, min(m1 * rng.uniform(2, 10), 100.0),
                    rng.uniform(-90, 90), rng.uniform(0, 360), rng.uniform(0.1, 1.0),
                )
            )  # fmt: skip
    sim = realistic_survey(
        sigma2=1e-4, seed=23, targets=targets, n_passes=8, pass_length=8.0, azimuth=33.0,
        origin=(600000.0, 4500000.0), field=(65.0, 2.0), antenna_height=1.2,
    )  # fmt: skip
    return sim.to_survey()


@pytest.mark.slow
def test_process_survey_fits_both_channels_alike_with_one_and_with_two_workers():
    from processing.workflow import process_survey

    survey = _survey_of_both_channels()
    options = dict(
        emi_channel="EM61", emi_height=0.4, mag_channel="MAG", mag_height=0.3,
        field_inclination=65.0, field_declination=2.0, antenna_height=1.2, lag=0.0,
    )  # fmt: skip
    one = process_survey(survey, workers=1, **options).fits
    two = process_survey(survey, workers=2, **options).fits
    assert set(one.kind) == {"emi", "mag"} and len(one) >= 8
    a, b = (f.select_dtypes("number").to_numpy(float) for f in (one, two))
    # NaN where a column does not apply to a row's kind: a bare np.allclose calls the table
    # unequal even to itself, which is how the benchmark once reported a difference
    assert np.isnan(a).any() and not np.allclose(a, a)
    assert np.array_equal(a, b, equal_nan=True)  # bit for bit
    assert one.drop(columns=one.select_dtypes("number").columns).equals(
        two.drop(columns=two.select_dtypes("number").columns)
    )


def test_process_survey_refuses_bad_workers_before_any_work():
    from processing.simulation import BuriedTarget, realistic_survey
    from processing.workflow import process_survey

    target = BuriedTarget(1.5, 0.25, 0.5, 5.0, 20.0, 0.0, 90.0, 0.3)
    survey = realistic_survey(n_passes=2, pass_length=3.0, seed=1, targets=[target]).to_survey()
    with pytest.raises(ValueRangeError, match="workers"):
        process_survey(survey, emi_channel="EM61", workers=0)


def test_sweep_layers_order_every_pair_that_can_touch_as_their_group_ids():
    rng = np.random.default_rng(11)
    ids = list(range(300))
    picks = {g: rng.uniform(0, 80, (rng.integers(1, 4), 2)) for g in ids}
    seeds = {g: picks[g] + rng.normal(0, 0.3, picks[g].shape) for g in ids}
    layers = sweep_layers(ids, seeds, picks, 6.0)
    layer_of = {g: k for k, layer in enumerate(layers) for g in layer}
    assert sorted(layer_of) == ids and all(layer == sorted(layer) for layer in layers)
    touching = 0
    for g in ids:
        for h in ids[:g]:
            gaps = [np.hypot(*(a[:, None, :] - b[None, :, :]).T).min()
                    for a, b in ((seeds[g], picks[h]), (seeds[h], picks[g]))]  # fmt: skip
            if min(gaps) <= 6.0:  # h before g, in an earlier layer
                touching += 1
                assert layer_of[h] < layer_of[g]
    assert touching > 100 and len(layers) < len(ids) / 4  # most groups share a layer


def test_cli_refuses_zero_workers_with_one_message(tmp_path):
    from processing.simulation import BuriedTarget, realistic_survey

    target = BuriedTarget(1.5, 0.25, 0.5, 5.0, 20.0, 0.0, 90.0, 0.3)
    path = tmp_path / "s.csv"
    realistic_survey(n_passes=2, pass_length=3.0, seed=1, targets=[target]).data.to_csv(path)
    command = [sys.executable, "-m", "processing.cli", "process", str(path), "--emi-channel"]
    run = subprocess.run(
        [*command, "EM61", "--workers", "0", "--out", str(tmp_path / "o.gpkg")],
        capture_output=True,
        text=True,
        env={**os.environ, "TQDM_DISABLE": "1"},
    )
    assert run.returncode == 2, run.stderr
    assert "workers" in run.stderr and "Traceback" not in run.stderr
    assert not (tmp_path / "o.gpkg").exists()
