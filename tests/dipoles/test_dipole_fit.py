"""Tests of the dipole fits (processing.dipoles._single, _multi, _joint): known targets.

References: recovery of known parameters from synthetic data (Table 1 of the
report), coverage of the true values by the reported uncertainties, the report's
Fig. 8 example, and model selection between one and several dipoles.
"""

import numpy as np
import pytest
from _helpers import DATA, EMI_HEIGHT, FIELD, MAG_HEIGHT, TABLE_1, report_grid, unit_axis
from scipy.interpolate import griddata

from processing import dipoles
from processing.dipoles import (
    BACKGROUND_METHODS,
    CRITERIA,
    EMI_PARAMETERS,
    KINDS,
    MAG_PARAMETERS,
    cancelling,
    emi_response,
    fit_emi,
    fit_emi_grid,
    fit_mag,
    fit_mag_grid,
    fit_multi,
    fit_seeded,
    mag_anomaly,
    remove_background,
)
from processing.errors import ColumnError, SurveyError, ValueRangeError

# ---------------------------------------------------------------------------------
# Fits
# ---------------------------------------------------------------------------------


def axis_angle(fit_params, truth):
    """Angle (degrees) between fitted and true axes, a and -a being the same."""
    a = unit_axis(fit_params["axis_inclination"], fit_params["axis_azimuth"])
    b = unit_axis(truth["axis_inclination"], truth["axis_azimuth"])
    return np.degrees(np.arccos(min(1.0, abs(float(a @ b)))))


@pytest.mark.parametrize("fixed", [False, True], ids=["free", "fixed"])
@pytest.mark.parametrize("number", range(1, 7))
def test_fit_emi_recovers_table_1(number, fixed):
    target = TABLE_1[number - 1]
    _, _, east, north = report_grid()
    truth = dict(target_easting=0.0, target_northing=0.0, **target)
    data = emi_response(east, north, EMI_HEIGHT, **truth)
    fit = fit_emi(
        east, north, EMI_HEIGHT, data, seed=number, fixed_location=(0.0, 0.0) if fixed else None
    )
    p = fit.parameters
    assert fit.kind == "emi" and fit.converged and fit.n_points == data.size
    assert fit.coherence == pytest.approx(1.0, abs=1e-9)
    for name in ("target_easting", "target_northing"):
        assert p[name] == pytest.approx(truth[name], abs=1e-6)
    for name in ("depth", "m1", "m2"):
        assert p[name] == pytest.approx(truth[name], rel=1e-6)
    assert fit.m2_m1 == pytest.approx(target["m2"] / target["m1"], rel=1e-6)
    assert axis_angle(p, truth) < 1e-3
    # canonical angle range
    assert 0.0 <= p["axis_azimuth"] < 180.0 and -90.0 <= p["axis_inclination"] <= 90.0
    if fixed:
        assert fit.parameter_names == EMI_PARAMETERS[2:]
        assert fit.uncertainties["target_easting"] == 0.0
    else:
        assert fit.parameter_names == EMI_PARAMETERS
    assert fit.covariance.shape == (len(fit.parameter_names),) * 2


@pytest.mark.parametrize("fixed", [False, True], ids=["free", "fixed"])
@pytest.mark.parametrize("number", range(1, 5))
def test_fit_mag_recovers_table_1(number, fixed):
    target = TABLE_1[number - 1]
    _, _, east, north = report_grid()
    moment = 0.8 * unit_axis(target["axis_inclination"], target["axis_azimuth"])
    truth = dict(target_easting=0.05, target_northing=-0.1, depth=target["depth"])
    data = mag_anomaly(east, north, MAG_HEIGHT, moment=moment, **truth, **FIELD)
    fit = fit_mag(
        east,
        north,
        MAG_HEIGHT,
        data,
        seed=number,
        **FIELD,
        fixed_location=(0.05, -0.1) if fixed else None,
    )
    p = fit.parameters
    assert fit.kind == "mag" and fit.converged and fit.m2_m1 is None
    for name, value in truth.items():
        assert p[name] == pytest.approx(value, abs=1e-6)
    fitted = [p["moment_e"], p["moment_n"], p["moment_u"]]
    np.testing.assert_allclose(fitted, moment, atol=1e-6)
    assert p["amplitude"] == pytest.approx(0.8, rel=1e-6)
    if target["axis_inclination"] == 0.0:  # horizontal; a vertical moment has no azimuth
        assert p["axis_inclination"] == pytest.approx(0.0, abs=1e-4)
        turn = (p["axis_azimuth"] - target["axis_azimuth"] + 180.0) % 360.0 - 180.0
        assert turn == pytest.approx(0.0, abs=1e-4)  # 359.99999 is 0
    else:  # pointing up
        assert p["axis_inclination"] == pytest.approx(-90.0, abs=1e-3)


