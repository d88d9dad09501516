"""Tests of processing.dipoles._forward (forward models, Jacobians) against independent references.

References: harmonica's dipole_magnetic, a straightforward NumPy transcription of
the formulas (no code shared with the module), textbook values, symmetries and
central finite differences. The fits are tested in ``test_dipole_fit.py``.
"""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from _helpers import FIELD, TABLE_1, unit_axis

from processing.dipoles import (
    EMI_PARAMETERS,
    MAG_PARAMETERS,
    emi_jacobian,
    emi_response,
    mag_anomaly,
    mag_anomaly_induced,
    mag_jacobian,
)
from processing.dipoles import _forward as forward
from processing.errors import ColumnError, SurveyError, ValueRangeError

MU0_4PI = 1e-7

# ---------------------------------------------------------------------------------
# Independent references: written from the formulas, sharing no code with the module
# ---------------------------------------------------------------------------------


def numpy_emi(east, north, up, te, tn, depth, m1, m2, axis_inclination, axis_azimuth):
    r = np.stack([east - te, north - tn, up + depth], axis=-1)
    dist = np.linalg.norm(r, axis=-1, keepdims=True)
    rhat = r / dist
    z = np.array([0.0, 0.0, 1.0])
    h = (3.0 * rhat * rhat[..., 2:3] - z) / dist**3
    a = unit_axis(axis_inclination, axis_azimuth)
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
    import harmonica as hm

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
    "target",
    TABLE_1 + [dict(m1=30.0, m2=5.0, axis_inclination=-53.0, axis_azimuth=210.0, depth=0.4)],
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
    target = dict(depth=0.6, m1=3.0, m2=12.0, axis_inclination=-30.0, axis_azimuth=70.0)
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
            axis_inclination=-90.0,
            axis_azimuth=90.0,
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
        axis_inclination=-90.0,
        axis_azimuth=90.0,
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
        axis_inclination=-55.0,
        axis_azimuth=40.0,
        **base,
    )
    # rotating sensors and target axis by 180° about the vertical through the target
    rotated = emi_response(
        2 * te - east,
        2 * tn - north,
        up,
        target_easting=te,
        target_northing=tn,
        axis_inclination=-55.0,
        axis_azimuth=220.0,
        **base,
    )
    np.testing.assert_allclose(rotated, value, rtol=1e-12)
    # a and -a are the same target: (I, A) ≡ (-I, A + 180), here A + 180 - 360
    flipped = emi_response(
        east,
        north,
        up,
        target_easting=te,
        target_northing=tn,
        axis_inclination=55.0,
        axis_azimuth=220.0 - 360.0,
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
            axis_inclination=i,
            axis_azimuth=a,
        )
        for i, a in [(-90.0, 90.0), (-20.0, 80.0), (30.0, 290.0)]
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
    # reversed moment, reversed anomaly; the induced form with the axis pointing up
    value = mag_anomaly_induced(
        0.0,
        0.0,
        0.25,
        target_easting=0.0,
        target_northing=0.0,
        depth=0.75,
        axis_inclination=-90.0,
        axis_azimuth=90.0,
        amplitude=1.0,
        field_inclination=90.0,
        field_declination=0.0,
    )
    assert value == pytest.approx(-2.0 * MU0_4PI * 1e9, rel=1e-12)


