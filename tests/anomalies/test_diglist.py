"""The dig list: the 95 % radius, EMI-magnetic matching, ranking, ids, and the position error's
propagation checked against brute-force refits and against the simulator's truth."""

import numpy as np
import pandas as pd
import pytest

from processing.anomalies import (
    MATCH_FLOOR,
    PositionErrorModel,
    dig_list,
    fits_table,
    match_fits,
    radius_95,
    target_covariance,
)
from processing.dipoles import emi_response, fit_emi, fit_mag, fit_seeded, mag_anomaly
from processing.positioning import FittedChannel
from processing.simulation import BuriedTarget, realistic_survey
from processing.workflow import process_survey


@pytest.mark.parametrize(
    "cov",
    [
        np.eye(2) * 0.01,
        np.diag([0.04, 0.01]),
        np.array([[0.02, 0.015], [0.015, 0.03]]),
        np.diag([1e-4, 1e-10]),
    ],
)
def test_radius_95_holds_95_percent_of_numpy_samples(cov):
    rng = np.random.default_rng(7)
    x = rng.multivariate_normal([0.0, 0.0], cov, 400_000)
    r = radius_95(cov)
    # 400k samples: the share's sd is 0.00034
    assert abs(np.mean(np.hypot(*x.T) <= r) - 0.95) < 0.002
    # between the 1-D and the circular radius of the larger axis
    big = np.sqrt(np.linalg.eigvalsh(cov)[-1])
    assert 1.959 * big <= r <= 2.4478 * big


def test_radius_95_circular_closed_form():
    for sigma in (0.01, 0.3, 2.0):
        assert radius_95(np.eye(2) * sigma**2) == pytest.approx(
            np.sqrt(-2 * np.log(0.05)) * sigma, rel=1e-9
        )
    radii = radius_95(np.stack([np.eye(2), np.full((2, 2), np.nan)]))
    assert radii[0] == pytest.approx(2.4477468, rel=1e-6) and np.isnan(radii[1])


def _fits(rows):
    """A constructed fits table: (kind, easting, northing, depth, m2_m1, snr) per row."""
    table = pd.DataFrame(rows, columns=["kind", "target_easting", "target_northing", "depth",
                                        "m2_m1", "snr"])  # fmt: skip
    table["fit_id"] = np.arange(len(table))
    table["channel"] = np.where(table["kind"] == "emi", "EM61", "MAG")
    for col in ("target_easting_sd", "target_northing_sd", "depth_sd"):
        table[col] = 0.01
    table["m1"] = 5.0
    table["m2"] = table["m2_m1"] * 5.0
    table["m1_sd"] = 0.1
    table["m2_sd"] = 0.1 * table["m2_m1"]
    table["misfit"] = 0.5
    table["coherence"] = 0.99
    return table


MODEL = PositionErrorModel(0.02)


def test_emi_and_mag_fits_of_one_item_merge_and_far_ones_do_not():
    near = dig_list(
        _fits([("emi", 10.0, 5.0, 0.5, 5.0, 100.0), ("mag", 10.1, 5.0, 0.5, np.nan, 80.0)]),
        model=MODEL,
    )
    assert len(near) == 1 and near.channels[0] == "emi+mag"
    assert (near.emi_fit_id[0], near.mag_fit_id[0]) == (0, 1)
    assert near.match_distance_m[0] == pytest.approx(0.1)
    # equal channel errors: the merged position is halfway
    assert near.easting_m[0] == pytest.approx(10.05)
    far = dig_list(
        _fits([("emi", 10.0, 5.0, 0.5, 5.0, 100.0), ("mag", 13.0, 5.0, 0.5, np.nan, 80.0)]),
        model=MODEL,
    )
    assert len(far) == 2 and sorted(far.channels) == ["emi", "mag"]
    assert far.mag_fit_id.isna().sum() == 1 and far.emi_fit_id.isna().sum() == 1


