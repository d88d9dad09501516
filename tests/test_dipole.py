"""Tests of processing.dipole against independent references.

References: harmonica's dipole_magnetic, a straightforward NumPy transcription of
the formulas (no code shared with the module), textbook values, symmetries,
central finite differences, recovery of known parameters from synthetic data
(Table 1 of the report), and the report's Fig. 8 example.
"""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from scipy.interpolate import griddata

from processing import dipole
from processing.dipole import (
    BACKGROUND_METHODS,
    CRITERIA,
    EMI_PARAMETERS,
    KINDS,
    MAG_PARAMETERS,
    emi_jacobian,
    emi_response,
    fit_emi,
    fit_emi_grid,
    fit_mag,
    fit_mag_grid,
    fit_multi,
    mag_anomaly,
    mag_anomaly_induced,
    mag_jacobian,
    remove_background,
)
from processing.errors import ColumnError, SurveyError, ValueRangeError

MU0_4PI = 1e-7
#: The report's Table 1 (EMI: all six; magnetics: 1 to 4 use θ, φ and d only).
TABLE_1 = [
    dict(m1=10.0, m2=20.0, inclination=90.0, azimuth=90.0, depth=0.75),
    dict(m1=10.0, m2=50.0, inclination=0.0, azimuth=0.0, depth=0.75),
    dict(m1=10.0, m2=50.0, inclination=0.0, azimuth=90.0, depth=0.75),
    dict(m1=10.0, m2=50.0, inclination=90.0, azimuth=0.0, depth=0.75),
    dict(m1=10.0, m2=50.0, inclination=90.0, azimuth=90.0, depth=0.75),
    dict(m1=10.0, m2=100.0, inclination=90.0, azimuth=90.0, depth=0.75),
]
#: EM61 bottom coil height above ground (m); depths are below the ground.
EMI_HEIGHT = 0.4
MAG_HEIGHT = 0.3
FIELD = dict(field_inclination=65.0, field_declination=-4.0)


def report_grid(half_east=1.5, north=(-2.5, 2.5)):
    """The report's sampling: 0.05 m down-track (northing), 0.5 m between passes."""
    grid_easting = np.arange(-half_east, half_east + 1e-9, 0.5)
    grid_northing = np.arange(north[0], north[1] + 1e-9, 0.05)
    east, north_ = np.meshgrid(grid_easting, grid_northing)
    return grid_easting, grid_northing, east, north_


# ---------------------------------------------------------------------------------
# Independent references: written from the formulas, sharing no code with the module
# ---------------------------------------------------------------------------------


def unit_axis(inclination, azimuth):
    t, p = np.radians(inclination), np.radians(azimuth)
    return np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])


def numpy_emi(east, north, up, te, tn, depth, m1, m2, inclination, azimuth):
    r = np.stack([east - te, north - tn, up + depth], axis=-1)
    dist = np.linalg.norm(r, axis=-1, keepdims=True)
    rhat = r / dist
    z = np.array([0.0, 0.0, 1.0])
    h = (3.0 * rhat * rhat[..., 2:3] - z) / dist**3
    a = unit_axis(inclination, azimuth)
    tensor = m1 * np.eye(3) + (m2 - m1) * np.outer(a, a)
    return np.einsum("...i,ij,...j->...", h, tensor, h)


def numpy_mag(east, north, up, te, tn, depth, moment, inc, dec):
    r = np.stack([east - te, north - tn, up + depth], axis=-1)
    dist = np.linalg.norm(r, axis=-1, keepdims=True)
    rhat = r / dist
    m = np.asarray(moment, dtype=float)
    b = MU0_4PI * (3.0 * (rhat @ m)[..., None] * rhat - m) / dist**3
    i, d = np.radians(inc), np.radians(dec)
    f = np.array([np.cos(i) * np.sin(d), np.cos(i) * np.cos(d), -np.sin(i)])
    return 1e9 * (b @ f)


def random_sensors(rng, n=300):
    return (
        rng.uniform(-3, 3, n),
        rng.uniform(-3, 3, n),
        rng.uniform(0.0, 0.8, n),
    )


