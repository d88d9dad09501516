"""Dipole forward models and analytic Jacobians for EMI and magnetic data.

Two sensor models from the report (section 2.4):

- **EMI (EM61)**: the response of a target with polarisability tensor
  ``M = m1 I + (m2 - m1) a aᵀ`` (the report's ``m = [m1, m1, m2]``) seen by a
  vertical transmitter/receiver coil pair, ``V = hᵀ M h`` with
  ``h = (3 r̂ (r̂·ẑ) - ẑ) / |r|³`` and ``r`` from the target to the sensor.
  ``V`` is in the instrument's unit (mV); ``m1`` and ``m2`` carry mV·m⁶.
- **Magnetometer**: the total-field anomaly (nT) of a point dipole with moment
  (east, north, up) in A·m², projected on the direction of the Earth's field.

Conventions (axes, depth, angles, units): ``docs/conventions.md``. A target axis is
given by ``axis_azimuth`` (degrees clockwise from grid north) and ``axis_inclination``
(degrees below the horizontal, positive down), the unit vector
``a = (cos I sin A, cos I cos A, -sin I)`` in (east, north, up). The kernels work in the
report's θ (from the upward vertical) and φ (counter-clockwise from east) in radians;
:func:`kernel_angles` and :func:`public_angles` are the one conversion between the two.

The public functions are thin validating wrappers around the pure numba kernels of
:mod:`processing.dipoles._kernels`.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_number
from ..errors import ColumnError, ValueRangeError
from ._kernels import (
    emi_forward_parallel,
    emi_forward_serial,
    emi_jacobian_jit,
    mag_forward_parallel,
    mag_forward_serial,
    mag_jacobian_jit,
)

__all__ = [
    "AZIMUTH_RANGE",
    "EMI_PARAMETERS",
    "INCLINATION_RANGE",
    "KINDS",
    "MAG_PARAMETERS",
    "emi_jacobian",
    "emi_response",
    "mag_anomaly",
    "mag_anomaly_induced",
    "mag_jacobian",
]


#: Parameters of one EMI dipole, in the order of Jacobian columns and covariances.
EMI_PARAMETERS = (
    "target_easting",
    "target_northing",
    "depth",
    "m1",
    "m2",
    "axis_inclination",
    "axis_azimuth",
)


#: Parameters of one magnetic dipole, in the order of Jacobian columns and covariances.
MAG_PARAMETERS = (
    "target_easting",
    "target_northing",
    "depth",
    "moment_e",
    "moment_n",
    "moment_u",
)


#: Valid range (degrees) of a target axis inclination, below the horizontal, positive down.
INCLINATION_RANGE = (-90.0, 90.0)


#: Valid range (degrees) of a target axis azimuth, clockwise from grid north (0 to 360,
#: and negative turns accepted on input).
AZIMUTH_RANGE = (-360.0, 360.0)


#: Valid range (degrees) of the Earth's field inclination, positive downward.
FIELD_INCLINATION_RANGE = (-90.0, 90.0)


#: Valid range (degrees) of the Earth's field declination, clockwise from north.
FIELD_DECLINATION_RANGE = (-360.0, 360.0)


#: Below this many points the serial kernels win over thread start-up.
_PARALLEL_THRESHOLD = 20_000


PARAMETER_NAMES = {"emi": EMI_PARAMETERS, "mag": MAG_PARAMETERS}


def sensor_arrays(easting, northing, upward):
    """Broadcast the sensor coordinates to one shape; return (shape, three 1-D float arrays)."""
    arrays = []
    for name, values in (("easting", easting), ("northing", northing), ("upward", upward)):
        try:
            arrays.append(np.asarray(values, dtype=np.float64))
        except (TypeError, ValueError) as error:
            raise ColumnError(
                f"{name} must be numbers (m), got {type(values).__name__}: {error}",
                column=name,
                fix="pass numeric arrays or scalars in metres",
            ) from None
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        raise ColumnError(
            "easting, northing and upward must broadcast to one shape, got shapes "
            + ", ".join(str(a.shape) for a in arrays),
            fix="pass arrays of the same shape (upward may be a scalar)",
        ) from None
    # ravel() keeps a view of contiguous input and copies broadcast or strided input,
    # so the kernels always see writeable C-contiguous 1-D float64 arrays.
    flat = tuple(
        a.ravel() if a.shape == shape else np.broadcast_to(a, shape).ravel() for a in arrays
    )
    return shape, flat


def _check_finite_arrays(arrays, names):
    """Raise on the first non-finite coordinate (only called after a kernel found one)."""
    for name, values in zip(names, arrays, strict=True):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ValueRangeError(
                f"{name} of sensor {bad[0]} (0-based) is {values[bad[0]]}; "
                f"{bad.size} sensor(s) have a non-finite {name}",
                column=name,
                fix="drop the rows without a position before modelling",
            )


def _depth(value):
    return check_number(
        "depth",
        value,
        low=0.0,
        low_open=True,
        unit=" m",
        fix="give the depth below upward = 0 in metres, positive downward",
    )


def kernel_angles(axis_inclination, axis_azimuth):
    """The report's (θ, φ) in radians of an axis given in degrees: the one conversion in.

    θ = 90° + axis_inclination (from the upward vertical), φ = 90° − axis_azimuth
    (counter-clockwise from east); ``docs/conventions.md``, "The report's angles".

    Examples
    --------
    >>> [round(math.degrees(x), 9) for x in kernel_angles(30.0, 0.0)]
    [120.0, 90.0]
    """
    return math.radians(90.0 + axis_inclination), math.radians(90.0 - axis_azimuth)


def public_angles(theta, phi):
    """(axis_inclination, axis_azimuth) in degrees of the report's (θ, φ) in radians.

    The inverse of :func:`kernel_angles` for θ in [0, π]; the azimuth is in [0°, 360°).

    Examples
    --------
    >>> [round(x, 9) for x in public_angles(math.radians(120.0), math.radians(90.0))]
    [30.0, 0.0]
    """
    azimuth = (90.0 - math.degrees(phi)) % 360.0
    return math.degrees(theta) - 90.0, 0.0 if azimuth >= 360.0 else azimuth


def canonical_axis(axis_inclination, axis_azimuth):
    """The end of an EMI axis (a line) with azimuth in [0°, 180°): ``a`` and ``-a`` are one target.

    Returns (axis_inclination in [−90°, 90°], axis_azimuth in [0°, 180°), sign), ``sign``
    = −1 when the other end was taken (the inclination changed sign).

    Examples
    --------
    >>> canonical_axis(20.0, 250.0)
    (-20.0, 70.0, -1.0)
    """
    azimuth = axis_azimuth % 360.0
    if azimuth >= 180.0:
        azimuth -= 180.0
        axis_inclination, sign = -axis_inclination, -1.0
    else:
        sign = 1.0
    return axis_inclination, (0.0 if azimuth >= 180.0 else azimuth), sign


def axis_vector(axis_inclination, axis_azimuth):
    """Unit vector (east, north, up) of an axis: ``(cos I sin A, cos I cos A, -sin I)``."""
    inclination = check_number(
        "axis_inclination",
        axis_inclination,
        low=-90.0,
        high=90.0,
        unit=" deg",
        fix="give the axis inclination in degrees below the horizontal (positive down)",
    )
    azimuth = check_number(
        "axis_azimuth",
        axis_azimuth,
        low=-360.0,
        high=360.0,
        unit=" deg",
        fix="give the axis azimuth in degrees clockwise from grid north",
    )
    inc, az = math.radians(inclination), math.radians(azimuth)
    return (math.cos(inc) * math.sin(az), math.cos(inc) * math.cos(az), -math.sin(inc))


def field_direction(field_inclination, field_declination):
    """Unit vector (east, north, up) of the main field; inclination positive downward."""
    inc = math.radians(
        check_number("field_inclination", field_inclination, low=-90.0, high=90.0, unit=" deg")
    )
    dec = math.radians(
        check_number("field_declination", field_declination, low=-360.0, high=360.0, unit=" deg")
    )
    return np.array([math.cos(inc) * math.sin(dec), math.cos(inc) * math.cos(dec), -math.sin(inc)])


def _run_forward(serial, parallel, flat, args, shape):
    """Run a forward kernel (parallel on large inputs) and raise on non-finite output."""
    out = np.empty(flat[0].size)
    kernel = parallel if flat[0].size >= _PARALLEL_THRESHOLD else serial
    bad = kernel(*flat, *args, out)
    if bad:
        _check_finite_arrays(flat, ("easting", "northing", "upward"))
        raise ValueRangeError(
            f"{bad} sensor(s) sit exactly on the target, where a dipole field is singular",
            fix="check depth and the sensor heights (upward)",
        )
    return out.reshape(shape)


def emi_response(
    easting,
    northing,
    upward,
    *,
    target_easting,
    target_northing,
    depth,
    m1,
    m2,
    axis_inclination,
    axis_azimuth,
):
    """EM61-style response of a dipole target, ``hᵀ M h``.

    Parameters
    ----------
    easting, northing, upward : array_like
        Sensor coordinates (m); broadcast against each other.
    target_easting, target_northing : float
        Horizontal position of the target (m).
    depth : float
        Depth of the target below ``upward = 0`` (m, > 0); the target sits at
        ``upward = -depth``.
    m1, m2 : float
        Transverse and axial polarisabilities (instrument unit · m⁶, e.g. mV·m⁶);
        the report's ``m = [m1, m1, m2]``.
    axis_inclination : float
        Inclination of the target axis below the horizontal (degrees, positive down,
        -90 to 90).
    axis_azimuth : float
        Azimuth of the target axis clockwise from grid north (degrees). The axis is a
        line: (axis_inclination, axis_azimuth) and (-axis_inclination,
        axis_azimuth + 180) give the same response.

    Returns
    -------
    response : ndarray
        Response at every sensor, shaped like the broadcast coordinates, in the
        unit of ``m1`` and ``m2`` divided by m⁶ (mV).

    Examples
    --------
    A vertical target 1 m below the sensor: ``h = 2ẑ``, so ``hᵀMh = 4 m``.

    >>> float(emi_response(0.0, 0.0, 0.0, target_easting=0.0, target_northing=0.0,
    ...                    depth=1.0, m1=5.0, m2=5.0, axis_inclination=90.0, axis_azimuth=0.0))
    20.0
    """
    shape, flat = sensor_arrays(easting, northing, upward)
    ax, ay, az = axis_vector(axis_inclination, axis_azimuth)
    args = (
        check_number("target_easting", target_easting, unit=" m"),
        check_number("target_northing", target_northing, unit=" m"),
        -_depth(depth),
        check_number("m1", m1),
        check_number("m2", m2),
        ax,
        ay,
        az,
    )
    return _run_forward(emi_forward_serial, emi_forward_parallel, flat, args, shape)


def mag_anomaly(
    easting,
    northing,
    upward,
    *,
    target_easting,
    target_northing,
    depth,
    moment,
    field_inclination,
    field_declination,
):
    """Total-field anomaly of a point magnetic dipole.

    The dipole's field is projected on the main-field direction
    ``(cos I sin D, cos I cos D, -sin I)`` (east, north, up), which is the
    anomaly a total-field magnetometer measures when the anomaly is small
    next to the main field.

    Parameters
    ----------
    easting, northing, upward : array_like
        Sensor coordinates (m); broadcast against each other.
    target_easting, target_northing : float
        Horizontal position of the dipole (m).
    depth : float
        Depth below ``upward = 0`` (m, > 0).
    moment : sequence of 3 floats
        Magnetic moment (east, north, up) in A·m².
    field_inclination : float
        Inclination of the Earth's field (degrees, positive downward, -90 to 90).
    field_declination : float
        Declination of the Earth's field (degrees, clockwise from north).

    Returns
    -------
    anomaly : ndarray
        Total-field anomaly (nT), shaped like the broadcast coordinates.

    Examples
    --------
    At the pole, 1 m above a 1 A·m² dipole pointing down the field:
    ``2 μ0/4π m / d³ = 200 nT``.

    >>> round(float(mag_anomaly(0.0, 0.0, 0.0, target_easting=0.0, target_northing=0.0,
    ...       depth=1.0, moment=(0.0, 0.0, -1.0), field_inclination=90.0,
    ...       field_declination=0.0)), 9)
    200.0
    """
    shape, flat = sensor_arrays(easting, northing, upward)
    moment = np.asarray(moment, dtype=np.float64)
    if moment.shape != (3,) or not np.all(np.isfinite(moment)):
        raise ValueRangeError(
            f"moment must be 3 finite numbers (east, north, up) in A·m², got {moment.tolist()}",
            fix="pass moment=(moment_e, moment_n, moment_u)",
        )
    fe, fn, fu = field_direction(field_inclination, field_declination)
    args = (
        check_number("target_easting", target_easting, unit=" m"),
        check_number("target_northing", target_northing, unit=" m"),
        -_depth(depth),
        moment[0],
        moment[1],
        moment[2],
        fe,
        fn,
        fu,
    )
    return _run_forward(mag_forward_serial, mag_forward_parallel, flat, args, shape)


def mag_anomaly_induced(
    easting,
    northing,
    upward,
    *,
    target_easting,
    target_northing,
    depth,
    axis_inclination,
    axis_azimuth,
    amplitude,
    field_inclination,
    field_declination,
):
    """Total-field anomaly of a dipole along a target axis: the report's (θ, φ, d) form.

    The moment is ``amplitude · a`` with ``a = (cos I sin A, cos I cos A, -sin I)``
    (east, north, up), the same axis as :func:`emi_response`. The amplitude enters linearly, so the
    fits solve it (and the moment) by linear least squares.

    Parameters
    ----------
    easting, northing, upward : array_like
        Sensor coordinates (m).
    target_easting, target_northing, depth : float
        Target position (m); ``depth`` > 0 below ``upward = 0``.
    axis_inclination, axis_azimuth : float
        Moment direction (degrees): below the horizontal (positive down), and
        clockwise from grid north.
    amplitude : float
        Moment magnitude (A·m²); negative reverses the direction.
    field_inclination, field_declination : float
        Earth's field direction (degrees), as in :func:`mag_anomaly`.

    Returns
    -------
    anomaly : ndarray
        Total-field anomaly (nT).

    Examples
    --------
    >>> round(float(mag_anomaly_induced(0.0, 0.0, 0.0, target_easting=0.0,
    ...       target_northing=0.0, depth=1.0, axis_inclination=90.0, axis_azimuth=0.0,
    ...       amplitude=1.0, field_inclination=90.0, field_declination=0.0)), 9)
    200.0
    """
    axis = axis_vector(axis_inclination, axis_azimuth)
    amplitude = check_number("amplitude", amplitude, unit=" A·m²")
    return mag_anomaly(
        easting,
        northing,
        upward,
        target_easting=target_easting,
        target_northing=target_northing,
        depth=depth,
        moment=tuple(amplitude * c for c in axis),
        field_inclination=field_inclination,
        field_declination=field_declination,
    )


def _jacobian(kind, flat, shape, params, direction=None):
    n = flat[0].size
    size = len(PARAMETER_NAMES[kind])
    value = np.zeros(n)
    jac = np.empty((n, size))
    if kind == "emi":
        emi_jacobian_jit(*flat, params, value, jac, 0)
    else:
        mag_jacobian_jit(*flat, params, direction, value, jac, 0)
    if not np.all(np.isfinite(value)):
        _check_finite_arrays(flat, ("easting", "northing", "upward"))
        raise ValueRangeError(
            "a sensor sits exactly on the target, where a dipole field is singular",
            fix="check depth and the sensor heights (upward)",
        )
    return value.reshape(shape), jac.reshape(*shape, size)


def emi_jacobian(
    easting,
    northing,
    upward,
    *,
    target_easting,
    target_northing,
    depth,
    m1,
    m2,
    axis_inclination,
    axis_azimuth,
):
    """Analytic Jacobian of :func:`emi_response` with respect to its seven parameters.

    Parameters
    ----------
    easting, northing, upward : array_like
        Sensor coordinates (m).
    target_easting, target_northing, depth, m1, m2, axis_inclination, axis_azimuth
        As in :func:`emi_response` (angles in degrees).

    Returns
    -------
    response : ndarray
        The response (mV), shaped like the broadcast coordinates.
    jacobian : ndarray
        Shape ``coordinates.shape + (7,)``; the last axis follows
        :data:`EMI_PARAMETERS`. Units: mV/m for the position and depth columns,
        1/m⁶ for ``m1`` and ``m2``, and mV per **degree** for the two angles.

    Examples
    --------
    >>> value, jac = emi_jacobian([0.0, 0.5], 0.0, 0.4, target_easting=0.0,
    ...     target_northing=0.0, depth=0.5, m1=1.0, m2=4.0, axis_inclination=0.0,
    ...     axis_azimuth=90.0)
    >>> jac.shape
    (2, 7)
    """
    shape, flat = sensor_arrays(easting, northing, upward)
    axis_vector(axis_inclination, axis_azimuth)
    theta, phi = kernel_angles(float(axis_inclination), float(axis_azimuth))
    params = np.array(
        [
            check_number("target_easting", target_easting, unit=" m"),
            check_number("target_northing", target_northing, unit=" m"),
            _depth(depth),
            check_number("m1", m1),
            check_number("m2", m2),
            theta,
            phi,
        ]
    )
    value, jac = _jacobian("emi", flat, shape, params)
    # per radian of (θ, φ) -> per degree of (axis_inclination, axis_azimuth):
    # dθ/dI = +1, dφ/dA = -1
    jac[..., 5] *= math.pi / 180.0
    jac[..., 6] *= -math.pi / 180.0
    return value, jac


def mag_jacobian(
    easting,
    northing,
    upward,
    *,
    target_easting,
    target_northing,
    depth,
    moment,
    field_inclination,
    field_declination,
):
    """Analytic Jacobian of :func:`mag_anomaly` with respect to position, depth and moment.

    Parameters
    ----------
    easting, northing, upward : array_like
        Sensor coordinates (m).
    target_easting, target_northing, depth, moment, field_inclination, field_declination
        As in :func:`mag_anomaly`.

    Returns
    -------
    anomaly : ndarray
        Total-field anomaly (nT), shaped like the broadcast coordinates.
    jacobian : ndarray
        Shape ``coordinates.shape + (6,)`` following :data:`MAG_PARAMETERS`:
        nT/m for position and depth, nT/(A·m²) for the moment components.

    Examples
    --------
    >>> value, jac = mag_jacobian(0.0, 0.0, 0.0, target_easting=0.0, target_northing=0.0,
    ...     depth=1.0, moment=(0.0, 0.0, -1.0), field_inclination=90.0, field_declination=0.0)
    >>> round(float(jac[2]), 6)  # d(anomaly)/d(depth) = -3 · 200 nT / 1 m
    -600.0
    """
    shape, flat = sensor_arrays(easting, northing, upward)
    moment = np.asarray(moment, dtype=np.float64)
    if moment.shape != (3,) or not np.all(np.isfinite(moment)):
        raise ValueRangeError(
            f"moment must be 3 finite numbers (east, north, up) in A·m², got {moment.tolist()}",
            fix="pass moment=(moment_e, moment_n, moment_u)",
        )
    params = np.array(
        [
            check_number("target_easting", target_easting, unit=" m"),
            check_number("target_northing", target_northing, unit=" m"),
            _depth(depth),
            *moment,
        ]
    )
    direction = field_direction(field_inclination, field_declination)
    return _jacobian("mag", flat, shape, params, direction)


#: Sensor models that the fitters and :func:`remove_background` know.
KINDS = ("emi", "mag")