def test_matching_is_one_to_one_and_takes_the_nearest():
    c = np.eye(2) * 1e-4
    # two EMI fits near one magnetic fit: only the nearer pairs with it
    pairs = match_fits([((0.0, 0.0), c), ((0.15, 0.0), c)], [((0.12, 0.0), c)])
    assert pairs == [(1, 0)]
    table = dig_list(
        _fits(
            [
                ("emi", 0.0, 0.0, 0.5, 5.0, 100.0),
                ("emi", 0.15, 0.0, 0.5, 5.0, 90.0),
                ("mag", 0.12, 0.0, 0.5, np.nan, 80.0),
            ]
        ),
        model=MODEL,
    )
    assert len(table) == 2
    assert table.mag_fit_id.notna().sum() == 1
    assert int(table.loc[table.mag_fit_id.notna(), "emi_fit_id"].iloc[0]) == 1
    # beyond the floor, a fit as certain as these is not the same item
    assert match_fits([((0.0, 0.0), c)], [((MATCH_FLOOR + 0.05, 0.0), c)]) == []


def test_rank_puts_ordnance_like_first_then_by_apparent_size():
    table = dig_list(
        _fits(
            [
                ("emi", 0.0, 0.0, 0.5, 1.05, 5000.0),  # strong but round: unlikely TOI
                ("emi", 5.0, 0.0, 0.5, 6.0, 50.0),  # weak, elongated: likely
                ("emi", 10.0, 0.0, 0.5, 6.0, 500.0),  # strong, elongated: likely
                ("mag", 15.0, 0.0, 0.3, np.nan, 200.0),  # magnetic only: unknown
                ("emi", 20.0, 0.0, 1.0, 6.0, 50.0),  # as weak as #1 but deeper: the biggest
            ]
        ),
        model=MODEL,
    )
    # the deeper of two equally weak items is the bigger: SNR · ((depth + h) / h)^6
    assert table.emi_fit_id.tolist()[:3] == [4, 2, 1]
    assert table.toi.tolist() == ["likely", "likely", "likely", "unknown", "unlikely"]
    assert table["rank"].tolist() == [1, 2, 3, 4, 5]
    # ids follow the fits (EMI-seen by EMI fit id, then magnetic-only), not the rank
    by_id = table.set_index("target_id")
    assert [by_id.emi_fit_id[f"T000{k}"] for k in (1, 2, 3, 4)] == [0, 1, 2, 4]
    assert by_id.channels["T0005"] == "mag" and by_id.mag_fit_id["T0005"] == 3


def test_ids_and_rows_are_the_same_on_a_rerun():
    fits = _fits([("emi", 0.0, 0.0, 0.5, 3.0, 300.0), ("mag", 0.05, 0.0, 0.5, np.nan, 90.0),
                  ("emi", 4.0, 1.0, 0.4, 8.0, 100.0)])  # fmt: skip
    a = dig_list(fits, model=MODEL, crs="EPSG:32616")
    b = dig_list(fits.sample(frac=1.0, random_state=3), model=MODEL, crs="EPSG:32616")
    pd.testing.assert_frame_equal(a, b)


def test_latlon_is_pyproj_of_the_position():
    from pyproj import Transformer

    table = dig_list(_fits([("emi", 500100.0, 4400200.0, 0.5, 5.0, 100.0)]), model=MODEL,
                     crs="EPSG:32616")  # fmt: skip
    lon, lat = Transformer.from_crs("EPSG:32616", "EPSG:4326", always_xy=True).transform(
        500100.0, 4400200.0
    )
    assert table.latitude[0] == pytest.approx(lat, abs=1e-9)
    assert table.longitude[0] == pytest.approx(lon, abs=1e-9)
    assert table.crs[0] == "EPSG:32616"


def test_a_local_site_grid_lists_site_metres_and_no_latlon():
    """A file in site metres without --crs gets a local grid with no datum: the list is
    made (it raised pyproj's ProjError), in site metres, latitude/longitude NaN."""
    from processing.crs import LOCAL_CRS_WKT

    table = dig_list(_fits([("emi", 100.0, 200.0, 0.5, 5.0, 100.0)]), model=MODEL,
                     crs=LOCAL_CRS_WKT)  # fmt: skip
    assert table.easting_m[0] == pytest.approx(100.0, abs=0.5)
    assert np.isnan(table.latitude[0]) and np.isnan(table.longitude[0])