# ---------------------------------------------------------------------------------
# Forward models
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize("inc,dec", [(90.0, 0.0), (65.0, -4.0), (30.0, 20.0), (-45.0, 170.0)])
def test_mag_anomaly_matches_harmonica(inc, dec):
    hm = pytest.importorskip("harmonica")
    rng = np.random.default_rng(11)
    east, north, up = random_sensors(rng)
    for _ in range(3):
        te, tn = rng.uniform(-1, 1, 2)
        depth = rng.uniform(0.2, 2.0)
        moment = rng.normal(size=3)
        ours = mag_anomaly(
            east,
            north,
            up,
            target_easting=te,
            target_northing=tn,
            depth=depth,
            moment=moment,
            field_inclination=inc,
            field_declination=dec,
        )
        b_e, b_n, b_u = hm.dipole_magnetic(
            (east, north, up), ([te], [tn], [-depth]), tuple([m] for m in moment), field="b"
        )
        i, d = np.radians(inc), np.radians(dec)
        total = np.cos(i) * np.sin(d) * b_e + np.cos(i) * np.cos(d) * b_n - np.sin(i) * b_u
        np.testing.assert_allclose(ours, total, rtol=1e-7, atol=1e-7 * np.abs(total).max())


def test_mag_anomaly_matches_numpy_and_parallel_path():
    rng = np.random.default_rng(3)
    # 30,000 points: above the threshold, so the parallel kernel runs too
    for n in (500, 30_000):
        east, north, up = random_sensors(rng, n)
        moment = (0.3, -0.7, 0.4)
        ours = mag_anomaly(
            east,
            north,
            up,
            target_easting=0.2,
            target_northing=-0.4,
            depth=0.9,
            moment=moment,
            **FIELD,
        )
        ref = numpy_mag(east, north, up, 0.2, -0.4, 0.9, moment, **_field_args())
        np.testing.assert_allclose(ours, ref, rtol=1e-7, atol=1e-7 * np.abs(ref).max())


def _field_args():
    return dict(inc=FIELD["field_inclination"], dec=FIELD["field_declination"])


@pytest.mark.parametrize(
    "target", TABLE_1 + [dict(m1=30.0, m2=5.0, inclination=37.0, azimuth=-120.0, depth=0.4)]
)
def test_emi_response_matches_numpy(target):
    rng = np.random.default_rng(5)
    east, north, up = random_sensors(rng)
    ours = emi_response(east, north, up, target_easting=0.3, target_northing=-0.2, **target)
    ref = numpy_emi(east, north, up, 0.3, -0.2, **target)
    np.testing.assert_allclose(ours, ref, rtol=1e-7, atol=1e-7 * np.abs(ref).max())


def test_emi_parallel_path_matches_numpy():
    rng = np.random.default_rng(6)
    east, north, up = random_sensors(rng, 25_000)
    target = dict(depth=0.6, m1=3.0, m2=12.0, inclination=60.0, azimuth=20.0)
    ours = emi_response(east, north, up, target_easting=0.0, target_northing=0.0, **target)
    ref = numpy_emi(east, north, up, 0.0, 0.0, **target)
    np.testing.assert_allclose(ours, ref, rtol=1e-7, atol=1e-7 * np.abs(ref).max())


def test_emi_vertical_target_directly_below():
    # h = (3 ẑ (ẑ·ẑ) - ẑ)/d³ = 2ẑ/d³, so hᵀ M h = 4 m / d⁶
    for d in (0.5, 1.0, 1.7):
        value = emi_response(
            0.0,
            0.0,
            0.0,
            target_easting=0.0,
            target_northing=0.0,
            depth=d,
            m1=7.0,
            m2=7.0,
            inclination=0.0,
            azimuth=0.0,
        )
        assert value == pytest.approx(4.0 * 7.0 / d**6, rel=1e-12)
    # only m2 is seen by a vertical target directly below (h is along the axis)
    value = emi_response(
        0.0,
        0.0,
        0.4,
        target_easting=0.0,
        target_northing=0.0,
        depth=0.6,
        m1=1.0,
        m2=9.0,
        inclination=0.0,
        azimuth=0.0,
    )
    assert value == pytest.approx(4.0 * 9.0, rel=1e-12)