def test_fit_emi_uncertainties_cover_truth_with_noise():
    _, _, east, north = report_grid()
    rng = np.random.default_rng(44)
    for target in (
        TABLE_1[0],
        TABLE_1[4],
        dict(m1=5.0, m2=25.0, axis_inclination=-45.0, axis_azimuth=60.0, depth=0.6),
    ):
        truth = dict(target_easting=0.1, target_northing=-0.05, **target)
        clean = emi_response(east, north, EMI_HEIGHT, **truth)
        noise = 0.005 * clean.max()
        data = clean + rng.normal(scale=noise, size=clean.shape)
        fit = fit_emi(east, north, EMI_HEIGHT, data, seed=1)
        for name in EMI_PARAMETERS:
            error = fit.parameters[name] - truth[name]
            if name in ("axis_inclination", "axis_azimuth"):
                error = (error + 90.0) % 180.0 - 90.0
            sigma = fit.uncertainties[name]
            assert 0 < sigma < np.inf, name
            assert abs(error) <= 3.0 * sigma, (name, error, sigma)
        # the misfit estimates the noise
        assert fit.misfit == pytest.approx(noise, rel=0.1)
        # with the noise given, the covariance is absolute and close to the estimate
        known = fit_emi(east, north, EMI_HEIGHT, data, seed=1, noise=noise)
        assert known.uncertainties["depth"] == pytest.approx(fit.uncertainties["depth"], rel=0.1)


def test_fit_mag_uncertainties_cover_truth_with_noise():
    _, _, east, north = report_grid()
    rng = np.random.default_rng(45)
    moment = np.array([0.2, 0.5, -0.6])
    truth = dict(target_easting=-0.1, target_northing=0.2, depth=0.7)
    clean = mag_anomaly(east, north, MAG_HEIGHT, moment=moment, **truth, **FIELD)
    data = clean + rng.normal(scale=0.5, size=clean.shape)  # 0.5 nT
    fit = fit_mag(east, north, MAG_HEIGHT, data, **FIELD)
    expected = dict(truth, moment_e=moment[0], moment_n=moment[1], moment_u=moment[2])
    for name in MAG_PARAMETERS:
        error = fit.parameters[name] - expected[name]
        assert abs(error) <= 3.0 * fit.uncertainties[name], name
    assert 0 < fit.uncertainties["axis_inclination"] < 10.0


def test_multistart_is_reproducible_by_seed():
    _, _, east, north = report_grid()
    rng = np.random.default_rng(1)
    data = emi_response(
        east, north, EMI_HEIGHT, target_easting=0.0, target_northing=0.0, **TABLE_1[3]
    )
    data = data + rng.normal(scale=0.01, size=data.shape)
    first = fit_emi(east, north, EMI_HEIGHT, data, seed=7)
    again = fit_emi(east, north, EMI_HEIGHT, data, seed=7)
    assert first.parameters == again.parameters
    np.testing.assert_array_equal(first.covariance, again.covariance)
    assert first.n_starts == again.n_starts >= 11  # informed + 10 random