def _window(step=0.05, spacing=0.25, half=1.2):
    along = np.arange(-half, half + 1e-9, step)
    e, n = np.meshgrid(along, np.arange(-half, half + 1e-9, spacing))
    return e.ravel(), n.ravel()


@pytest.mark.slow
def test_common_shift_propagation_matches_brute_force_refits():
    """A shift common to the window moves the fitted target by that shift: the linearised
    covariance says so, and so do refits of data taken at shifted positions."""
    e, n = _window()
    true = dict(target_easting=0.05, target_northing=-0.03, depth=0.5, m1=6.0, m2=30.0,
                axis_inclination=20.0, axis_azimuth=60.0)  # fmt: skip
    noise, sigma = 0.2, 0.03
    rng = np.random.default_rng(11)
    offsets = []
    for _ in range(30):
        shift = rng.normal(0.0, sigma, 2)
        # the sensor really was at (e, n) + shift; we believe (e, n)
        data = emi_response(e + shift[0], n + shift[1], 0.4, **true)
        data = data + rng.normal(0.0, noise, e.size)
        fit = fit_emi(e, n, 0.4, data, n_starts=2, noise=noise)
        offsets.append([fit.parameters["target_easting"], fit.parameters["target_northing"]])
    offsets = np.array(offsets)
    data = emi_response(e, n, 0.4, **true)
    fit = fit_emi(e, n, 0.4, data + rng.normal(0.0, noise, e.size), n_starts=2, noise=noise)
    channel = FittedChannel("EM", data, np.full(e.size, noise), 0.4, (fit,), 1.2, e, n, 0.0)
    # correlation far longer than the window: the whole window shifts together
    model = PositionErrorModel(sigma, correlation_m=100.0)
    err = target_covariance(channel, fit, model, np.full((e.size, 2), np.nan), weighted=True)
    predicted = np.sqrt(np.diag(err.covariance)[:2])
    observed = offsets.std(axis=0, ddof=1)
    # 30 refits: a sample sd is within ±35 % of the truth at ~95 %
    np.testing.assert_allclose(observed, predicted, rtol=0.35)
    assert np.all(predicted > 0.9 * sigma)  # the whole shift, not averaged away
    # the fit's own covariance knows nothing of it
    assert np.all(np.sqrt(np.diag(err.fit_covariance)[:2]) < 0.3 * sigma)


TARGETS = (
    BuriedTarget(1.5, 0.75, 0.45, 8.0, 40.0, 0.0, 30.0, 0.4),
    BuriedTarget(4.0, 1.75, 0.6, 6.0, 30.0, -30.0, 100.0, 0.5),
    BuriedTarget(6.5, 0.75, 0.35, 5.0, 25.0, 10.0, 200.0, 0.3),
    BuriedTarget(3.0, 3.25, 0.5, 7.0, 35.0, 45.0, 300.0, 0.6),
    BuriedTarget(6.0, 3.0, 0.7, 9.0, 60.0, -10.0, 0.0, 0.7),
    BuriedTarget(1.5, 3.0, 0.4, 4.0, 20.0, 60.0, 140.0, 0.3),
)


@pytest.fixture(scope="module")
def small_survey():
    """A small tilted survey whose GPS heights are noisy, mast height given."""
    from processing.simulation import Terrain

    sim = realistic_survey(
        sigma2=1e-4,
        seed=4242,
        n_passes=9,
        pass_length=8.0,
        azimuth=125.0,
        origin=(431000.0, 5010000.0),
        targets=TARGETS,
        field=(65.0, 2.0),
        antenna_height=1.2,
        terrain=Terrain(grade_along=0.03, grade_across=-0.04, undulation=0.04, wavelength=3.0),
        elevation_sigma2=4e-4,
    )
    result = process_survey(
        sim.to_survey(),
        emi_channel="EM61",
        mag_channel="MAG",
        field_inclination=65.0,
        field_declination=2.0,
        antenna_height=1.2,
    )
    return sim, result