def test_mag_anomaly_induced_is_moment_along_axis():
    rng = np.random.default_rng(2)
    east, north, up = random_sensors(rng, 50)
    axis = unit_axis(-20.0, 250.0)
    induced = mag_anomaly_induced(
        east,
        north,
        up,
        target_easting=0.1,
        target_northing=0.2,
        depth=0.5,
        axis_inclination=-20.0,
        axis_azimuth=250.0,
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
        axis_inclination=0.0,
        axis_azimuth=90.0,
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
        axis_inclination=-27.0,
        axis_azimuth=127.0,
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
# Bad input: SurveyError subclasses naming the value, the rule and the fix
# ---------------------------------------------------------------------------------


def test_bad_input_messages():
    good = dict(
        target_easting=0.0,
        target_northing=0.0,
        depth=0.5,
        m1=1.0,
        m2=2.0,
        axis_inclination=0.0,
        axis_azimuth=90.0,
    )
    with pytest.raises(ValueRangeError, match=r"depth must be finite and > 0.0 m, got -0.5.*Fix"):
        emi_response(0.0, 0.0, 0.0, **dict(good, depth=-0.5))
    with pytest.raises(ValueRangeError, match=r"axis_inclination must lie in \[-90.0, 90.0\]"):
        emi_response(0.0, 0.0, 0.0, **dict(good, axis_inclination=120.0))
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
    # all of them are the project's one family of bad-input errors, and ValueErrors
    assert issubclass(ValueRangeError, SurveyError) and issubclass(SurveyError, ValueError)


def test_fit_names_are_public_in_dipoles_and_not_forwarded():
    """The fits are public through processing.dipoles, and the forward-model module no longer
    forwards them (no module ``__getattr__``)."""
    import processing.dipoles as dipoles
    from processing.dipoles import _background, _results, _single

    assert dipoles.fit_emi is _single.fit_emi
    assert dipoles.DipoleFit is _results.DipoleFit
    assert dipoles.remove_background is _background.remove_background
    assert {"fit_emi", "fit_multi", "DipoleFit"} <= set(dipoles.__all__)
    assert not hasattr(forward, "fit_multi")
    assert not hasattr(forward, "__getattr__")


def test_kernels_run_without_jit():
    """The kernels are plain Python too: NUMBA_DISABLE_JIT=1 gives the same numbers."""
    script = textwrap.dedent(
        """
        import numpy as np
        from processing.dipoles import emi_jacobian, mag_jacobian
        e, n = np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 4))
        v, j = emi_jacobian(e, n, 0.4, target_easting=0.1, target_northing=0.0, depth=0.5,
                            m1=2.0, m2=9.0, axis_inclination=-30.0, axis_azimuth=60.0)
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
        axis_inclination=-30.0,
        axis_azimuth=60.0,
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


def test_parallel_forward_models_are_their_own_compilations_and_match_serial():
    """numba's cache keys on the function, not on ``parallel=True``: the parallel
    kernels must be separate functions, or the serial build is loaded for both.
    Either way the parallel results must equal the serial kernel's, bit for bit."""
    import numba

    from processing.dipoles import _kernels

    for serial, parallel in (
        (_kernels.mag_forward_serial, _kernels.mag_forward_parallel),
        (_kernels.emi_forward_serial, _kernels.emi_forward_parallel),
    ):
        assert serial.py_func.__qualname__ != parallel.py_func.__qualname__
        assert parallel.targetoptions.get("parallel") is True
    rng = np.random.default_rng(4)
    size = 50_001  # above the threshold of the parallel kernels, not a multiple of threads
    east, north = rng.uniform(-5, 5, size), rng.uniform(-5, 5, size)
    up = rng.uniform(0.2, 0.5, size)
    moment = (0.2, 0.5, -0.6)
    field = dict(field_inclination=65.0, field_declination=-4.0)
    direction = forward.field_direction(65.0, -4.0)
    reference = np.empty(size)
    _kernels.mag_forward_serial(east, north, up, 0.3, -0.2, -0.8, *moment, *direction, reference)
    threads = numba.get_num_threads()
    try:
        for count in sorted({1, threads}):
            numba.set_num_threads(count)
            public = mag_anomaly(
                east, north, up, target_easting=0.3, target_northing=-0.2, depth=0.8,
                moment=moment, **field,
            )  # fmt: skip
            np.testing.assert_array_equal(public, reference)
    finally:
        numba.set_num_threads(threads)
    emi = np.empty(size)
    axis = (0.3, 0.4, np.sqrt(1 - 0.25))
    _kernels.emi_forward_serial(east, north, up, 0.3, -0.2, -0.8, 5.0, 25.0, *axis, emi)
    other = np.empty(size)
    _kernels.emi_forward_parallel(east, north, up, 0.3, -0.2, -0.8, 5.0, 25.0, *axis, other)
    np.testing.assert_array_equal(other, emi)
