"""The angle contract of the dipole models (docs/conventions.md, "Angles"), checked independently.

A target axis is ``axis_azimuth`` (degrees clockwise from grid north) and
``axis_inclination`` (degrees below the horizontal, positive down). The references here
share no code with ``processing.dipoles``: the unit vector is written out by hand, the
dipole formulas are numpy, the derivatives are central differences, and the symmetry
test only turns the survey.
"""

import math

import numpy as np
import pyogrio
import pytest

from processing.dipoles import (
    EMI_PARAMETERS,
    emi_jacobian,
    emi_response,
    fit_emi,
    fit_mag,
    mag_anomaly_induced,
)
from processing.io import write_geopackage
from processing.simulation import BuriedTarget, realistic_survey, target_table
from processing.workflow import process_survey

MU0_4PI = 1e-7
FIELD = (65.0, 2.0)


def sensors(rng, n=400):
    return rng.uniform(-1.5, 1.5, n), rng.uniform(-1.5, 1.5, n), rng.uniform(0.3, 0.5, n)


def numpy_emi(east, north, up, target, depth, m1, m2, axis):
    """hᵀ M h with M = m1 I + (m2 - m1) a aᵀ and h = (3 r̂ (r̂·ẑ) - ẑ) / r³."""
    r = np.stack([east - target[0], north - target[1], up + depth], axis=-1)
    dist = np.linalg.norm(r, axis=-1, keepdims=True)
    rhat = r / dist
    h = (3.0 * rhat * rhat[..., 2:3] - np.array([0.0, 0.0, 1.0])) / dist**3
    tensor = m1 * np.eye(3) + (m2 - m1) * np.outer(axis, axis)
    return np.einsum("...i,ij,...j->...", h, tensor, h)


def numpy_total_field(east, north, up, target, depth, moment, inclination, declination):
    east, north, up = np.broadcast_arrays(east, north, up)
    r = np.stack([east - target[0], north - target[1], up + depth], axis=-1)
    dist = np.linalg.norm(r, axis=-1, keepdims=True)
    rhat = r / dist
    b = MU0_4PI * (3.0 * (rhat @ moment)[..., None] * rhat - moment) / dist**3
    i, d = np.radians(inclination), np.radians(declination)
    return 1e9 * b @ np.array([np.cos(i) * np.sin(d), np.cos(i) * np.cos(d), -np.sin(i)])


#: One EMI target under the sensors (m, mV·m⁶); the tests vary only its axis.
EMI_TARGET = dict(target_easting=0.2, target_northing=-0.1, depth=0.6, m1=3.0, m2=25.0)


def test_an_axis_pointing_north_and_30_degrees_down_is_the_explicit_unit_vector():
    rng = np.random.default_rng(30)
    east, north, up = sensors(rng)
    # north-down at 30°: (east, north, up) = (0, cos 30°, -sin 30°), written out by hand
    axis = np.array([0.0, math.cos(math.radians(30.0)), -math.sin(math.radians(30.0))])
    ours = emi_response(
        east,
        north,
        up,
        **EMI_TARGET,
        axis_inclination=30.0,
        axis_azimuth=0.0,
    )
    reference = numpy_emi(east, north, up, (0.2, -0.1), 0.6, 3.0, 25.0, axis)
    # rtol 1e-10: the two differ only by rounding of a few dozen flops
    np.testing.assert_allclose(ours, reference, rtol=1e-10)
    # the axis is a line: the other end (south, 30° up) is the same EMI target
    other_end = emi_response(
        east,
        north,
        up,
        **EMI_TARGET,
        axis_inclination=-30.0,
        axis_azimuth=180.0,
    )
    np.testing.assert_allclose(other_end, reference, rtol=1e-10)
    # a magnetic moment along the same axis is a vector: its end matters
    induced = mag_anomaly_induced(
        east,
        north,
        up,
        target_easting=0.2,
        target_northing=-0.1,
        depth=0.6,
        axis_inclination=30.0,
        axis_azimuth=0.0,
        amplitude=0.7,
        field_inclination=FIELD[0],
        field_declination=FIELD[1],
    )
    expected = numpy_total_field(east, north, up, (0.2, -0.1), 0.6, 0.7 * axis, *FIELD)
    np.testing.assert_allclose(induced, expected, rtol=1e-10, atol=1e-12)
    # east is azimuth 90: the axis (1, 0, 0) in (east, north, up)
    east_axis = emi_response(
        east,
        north,
        up,
        **EMI_TARGET,
        axis_inclination=0.0,
        axis_azimuth=90.0,
    )
    np.testing.assert_allclose(
        east_axis, numpy_emi(east, north, up, (0.2, -0.1), 0.6, 3.0, 25.0, [1, 0, 0]), rtol=1e-10
    )


def test_emi_jacobian_angle_columns_are_per_degree():
    rng = np.random.default_rng(31)
    east, north, up = sensors(rng, 200)
    params = dict(
        target_easting=0.1,
        target_northing=0.2,
        depth=0.5,
        m1=4.0,
        m2=30.0,
        axis_inclination=35.0,
        axis_azimuth=250.0,
    )
    _, jac = emi_jacobian(east, north, up, **params)
    for name in ("axis_inclination", "axis_azimuth"):
        step = 1e-3  # degrees: truncation ~ step² f''' and rounding ~ eps/step, both ≪ 1e-6
        up_, down = dict(params), dict(params)
        up_[name] += step
        down[name] -= step
        numeric = (emi_response(east, north, up, **up_) - emi_response(east, north, up, **down)) / (
            2.0 * step
        )
        column = jac[:, EMI_PARAMETERS.index(name)]
        np.testing.assert_allclose(column, numeric, rtol=1e-6, atol=1e-6 * np.abs(numeric).max())