@pytest.mark.slow
def test_radius_95_covers_the_true_targets_and_the_fit_radius_does_not(small_survey):
    sim, result = small_survey
    table = result.targets
    inside, inside_fit = [], []
    for t in sim.targets.itertuples():
        d = np.hypot(table.easting_m - t.target_easting, table.northing_m - t.target_northing)
        i = int(np.argmin(d.to_numpy()))
        inside.append(d.iloc[i] <= table.radius_95_m.iloc[i])
        inside_fit.append(d.iloc[i] <= table.radius_95_fit_m.iloc[i])
    # 6 targets at 95 %: 5 or more hold with probability 0.97
    assert sum(inside) >= 5, (table, sim.targets)
    assert sum(inside_fit) < sum(inside)
    assert table.radius_95_m.median() <= 0.30
    model = result.correction.parameters["diglist_error_model"]
    assert model["source"] == "correction" and model["tilt_sd_m"] > 0
    assert set(table["rank"]) == set(range(1, len(table) + 1))


@pytest.mark.slow
def test_the_same_survey_gives_the_same_dig_list(small_survey):
    sim, result = small_survey
    again = process_survey(
        sim.to_survey(),
        emi_channel="EM61",
        mag_channel="MAG",
        field_inclination=65.0,
        field_declination=2.0,
        antenna_height=1.2,
    )
    pd.testing.assert_frame_equal(result.targets, again.targets)


def _biased_pairs(rng, n, bias, emi_sd=0.01, mag_sd=0.03, common=0.02):
    """n items 5 m apart, each fitted once per channel: a common shift (the antenna's
    error, ``common`` per axis), each channel's noise, and in one channel (at random) a
    model error of ``bias`` per axis that no fit's covariance states."""
    rows = []
    for k in range(n):
        shift = rng.normal(0.0, common, 2)
        biased = rng.integers(2)
        for c, (kind, sd) in enumerate((("emi", emi_sd), ("mag", mag_sd))):
            error = rng.normal(0.0, bias, 2) if c == biased else np.zeros(2)
            p = np.array([5.0 * k, 0.0]) + shift + rng.normal(0.0, sd, 2) + error
            rows.append((kind, p[0], p[1], 0.5 + rng.normal(0.0, sd),
                         5.0 if kind == "emi" else np.nan, 100.0, sd))  # fmt: skip
    table = _fits([r[:-1] for r in rows])
    for col in ("target_easting_sd", "target_northing_sd", "depth_sd"):
        table[col] = [r[-1] for r in rows]
    return table


def _coverage(table, n):
    inside = []
    for k in range(n):
        d = np.hypot(table.easting_m - 5.0 * k, table.northing_m)
        i = int(np.argmin(d.to_numpy()))
        inside.append(d.iloc[i] <= table.radius_95_m.iloc[i])
    return float(np.mean(inside))


def test_merged_radius_states_a_model_error_the_channels_gap_shows():
    """Brute force over simulated items: when one channel's fit is off by more than its
    covariance says (a wrong dipole), the gap between the EMI and magnetic fits shows it
    (the between-channel error, DerSimonian-Laird), and the merged radius_95 still holds
    ~95 % of the items; the PDG scaling alone held 67 %. Without such an error it is as
    before."""
    n = 300
    biased = dig_list(_biased_pairs(np.random.default_rng(5), n, 0.08), model=MODEL)
    # 300 items: a share of 0.92 has an sd of 0.016
    assert _coverage(biased, n) >= 0.88
    clean = dig_list(_biased_pairs(np.random.default_rng(5), n, 0.0), model=MODEL)
    assert _coverage(clean, n) >= 0.93
    assert clean.radius_95_m.median() < 0.07  # noise and the shared 2 cm: not inflated