def test_emi_symmetries():
    rng = np.random.default_rng(8)
    east, north, up = random_sensors(rng)
    te, tn = 0.4, -0.3
    base = dict(depth=0.7, m1=4.0, m2=19.0)
    value = emi_response(
        east,
        north,
        up,
        target_easting=te,
        target_northing=tn,
        inclination=35.0,
        azimuth=50.0,
        **base,
    )
    # rotating sensors and target axis by 180° about the vertical through the target
    rotated = emi_response(
        2 * te - east,
        2 * tn - north,
        up,
        target_easting=te,
        target_northing=tn,
        inclination=35.0,
        azimuth=230.0,
        **base,
    )
    np.testing.assert_allclose(rotated, value, rtol=1e-12)
    # a and -a are the same target: (θ, φ) ≡ (180 - θ, φ + 180)
    flipped = emi_response(
        east,
        north,
        up,
        target_easting=te,
        target_northing=tn,
        inclination=145.0,
        azimuth=230.0 - 360.0,
        **base,
    )
    np.testing.assert_allclose(flipped, value, rtol=1e-12)
    # a sphere (m1 = m2) has no axis
    sphere = [
        emi_response(
            east,
            north,
            up,
            target_easting=te,
            target_northing=tn,
            depth=0.7,
            m1=5.0,
            m2=5.0,
            inclination=t,
            azimuth=p,
        )
        for t, p in [(0.0, 0.0), (70.0, 10.0), (120.0, -200.0)]
    ]
    np.testing.assert_allclose(sphere[1], sphere[0], rtol=1e-12)
    np.testing.assert_allclose(sphere[2], sphere[0], rtol=1e-12)


def test_mag_vertical_dipole_at_the_pole():
    # directly above a vertical dipole with the field vertical: B = 2 μ0/4π m/d³, along it
    for d, m in ((1.0, 1.0), (0.6, 2.5)):
        value = mag_anomaly(
            0.0,
            0.0,
            0.0,
            target_easting=0.0,
            target_northing=0.0,
            depth=d,
            moment=(0.0, 0.0, -m),
            field_inclination=90.0,
            field_declination=0.0,
        )
        assert value == pytest.approx(2.0 * MU0_4PI * m / d**3 * 1e9, rel=1e-12)
    # reversed moment, reversed anomaly; the induced form with the axis pointing down
    value = mag_anomaly_induced(
        0.0,
        0.0,
        0.25,
        target_easting=0.0,
        target_northing=0.0,
        depth=0.75,
        inclination=0.0,
        azimuth=0.0,
        amplitude=1.0,
        field_inclination=90.0,
        field_declination=0.0,
    )
    assert value == pytest.approx(-2.0 * MU0_4PI * 1e9, rel=1e-12)


def test_mag_anomaly_induced_is_moment_along_axis():
    rng = np.random.default_rng(2)
    east, north, up = random_sensors(rng, 50)
    axis = unit_axis(70.0, 200.0)
    induced = mag_anomaly_induced(
        east,
        north,
        up,
        target_easting=0.1,
        target_northing=0.2,
        depth=0.5,
        inclination=70.0,
        azimuth=200.0,
        amplitude=0.8,
        **FIELD,
    )
    ref = numpy_mag(east, north, up, 0.1, 0.2, 0.5, 0.8 * axis, **_field_args())
    np.testing.assert_allclose(induced, ref, rtol=1e-7)


def test_broadcasting_and_shapes():
    east, north = np.meshgrid(np.linspace(-1, 1, 4), np.linspace(-1, 1, 3))
    value = emi_response(
        east,
        north,
        0.4,
        target_easting=0,
        target_northing=0,
        depth=0.5,
        m1=1,
        m2=2,
        inclination=90,
        azimuth=0,
    )
    assert value.shape == (3, 4)
    _, jac = mag_jacobian(
        east, north, 0.4, target_easting=0, target_northing=0, depth=0.5, moment=(1, 0, 0), **FIELD
    )
    assert jac.shape == (3, 4, len(MAG_PARAMETERS))


# ---------------------------------------------------------------------------------
# Jacobians
# ---------------------------------------------------------------------------------


def central_difference(function, params, name, step):
    up, down = dict(params), dict(params)
    up[name] += step
    down[name] -= step
    return (function(**up) - function(**down)) / (2.0 * step)


def test_emi_jacobian_matches_finite_differences():
    rng = np.random.default_rng(21)
    east, north, up = random_sensors(rng, 200)
    params = dict(
        target_easting=0.3,
        target_northing=-0.2,
        depth=0.6,
        m1=4.0,
        m2=17.0,
        inclination=63.0,
        azimuth=-37.0,
    )

    def model(**p):
        return emi_response(east, north, up, **p)

    value, jac = emi_jacobian(east, north, up, **params)
    np.testing.assert_allclose(value, model(**params), rtol=1e-12)
    for column, name in enumerate(EMI_PARAMETERS):
        # steps of 1e-6 (m, m⁶ units, degrees): central differences then err by
        # ~h² f''' ≈ 1e-12 relative (truncation) and ~eps/h ≈ 1e-10 (rounding) on
        # this ~1 m geometry, so rtol 1e-6 leaves 4 orders of margin, while a wrong
        # term in the analytic Jacobian gives an O(1) error.
        numeric = central_difference(model, params, name, 1e-6)
        if name in ("inclination", "azimuth"):
            numeric = numeric * 180.0 / np.pi  # the Jacobian is per radian
        scale = np.abs(numeric).max()
        np.testing.assert_allclose(
            jac[:, column], numeric, rtol=1e-6, atol=1e-6 * scale, err_msg=name
        )