def _rotate_clockwise(east, north):
    """Turn points 90° clockwise seen from above about the origin: north goes to east."""
    return north, -east


def test_turning_survey_and_target_90_degrees_clockwise_turns_the_fitted_azimuth_90_clockwise():
    e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.25), np.arange(-1.5, 1.51, 0.05))
    e, n = e.ravel(), n.ravel()
    target = dict(depth=0.6, m1=5.0, m2=30.0, axis_inclination=25.0)
    data = emi_response(
        e, n, 0.4, target_easting=0.2, target_northing=0.1, axis_azimuth=30.0, **target
    )
    fit = fit_emi(e, n, 0.4, data, n_starts=2)
    # the same survey and target, both turned: the data are the same numbers
    te, tn = _rotate_clockwise(0.2, 0.1)
    e2, n2 = _rotate_clockwise(e, n)
    turned_data = emi_response(
        e2, n2, 0.4, target_easting=te, target_northing=tn, axis_azimuth=120.0, **target
    )
    np.testing.assert_allclose(turned_data, data, rtol=1e-9)
    turned = fit_emi(e2, n2, 0.4, turned_data, n_starts=2)
    p, q = fit.parameters, turned.parameters
    assert p["axis_azimuth"] == pytest.approx(30.0, abs=1e-4)
    assert q["axis_azimuth"] == pytest.approx(120.0, abs=1e-4)
    turn = (q["axis_azimuth"] - p["axis_azimuth"]) % 180.0
    assert turn == pytest.approx(90.0, abs=1e-4)
    assert q["axis_inclination"] == pytest.approx(p["axis_inclination"], abs=1e-4)
    assert p["axis_inclination"] == pytest.approx(25.0, abs=1e-4)
    assert (q["target_easting"], q["target_northing"]) == pytest.approx((te, tn), abs=1e-6)


def test_a_magnetic_moment_direction_is_reported_in_the_same_senses():
    e, n = np.meshgrid(np.arange(-2, 2.01, 0.5), np.arange(-2, 2.01, 0.1))
    # a moment pointing east-north-east (azimuth 70°) and 40° down, written out by hand
    inc, az = math.radians(40.0), math.radians(70.0)
    moment = 0.6 * np.array(
        [math.cos(inc) * math.sin(az), math.cos(inc) * math.cos(az), -math.sin(inc)]
    )
    data = numpy_total_field(e, n, 0.3, (0.1, -0.2), 0.7, moment, *FIELD)
    fit = fit_mag(e, n, 0.3, data, field_inclination=FIELD[0], field_declination=FIELD[1])
    p = fit.parameters
    assert p["axis_inclination"] == pytest.approx(40.0, abs=1e-4)
    assert p["axis_azimuth"] == pytest.approx(70.0, abs=1e-4)
    assert p["amplitude"] == pytest.approx(0.6, rel=1e-6)


def test_dipole_fits_layer_columns_round_trip_through_a_geopackage(tmp_path):
    # one horizontal EMI target whose axis lies 30° clockwise of the passes; the passes
    # run at azimuth 20°, so its axis_azimuth is 50° clockwise from grid north
    targets = [BuriedTarget(3.0, 1.25, 0.5, 6.0, 40.0, 0.0, 30.0, 0.5)]
    sim = realistic_survey(
        sigma2=1e-6,
        seed=3,
        targets=targets,
        n_passes=6,
        pass_length=6.0,
        azimuth=20.0,
        origin=(500300.0, 4400700.0),
        field=FIELD,
    )
    truth = target_table(targets, azimuth=20.0, origin=(500300.0, 4400700.0))
    assert truth["axis_azimuth"].iloc[0] == pytest.approx(50.0)
    result = process_survey(
        sim.to_survey(),
        emi_channel="EM61",
        emi_height=0.4,
        mag_channel="MAG",
        mag_height=0.3,
        field_inclination=FIELD[0],
        field_declination=FIELD[1],
    )
    out = write_geopackage(
        tmp_path / "s.gpkg", result.survey, result.correction, result.grids, result.fits
    )
    layer = pyogrio.read_dataframe(out, layer="dipole_fits", read_geometry=False)
    columns = {c.lower() for c in layer.columns}
    names = {"axis_inclination", "axis_azimuth", "axis_inclination_sd", "axis_azimuth_sd"}
    assert names <= columns
    assert not {"inclination", "azimuth", "inclination_sd", "azimuth_sd"} & columns
    for name in names:
        np.testing.assert_allclose(layer[name].to_numpy(float), result.fits[name].to_numpy(float))
    emi = layer[layer["kind"] == "emi"]
    assert ((emi["axis_azimuth"] >= 0) & (emi["axis_azimuth"] < 180)).all()
    assert ((layer["axis_inclination"] >= -90) & (layer["axis_inclination"] <= 90)).all()
    # the EMI fit nearest the target has its axis: 50° from north, horizontal
    nearest = emi.iloc[
        int(np.argmin(np.hypot(emi["target_easting"] - truth["target_easting"].iloc[0],
                               emi["target_northing"] - truth["target_northing"].iloc[0])))
    ]  # fmt: skip
    assert nearest["axis_azimuth"] == pytest.approx(50.0, abs=10.0)
    assert nearest["axis_inclination"] == pytest.approx(0.0, abs=10.0)