def test_fit_report_figure_8():
    """The report's Fig. 8: m = [10, 10, 20], θ = φ = 90°, d = 0.75 m, σ² = 1e-4 m².

    Geometry (not stated in the report; our choice): 7 passes 0.5 m apart along
    northing, 0.05 m samples over 5 m, the pass at easting 0 over the target;
    sensor (EM61 bottom coil) 0.4 m above ground, depth below ground. With the
    sensor at ground level (depth from the sensor) the errors are about twice
    the report's; at 0.4 m they are of the report's size.

    σ² = 1e-4 m² is the variance "in total distance": E[dx² + dy²] = σ², so each
    axis gets σ²/2. The report also writes that the x and y variances are σ²/√2,
    which does not add up to σ²; we follow the total-distance definition.
    """
    grid_easting, grid_northing, east, north = report_grid()
    truth = dict(
        target_easting=0.0,
        target_northing=0.0,
        depth=0.75,
        m1=10.0,
        m2=20.0,
        axis_inclination=0.0,
        axis_azimuth=0.0,
    )
    data = emi_response(east, north, EMI_HEIGHT, **truth)
    rng = np.random.default_rng(2003)
    sigma = np.sqrt(1e-4 / 2.0)
    east_gps = east + rng.normal(scale=sigma, size=east.shape)
    north_gps = north + rng.normal(scale=sigma, size=north.shape)
    # the data are taken to be measured at the GPS positions, gridded back
    gridded = griddata(
        (east_gps.ravel(), north_gps.ravel()), data.ravel(), (east, north), method="linear"
    )
    fit = fit_emi_grid(grid_easting, grid_northing, gridded, EMI_HEIGHT, n_starts=10, seed=0)
    p = fit.parameters
    # the report's θ = 0.4996 π and φ = 0.5005 π, as axis_inclination = θ − 90° and
    # axis_azimuth = 90° − φ (docs/conventions.md)
    report = dict(
        m1=10.0511,
        m2=20.0966,
        axis_inclination=0.4996 * 180 - 90.0,
        axis_azimuth=90.0 - 0.5005 * 180,
        depth=0.7513,
    )

    def relative_error(name, value):
        if name.startswith("axis_"):  # the true θ and φ are 90°: their relative error is Δ/90°
            return abs((value - truth[name] + 90.0) % 180.0 - 90.0) / 90.0
        return abs(value / truth[name] - 1.0)

    print("\nFig. 8   truth  report  ours")
    for name, value in report.items():
        print(f"{name:16s} {truth[name]:7.3f} {value:8.4f} {p[name]:8.4f}")
    for name in report:
        ours = relative_error(name, p[name])
        theirs = relative_error(name, report[name])
        assert ours < 0.02, name
        # same order as the report: not a noise-free recovery, not far worse
        assert ours < 10 * theirs + 1e-3, name
    assert abs(p["m2"] / truth["m2"] - 1) + abs(p["m1"] / truth["m1"] - 1) > 1e-4


def test_fit_grid_masks_nan_cells():
    grid_easting, grid_northing, east, north = report_grid()
    truth = dict(target_easting=0.0, target_northing=0.1, **TABLE_1[4])
    values = emi_response(east, north, EMI_HEIGHT, **truth)
    values[:5, :] = np.nan
    fit = fit_emi_grid(grid_easting, grid_northing, values, EMI_HEIGHT, n_starts=2)
    assert fit.n_points == np.isfinite(values).sum()
    assert fit.parameters["depth"] == pytest.approx(0.75, rel=1e-6)
    mag = mag_anomaly(
        east,
        north,
        MAG_HEIGHT,
        target_easting=0.0,
        target_northing=0.1,
        depth=0.5,
        moment=(0.0, 0.3, -0.3),
        **FIELD,
    )
    mag[-3:, :] = np.nan
    fit = fit_mag_grid(grid_easting, grid_northing, mag, MAG_HEIGHT, n_starts=2, **FIELD)
    assert fit.parameters["moment_n"] == pytest.approx(0.3, rel=1e-6)
    with pytest.raises(ColumnError, match="shape"):
        fit_emi_grid(grid_easting, grid_northing, values.T, EMI_HEIGHT)


def test_fit_prediction_and_user_start():
    _, _, east, north = report_grid()
    truth = dict(target_easting=0.2, target_northing=0.3, **TABLE_1[0])
    data = emi_response(east, north, EMI_HEIGHT, **truth)
    start = {name: truth[name] + 0.05 for name in ("target_easting", "target_northing", "depth")}
    fit = fit_emi(east, north, EMI_HEIGHT, data, n_starts=0, start=start)
    # 4 grid-search starts (2 positions, axial and plate-like), 1 screened informed
    # start, the user's, no random ones, 2 turned-axis restarts
    assert fit.n_starts == 8
    np.testing.assert_allclose(fit.predict(east, north, EMI_HEIGHT), data, atol=1e-8)