def _weak_and_strong_channel():
    """An EMI channel with a strong item and, 10 m away, one at 3 noise sd."""
    e, n = _window()
    noise = 0.2
    rng = np.random.default_rng(3)
    shape = dict(depth=0.5, m1=6.0, m2=30.0, axis_inclination=20.0, axis_azimuth=60.0)
    fits, data = [], []
    for x0, scale in ((0.0, 1.0), (10.0, None)):
        clean = emi_response(e, n, 0.4, target_easting=0.0, target_northing=0.0, **shape)
        scale = scale or 3.0 * noise / np.max(np.abs(clean))
        values = scale * clean + rng.normal(0.0, noise, e.size)
        fit = fit_emi(e + x0, n, 0.4, values, n_starts=2, noise=noise)
        fits.append(fit)
        data.append(values)
    east, north = np.concatenate([e, e + 10.0]), np.concatenate([n, n])
    values = np.concatenate(data)
    channel = FittedChannel("EM61", values, np.full(values.size, noise), 0.4, tuple(fits),
                            1.2, east, north, 0.0)  # fmt: skip
    meta = {"kind": "emi", "channel": "EM61"}
    return fits_table([(meta, f, 1) for f in fits]), channel


def test_a_one_channel_fit_no_stronger_than_its_misfit_is_low_confidence():
    """A fit whose peak is within the pick threshold (n_sigma) of the misfit it leaves is
    kept, ranked after every listed row, as "low confidence"; a strong one is listed."""
    from processing.anomalies import LISTED, LOW_CONFIDENCE, AnomalySettings

    fits, channel = _weak_and_strong_channel()
    table = dig_list(fits, [channel], model=MODEL)
    by_fit = table.set_index("emi_fit_id")
    assert by_fit.status[0] == LISTED and by_fit.signal_to_misfit[0] > 50
    assert by_fit.status[1] == LOW_CONFIDENCE
    assert by_fit.signal_to_misfit[1] < AnomalySettings().n_sigma
    assert table.status.tolist() == [LISTED, LOW_CONFIDENCE]  # the weak one ranked last
    # seen by both channels, the same weak fit is an item: listed
    mag = fits.iloc[[1]].assign(kind="mag", channel="MAG", fit_id=2)
    both = dig_list(pd.concat([fits, mag], ignore_index=True), [channel], model=MODEL)
    assert (both.status == LISTED).all() and "emi+mag" in set(both.channels)


@pytest.mark.slow
def test_a_close_pair_has_the_joint_fits_covariance_as_brute_force_refits_show():
    """Two EMI items 0.6 m apart, fitted jointly: the parameters of one trade with the
    other's, so its position's spread over refits of fresh noise is the joint fit's
    marginal (predicted within what a 30-refit sd allows, erring high), about three times
    the conditional one (the other held fixed, ``coupled=inf``) the dig list used before."""
    along = np.arange(-1.6, 1.6 + 1e-9, 0.05)
    e, n = np.meshgrid(along, np.arange(-1.5, 1.5 + 1e-9, 0.25))
    e, n = e.ravel(), n.ravel()
    first = dict(target_easting=-0.3, target_northing=0.05, depth=0.55, m1=6.0, m2=30.0,
                 axis_inclination=20.0, axis_azimuth=60.0)  # fmt: skip
    second = dict(target_easting=0.3, target_northing=-0.05, depth=0.6, m1=5.0, m2=20.0,
                  axis_inclination=-10.0, axis_azimuth=140.0)  # fmt: skip
    noise = 0.5
    clean = emi_response(e, n, 0.4, **first) + emi_response(e, n, 0.4, **second)
    seeds = [(-0.3, 0.05), (0.3, -0.05)]
    rng = np.random.default_rng(2)

    def pair(k):
        data = clean + rng.normal(0.0, noise, e.size)
        fits = fit_seeded("emi", e, n, np.full(e.size, 0.4), data, seeds, max_extra=0,
                          prune=False, seed=k, noise=np.full(e.size, noise)).dipoles  # fmt: skip
        return data, tuple(sorted(fits, key=lambda f: f.parameters["target_easting"]))

    refits = [pair(k)[1][0].parameters for k in range(30)]
    observed = np.array([[p["target_easting"], p["target_northing"]] for p in refits])
    observed = observed.std(axis=0, ddof=1)
    data, fits = pair(99)
    channel = FittedChannel("EM", data, np.full(e.size, noise), 0.4, fits, 1.2, e, n, 0.0)
    nothing = PositionErrorModel(0.0)  # noise only: the refits have no position error
    lag = np.full((e.size, 2), np.nan)
    joint = target_covariance(channel, fits[0], nothing, lag, weighted=True)
    predicted = np.sqrt(np.diag(joint.covariance)[:2])
    # 30 refits: a sample sd within -25 % at ~97 %; the noise term is the larger of the
    # white and the cluster-robust one, so it errs high
    assert np.all(predicted >= 0.75 * observed) and np.all(predicted <= 1.6 * observed)
    alone = target_covariance(channel, fits[0], nothing, lag, weighted=True, coupled=np.inf)
    assert np.all(np.sqrt(np.diag(alone.covariance)[:2]) < 0.5 * observed)