def test_mag_jacobian_matches_finite_differences():
    rng = np.random.default_rng(22)
    east, north, up = random_sensors(rng, 200)
    params = dict(
        target_easting=-0.4,
        target_northing=0.1,
        depth=0.8,
        moment_e=0.4,
        moment_n=-0.9,
        moment_u=0.3,
    )

    def model(**p):
        moment = (p.pop("moment_e"), p.pop("moment_n"), p.pop("moment_u"))
        return mag_anomaly(east, north, up, moment=moment, **p, **FIELD)

    moment = (params["moment_e"], params["moment_n"], params["moment_u"])
    geometry = {k: params[k] for k in MAG_PARAMETERS[:3]}
    value, jac = mag_jacobian(east, north, up, moment=moment, **geometry, **FIELD)
    np.testing.assert_allclose(value, model(**params), rtol=1e-12)
    for column, name in enumerate(MAG_PARAMETERS):
        # same error budget as the EMI check above
        numeric = central_difference(model, params, name, 1e-6)
        scale = np.abs(numeric).max()
        np.testing.assert_allclose(
            jac[:, column], numeric, rtol=1e-6, atol=1e-6 * scale, err_msg=name
        )


# ---------------------------------------------------------------------------------
# Fits
# ---------------------------------------------------------------------------------


def axis_angle(fit_params, truth):
    """Angle (degrees) between fitted and true axes, a and -a being the same."""
    a = unit_axis(fit_params["inclination"], fit_params["azimuth"])
    b = unit_axis(truth["inclination"], truth["azimuth"])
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
    assert 0.0 <= p["azimuth"] < 180.0 and 0.0 <= p["inclination"] <= 180.0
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
    moment = 0.8 * unit_axis(target["inclination"], target["azimuth"])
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
    if target["inclination"] == 90.0:  # the azimuth of a vertical moment is undefined
        assert p["inclination"] == pytest.approx(90.0, abs=1e-4)
        assert p["azimuth"] == pytest.approx(target["azimuth"], abs=1e-4)
    else:
        assert p["inclination"] == pytest.approx(0.0, abs=1e-3)


def test_fit_emi_uncertainties_cover_truth_with_noise():
    _, _, east, north = report_grid()
    rng = np.random.default_rng(44)
    for target in (
        TABLE_1[0],
        TABLE_1[4],
        dict(m1=5.0, m2=25.0, inclination=45.0, azimuth=30.0, depth=0.6),
    ):
        truth = dict(target_easting=0.1, target_northing=-0.05, **target)
        clean = emi_response(east, north, EMI_HEIGHT, **truth)
        noise = 0.005 * clean.max()
        data = clean + rng.normal(scale=noise, size=clean.shape)
        fit = fit_emi(east, north, EMI_HEIGHT, data, seed=1)
        for name in EMI_PARAMETERS:
            error = fit.parameters[name] - truth[name]
            if name in ("inclination", "azimuth"):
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
    assert 0 < fit.uncertainties["inclination"] < 10.0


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
        inclination=90.0,
        azimuth=90.0,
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
    report = dict(
        m1=10.0511, m2=20.0966, inclination=0.4996 * 180, azimuth=0.5005 * 180, depth=0.7513
    )
    print("\nFig. 8   truth  report  ours")
    for name, value in report.items():
        print(f"{name:12s} {truth[name]:7.3f} {value:8.4f} {p[name]:8.4f}")
    for name in report:
        ours = abs(p[name] / truth[name] - 1.0)
        theirs = abs(report[name] / truth[name] - 1.0)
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
    # 3 screened informed starts, the user's, no random ones, 2 turned-axis restarts
    assert fit.n_starts == 6
    np.testing.assert_allclose(fit.predict(east, north, EMI_HEIGHT), data, atol=1e-8)