def test_fit_multi_separates_overlapping_targets():
    grid_easting, grid_northing, east, north = report_grid(north=(-1.5, 2.5))
    shallow = dict(
        target_easting=0.0,
        target_northing=0.0,
        depth=0.3,
        m1=10.0,
        m2=40.0,
        axis_inclination=0.0,
        axis_azimuth=0.0,
    )
    deep = dict(
        target_easting=0.25,
        target_northing=0.76,
        depth=0.7,
        m1=30.0,
        m2=120.0,
        axis_inclination=0.0,
        axis_azimuth=90.0,
    )
    assert np.hypot(0.25, 0.76) == pytest.approx(0.8, abs=0.001)
    rng = np.random.default_rng(9)
    clean = emi_response(east, north, EMI_HEIGHT, **shallow)
    clean = clean + emi_response(east, north, EMI_HEIGHT, **deep)
    data = clean + rng.normal(scale=0.002 * clean.max(), size=clean.shape)
    single = fit_emi(east, north, EMI_HEIGHT, data)
    # one dipole is biased: it leaves a clear residual or lands between the targets
    offset = np.hypot(single.parameters["target_easting"], single.parameters["target_northing"])
    assert single.misfit > 5 * 0.002 * clean.max() or offset > 0.1
    result = fit_multi("emi", east, north, EMI_HEIGHT, data, max_dipoles=3)
    assert result.n_dipoles == 2
    assert [row["n_dipoles"] for row in result.table] == [1, 2, 3]
    assert result.table[1]["bic"] < result.table[0]["bic"]
    found = sorted(result.dipoles, key=lambda d: d.parameters["depth"])
    for fit, truth in zip(found, (shallow, deep), strict=True):
        distance = np.hypot(
            fit.parameters["target_easting"] - truth["target_easting"],
            fit.parameters["target_northing"] - truth["target_northing"],
        )
        assert distance < 0.1
        assert fit.parameters["depth"] == pytest.approx(truth["depth"], abs=0.05)
        assert np.all(np.isfinite(fit.covariance))


def test_fit_multi_keeps_one_for_a_single_mag_target():
    _, _, east, north = report_grid()
    rng = np.random.default_rng(10)
    clean = mag_anomaly(
        east,
        north,
        MAG_HEIGHT,
        target_easting=0.0,
        target_northing=0.0,
        depth=0.6,
        moment=(0.1, 0.4, -0.4),
        **FIELD,
    )
    data = clean + rng.normal(scale=0.3, size=clean.shape)
    result = fit_multi(
        "mag", east, north, MAG_HEIGHT, data, max_dipoles=2, n_starts=3, criterion="aic", **FIELD
    )
    assert result.n_dipoles == 1 and result.criterion == "aic"
    assert result.dipoles[0].parameters["depth"] == pytest.approx(0.6, abs=0.02)


# ---------------------------------------------------------------------------------
# Background
# ---------------------------------------------------------------------------------


def test_remove_background_mag_median_and_plane():
    _, _, east, north = report_grid()
    anomaly = mag_anomaly(
        east,
        north,
        MAG_HEIGHT,
        target_easting=0.0,
        target_northing=0.0,
        depth=0.6,
        moment=(0.1, 0.4, -0.4),
        **FIELD,
    )
    total = 50_000.0 + anomaly
    level = remove_background(total, kind="mag")
    assert np.median(level) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(level, anomaly - np.median(anomaly), atol=1e-9)
    # a regional gradient of 3 nT/m east and -2 nT/m north over a 10 m x 10 m survey
    east, north = np.meshgrid(np.arange(-5, 5.01, 0.5), np.arange(-5, 5.01, 0.1))
    anomaly = mag_anomaly(
        east,
        north,
        MAG_HEIGHT,
        target_easting=0.0,
        target_northing=0.0,
        depth=0.6,
        moment=(0.1, 0.4, -0.4),
        **FIELD,
    )
    background = 50_000.0 + 3.0 * east - 2.0 * north
    sloped = background + anomaly
    flat = remove_background(sloped, kind="mag", method="plane", easting=east, northing=north)
    estimate = sloped - flat
    # The trimmed refits keep the ~150 nT anomaly from tilting the plane much: what is
    # left is its far field (a few nT at 3 m), worth < 0.1 nT/m over this survey
    # (0.085 nT/m in northing, measured), against 2 to 3 nT/m for the plain median.
    design = np.column_stack([np.ones(east.size), east.ravel(), north.ravel()])
    coef = np.linalg.lstsq(design, estimate.ravel(), rcond=None)[0]
    np.testing.assert_allclose(coef[1:], [3.0, -2.0], atol=0.1)
    assert np.abs(estimate - background).max() < 1.0
    median = sloped - remove_background(sloped, kind="mag")
    assert np.abs(median - background).max() > 20.0
    with pytest.raises(ValueRangeError, match="needs the coordinates"):
        remove_background(sloped, kind="mag", method="plane")