def _two_pass_item(origin):
    """An item seen by EMI and magnetics on two passes only, beside a neighbour neither fit
    models (a misfit correlated along each pass), at easting/northing ``origin`` + local."""
    along = np.arange(-1.2, 1.2 + 1e-9, 0.05)
    e, n = np.meshgrid(along, [-0.15, 0.15])
    e, n = e.ravel() + origin[0], n.ravel() + origin[1]
    item = dict(target_easting=origin[0] + 0.05, target_northing=origin[1] + 0.02, depth=0.5)
    neighbour = dict(target_easting=origin[0] + 1.5, target_northing=origin[1] + 0.5, depth=0.7)
    rng = np.random.default_rng(8)
    shape = dict(m1=6.0, m2=30.0, axis_inclination=20.0, axis_azimuth=60.0)
    emi = emi_response(e, n, 0.4, **item, **shape) + emi_response(e, n, 0.4, **neighbour, **shape)
    emi = emi + rng.normal(0.0, 0.1, e.size)
    field = dict(field_inclination=65.0, field_declination=2.0)
    mag = mag_anomaly(e, n, 0.3, **item, moment=(0.4, 0.8, -1.0), **field)
    mag = mag + mag_anomaly(e, n, 0.3, **neighbour, moment=(0.1, -0.2, -0.3), **field)
    mag = mag + rng.normal(0.0, 0.05, e.size)
    emi_fit = fit_emi(e, n, 0.4, emi, n_starts=2, noise=0.1)
    mag_fit = fit_mag(e, n, 0.3, mag, n_starts=2, noise=0.05, **field)
    channels = [
        FittedChannel("EM61", emi, np.full(e.size, 0.1), 0.4, (emi_fit,), 1.2, e, n, 0.0),
        FittedChannel("MAG", mag, np.full(e.size, 0.05), 0.3, (mag_fit,), 1.2, e, n, 0.0),
    ]
    table = fits_table([({"kind": "emi", "channel": "EM61"}, emi_fit, 1),
                        ({"kind": "mag", "channel": "MAG"}, mag_fit, 1)])  # fmt: skip
    return table, channels


def test_the_dig_list_does_not_depend_on_where_the_site_is():
    """The same item at a local origin and at UTM coordinates (4.4e6 m) lists the same
    relative position and error. Over two passes the cluster-robust noise covariance has
    rank two; merging by its inverse moved the UTM item by kilometres (12 km deep)."""
    rows, errors = [], []
    for origin in ((0.0, 0.0), (500300.0, 4400800.0)):
        table, channels = _two_pass_item(origin)
        listed = dig_list(table, channels, model=MODEL)
        assert len(listed) == 1 and listed.channels[0] == "emi+mag"
        rows.append([listed.easting_m[0] - origin[0], listed.northing_m[0] - origin[1],
                     listed.depth_m[0], listed.radius_95_m[0]])  # fmt: skip
        fit = channels[0].fits[0]
        lag = np.full((channels[0].data.size, 2), np.nan)
        err = target_covariance(channels[0], fit, MODEL, lag, weighted=True)
        errors.append(err.noise_covariance)
    np.testing.assert_allclose(rows[0], rows[1], atol=1e-4)
    assert np.hypot(rows[0][0] - 0.05, rows[0][1] - 0.02) < 0.1 and abs(rows[0][2] - 0.5) < 0.1
    for noise in errors:  # a covariance: no direction without error
        assert np.linalg.eigvalsh(noise).min() > 1e-6 * np.trace(noise)