def test_fit_multi_separates_overlapping_targets():
    grid_easting, grid_northing, east, north = report_grid(north=(-1.5, 2.5))
    shallow = dict(
        target_easting=0.0,
        target_northing=0.0,
        depth=0.3,
        m1=10.0,
        m2=40.0,
        inclination=90.0,
        azimuth=90.0,
    )
    deep = dict(
        target_easting=0.25,
        target_northing=0.76,
        depth=0.7,
        m1=30.0,
        m2=120.0,
        inclination=90.0,
        azimuth=0.0,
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


# ---------------------------------------------------------------------------------
# Bad input: SurveyError subclasses naming the value, the rule and the fix
# ---------------------------------------------------------------------------------


def test_bad_input_messages():
    good = dict(
        target_easting=0.0,
        target_northing=0.0,
        depth=0.5,
        m1=1.0,
        m2=2.0,
        inclination=90.0,
        azimuth=0.0,
    )
    with pytest.raises(ValueRangeError, match=r"depth must lie in \(0.0, inf\] m, got -0.5.*Fix"):
        emi_response(0.0, 0.0, 0.0, **dict(good, depth=-0.5))
    with pytest.raises(ValueRangeError, match="inclination must lie in"):
        emi_response(0.0, 0.0, 0.0, **dict(good, inclination=200.0))
    with pytest.raises(ValueRangeError, match="field_inclination must lie in"):
        mag_anomaly(
            0.0,
            0.0,
            0.0,
            target_easting=0,
            target_northing=0,
            depth=1,
            moment=(0, 0, 1),
            field_inclination=95.0,
            field_declination=0.0,
        )
    with pytest.raises(ValueRangeError, match="moment must be 3 finite numbers"):
        mag_anomaly(
            0.0, 0.0, 0.0, target_easting=0, target_northing=0, depth=1, moment=(0, 1), **FIELD
        )
    with pytest.raises(ValueRangeError, match="northing of sensor 1 .* is nan"):
        emi_response([0.0, 1.0], [0.0, np.nan], 0.0, **good)
    with pytest.raises(ValueRangeError, match="sit exactly on the target"):
        emi_response(0.0, 0.0, -0.5, **good)
    with pytest.raises(ColumnError, match="broadcast to one shape"):
        emi_response(np.zeros(3), np.zeros(4), 0.0, **good)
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
    # all of them are the project's one family of bad-input errors, and ValueErrors
    assert issubclass(ValueRangeError, SurveyError) and issubclass(SurveyError, ValueError)


def test_option_constants():
    assert KINDS == ("emi", "mag")
    assert CRITERIA == ("bic", "aic")
    assert BACKGROUND_METHODS == ("median", "plane")
    assert set(dipole.__all__) >= {"fit_emi", "fit_mag", "fit_multi", "remove_background"}


def test_kernels_run_without_jit():
    """The kernels are plain Python too: NUMBA_DISABLE_JIT=1 gives the same numbers."""
    script = textwrap.dedent(
        """
        import numpy as np
        from processing.dipole import emi_jacobian, mag_jacobian
        e, n = np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 4))
        v, j = emi_jacobian(e, n, 0.4, target_easting=0.1, target_northing=0.0, depth=0.5,
                            m1=2.0, m2=9.0, inclination=60.0, azimuth=30.0)
        w, k = mag_jacobian(e, n, 0.4, target_easting=0.1, target_northing=0.0, depth=0.5,
                            moment=(0.1, 0.2, -0.3), field_inclination=60.0,
                            field_declination=5.0)
        print(repr(np.concatenate([v.ravel(), j.ravel(), w.ravel(), k.ravel()]).tolist()))
        """
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    )
    plain = np.array(eval(out.stdout))
    e, n = np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 4))
    v, j = emi_jacobian(
        e,
        n,
        0.4,
        target_easting=0.1,
        target_northing=0.0,
        depth=0.5,
        m1=2.0,
        m2=9.0,
        inclination=60.0,
        azimuth=30.0,
    )
    w, k = mag_jacobian(
        e,
        n,
        0.4,
        target_easting=0.1,
        target_northing=0.0,
        depth=0.5,
        moment=(0.1, 0.2, -0.3),
        field_inclination=60.0,
        field_declination=5.0,
    )
    jitted = np.concatenate([v.ravel(), j.ravel(), w.ravel(), k.ravel()])
    np.testing.assert_allclose(plain, jitted, rtol=1e-12, atol=1e-12 * np.abs(jitted).max())