def test_remove_background_emi_per_line():
    line = np.repeat([1, 2, 3], 50)
    values = np.repeat([0.5, 1.5, -0.3], 50) + np.r_[np.zeros(45), np.full(5, 8.0), np.zeros(100)]
    values[7] = np.nan
    cleaned = remove_background(values, kind="emi", line=line)
    assert np.isnan(cleaned[7])
    np.testing.assert_allclose(cleaned[50:], 0.0, atol=1e-12)
    np.testing.assert_allclose(cleaned[45:50], 8.0)
    overall = remove_background(values, kind="emi")
    assert np.nanmedian(overall) == pytest.approx(0.0)
    with pytest.raises(ColumnError, match="line has 3 labels"):
        remove_background(values, kind="emi", line=[1, 2, 3])


def test_bad_fit_input_messages():
    with pytest.raises(ColumnError, match="data has shape"):
        fit_emi(np.zeros(10), np.zeros(10), 0.4, np.zeros(9))
    with pytest.raises(ValueRangeError, match="data of point 2"):
        fit_emi(np.arange(10.0), np.zeros(10), 0.4, [1, 1, np.nan] + [1] * 7)
    with pytest.raises(ValueRangeError, match="needs more than 7 data"):
        fit_emi(np.arange(5.0), np.zeros(5), 0.4, np.ones(5))
    with pytest.raises(ValueRangeError, match="kind must be one of 'emi', 'mag'"):
        fit_multi("gravity", np.arange(20.0), np.zeros(20), 0.4, np.ones(20))
    with pytest.raises(ValueRangeError, match="criterion must be one of"):
        fit_multi("emi", np.arange(20.0), np.zeros(20), 0.4, np.ones(20), criterion="mdl")
    with pytest.raises(ValueRangeError, match="needs the Earth's field"):
        fit_multi("mag", np.arange(20.0), np.zeros(20), 0.4, np.ones(20))
    with pytest.raises(ValueRangeError, match="unknown parameter 'size'"):
        fit_emi(np.arange(20.0), np.zeros(20), 0.4, np.ones(20), bounds={"size": (0, 1)})
    with pytest.raises(ValueRangeError, match="method must be one of"):
        remove_background([1.0, 2.0], kind="emi", method="mean")
    assert issubclass(ValueRangeError, SurveyError) and issubclass(SurveyError, ValueError)


def test_option_constants():
    assert KINDS == ("emi", "mag")
    assert CRITERIA == ("bic", "aic")
    assert BACKGROUND_METHODS == ("median", "plane")
    assert set(dipoles.__all__) >= {"fit_emi", "fit_mag", "fit_multi", "remove_background"}


def test_cancelling_flags_a_dipole_predicting_far_more_than_the_data():
    # The residual of a target fitted 4 cm off is a gradient: a dipole that explains
    # the target itself predicts 17 times that residual's largest value.
    e, n = np.meshgrid(np.linspace(-0.5, 0.5, 21), np.linspace(-0.5, 0.5, 11))
    e, n, up = e.ravel(), n.ravel(), np.full(e.size, MAG_HEIGHT)
    target = dict(target_northing=0.0, depth=0.5, moment=np.array([0.3, -0.2, 0.5]), **FIELD)
    here = mag_anomaly(e, n, up, target_easting=0.0, **target)
    residual = here - mag_anomaly(e, n, up, target_easting=0.04, **target)
    fit = fit_mag(e, n, up, here, **FIELD)
    assert np.abs(here).max() > 3 * np.abs(residual).max()
    assert cancelling([fit], e, n, up, residual)
    assert not cancelling([fit], e, n, up, here)


def test_fit_seeded_keeps_no_cancelling_magnetic_pair():
    # One pick's magnetic window (σ² 1e-5, the data minus the other groups' model; see
    # tests/data/README.md), where fits stopped early at UTM coordinates gave the extra
    # dipole and the seeded one two large opposite moments, each predicting 15 times the
    # largest datum, and a 25 A·m² target. Fitting offsets from a local origin avoids the
    # pair; the cancelling rule itself is checked above.
    saved = np.load(DATA / "cancelling_mag_group.npz")
    sensors = (saved["easting"], saved["northing"], saved["upward"])
    data = saved["data"]
    options = dict(
        max_extra=int(saved["max_extra"]),
        seed=int(saved["seed"]),
        field_inclination=65.0,
        field_declination=2.0,
        bounds={"depth": (0.05, 3.0)},
    )
    result = fit_seeded("mag", *sensors, data, saved["seeds"], **options)
    worst = max(np.abs(d.predict(*sensors)).max() for d in result.dipoles) / np.abs(data).max()
    assert worst < 1.5
    assert not any(row["cancelling"] for row in result.table)
    assert not cancelling(result.dipoles, *sensors, data)
