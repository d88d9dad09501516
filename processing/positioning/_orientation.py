"""Cart attitude as rotations: Euler angles, interpolation, smoothing and the lever arm.

This module holds the report's section 6: the orientation of the cart body, kept as unit
quaternions (``scipy.spatial.transform.Rotation``), interpolated and smoothed in rotation
space, and used to move the GPS antenna position down its mast to the ground point (the
tilt, or lever-arm, correction). Frames along the GPS track and the attitude estimated
from the track alone when there is no IMU (:func:`tangent_frames`,
:func:`minimal_twist_frames`, :func:`pitch_from_track`, :func:`attitude_from_track`) live
in :mod:`processing.positioning._track_frames`; both are public through
:mod:`processing.positioning`.

Frames and angles
-----------------
World ENU, body forward-right-down, attitude as heading-pitch-roll in degrees: see
``docs/conventions.md``. An attitude is a ``Rotation`` from body to world, and
composition follows scipy: ``(a * b).apply(v)`` is ``a.apply(b.apply(v))``.

Quaternions are only ever handled through ``Rotation`` (which stores them scalar-last,
``[x, y, z, w]``). q and −q are the same rotation (the double cover): interpolation goes
through relative rotations and smoothing through sign-free outer products, so the sign of
an input quaternion never changes a result.

The lever arm
-------------
A point fixed to the cart at body offset ``d`` (FRD, m) from the ground point ``g``
(ENU, m) sits at ``g + R d``, with ``R`` the attitude. :func:`sensor_positions` applies
this to sensors; :func:`lever_arm_correction` inverts it for the antenna,
``g = antenna - R d``.

Examples
--------
A cart facing east on a 5° cross-slope that falls away to its right (south) carries its
1.2 m mast tilted downhill, so the antenna is 1.2 sin 5° = 0.105 m south of the ground
point; the correction moves it back:

>>> att = attitude_from_euler(roll=5.0, pitch=0.0, heading=90.0)
>>> e, n, u = sensor_positions([0.0], [0.0], [0.0], att, mast_offset(1.2))
>>> print(f"{e[0]:.4f} {n[0]:.4f} {u[0]:.4f}")
0.0000 -0.1046 1.1954
>>> e, n, u = lever_arm_correction(e, n, u, att, mast_offset(1.2))
>>> print(f"{abs(e[0]):.4f} {abs(n[0]):.4f} {abs(u[0]):.4f}")
0.0000 0.0000 0.0000
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import ndimage
from scipy.spatial.transform import Rotation, RotationSpline, Slerp

from .._validation import check_float_array, check_rotations
from ..errors import SurveyError, ValueRangeError
from ._filters import WINDOWS, window_taps

__all__ = [
    "INTERPOLATIONS",
    "OUTSIDE",
    "WINDOWS",
    "attitude_from_euler",
    "euler_from_attitude",
    "interpolate_attitude",
    "smooth_attitude",
    "rotation_path_length",
    "mast_offset",
    "lever_arm_correction",
    "sensor_positions",
]

#: Attitude interpolation methods of :func:`interpolate_attitude`.
INTERPOLATIONS = ("slerp", "spline")
#: What :func:`interpolate_attitude` does with times outside the attitude record.
OUTSIDE = ("raise", "mask")

#: NED → ENU: (n, e, d) → (e, n, −d); a proper rotation (180° about (1, 1, 0)/√2).
_NED_TO_ENU = Rotation.from_matrix([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


# --------------------------------------------------------------------------- Euler angles


def attitude_from_euler(roll, pitch, heading):
    """Attitude (body FRD → world ENU) from roll, pitch and heading.

    Parameters
    ----------
    roll : float or array_like
        Roll (degrees), positive right side down.
    pitch : float or array_like
        Pitch (degrees), positive nose up.
    heading : float or array_like
        Heading (degrees) clockwise from north.

    Returns
    -------
    scipy.spatial.transform.Rotation
        One rotation if all three are scalars, otherwise one per element of the
        broadcast arrays (flattened, shape (n,)).

    Examples
    --------
    Facing east, the body's forward axis points east:

    >>> att = attitude_from_euler(0.0, 0.0, 90.0)
    >>> att.apply([1.0, 0.0, 0.0]).round(12) + 0.0
    array([1., 0., 0.])
    """
    arrays = [
        check_float_array(name, a, ndim=None)
        for name, a in (("heading", heading), ("pitch", pitch), ("roll", roll))
    ]
    scalar = all(a.ndim == 0 for a in arrays)
    try:
        arrays = np.broadcast_arrays(*arrays)
    except ValueError:
        raise SurveyError(
            "roll, pitch and heading have shapes that do not broadcast "
            f"({', '.join(str(a.shape) for a in arrays)})",
            fix="pass one value of each per fix, or scalars",
        ) from None
    angles = np.stack([a.reshape(-1) for a in arrays], axis=-1)
    to_ned = Rotation.from_euler("ZYX", angles[0] if scalar else angles, degrees=True)
    return _NED_TO_ENU * to_ned


def euler_from_attitude(attitude):
    """Roll, pitch and heading (degrees) of an attitude; the inverse of :func:`attitude_from_euler`.

    Parameters
    ----------
    attitude : scipy.spatial.transform.Rotation
        Rotation(s) from body FRD to world ENU.

    Returns
    -------
    roll, pitch, heading : float or numpy.ndarray
        Degrees; roll in [-180, 180], pitch in [-90, 90], heading in [0, 360). Floats
        for a single rotation, arrays of shape (n,) otherwise. At pitch ±90° (gimbal
        lock) roll and heading are not separable; roll is then set to 0.

    Examples
    --------
    >>> roll, pitch, heading = euler_from_attitude(attitude_from_euler(2.0, -3.0, 350.0))
    >>> print(f"{roll:.6f} {pitch:.6f} {heading:.6f}")
    2.000000 -3.000000 350.000000
    """
    check_rotations("attitude", attitude)  # validates; the single/stack shape is kept
    to_ned = _NED_TO_ENU.inv() * attitude
    with warnings.catch_warnings():
        # At pitch ±90° scipy warns and sets the third angle (roll) to zero: documented.
        warnings.filterwarnings("ignore", message="Gimbal lock detected")
        angles = np.asarray(to_ned.as_euler("ZYX", degrees=True))
    heading = np.mod(angles[..., 0], 360.0)
    heading = np.where(heading >= 360.0, 0.0, heading)  # mod of a tiny negative gives 360
    pitch, roll = angles[..., 1], angles[..., 2]
    if attitude.single:
        return float(roll), float(pitch), float(heading)
    return roll, pitch, heading


# --------------------------------------------------------------------------- interpolation


def interpolate_attitude(times, attitude, new_times, method="slerp", outside="raise"):
    """Attitude at new times, interpolated in rotation space (an IMU logs at its own rate).

    Parameters
    ----------
    times : array_like
        Times of the attitude records (s), shape (n,), n >= 2, finite and without
        repeats. Unsorted times are sorted (with their rotations).
    attitude : scipy.spatial.transform.Rotation
        The n recorded attitudes. Either sign of each quaternion may be given.
    new_times : array_like
        Times wanted (s), e.g. the GPS fix times, shape (m,). NaN marks a fix without
        a time; it is never valid.
    method : {"slerp", "spline"}
        ``"slerp"``: spherical linear interpolation (``scipy.spatial.transform.Slerp``),
        constant angular rate between records. ``"spline"``: cubic rotation spline with
        continuous angular rate and acceleration
        (``scipy.spatial.transform.RotationSpline``).
    outside : {"raise", "mask"}
        What to do with new times outside ``[min(times), max(times)]`` (or NaN):
        ``"raise"`` a :class:`~processing.errors.SurveyError`, or ``"mask"``: return
        them as invalid, holding the attitude of the nearest end (a placeholder, not an
        estimate; never use it without the mask).

    Returns
    -------
    attitude : scipy.spatial.transform.Rotation
        m rotations.
    valid : numpy.ndarray of bool
        Shape (m,): True where the new time lies within the attitude record.

    Examples
    --------
    Half way between heading 10° and heading 30°:

    >>> att = attitude_from_euler(0.0, 0.0, [10.0, 30.0])
    >>> mid, valid = interpolate_attitude([0.0, 1.0], att, [0.5])
    >>> print(f"{euler_from_attitude(mid)[2][0]:.6f}", valid)
    20.000000 [ True]
    """
    if method not in INTERPOLATIONS:
        raise SurveyError(
            f"unknown attitude interpolation {method!r}",
            fix=f"choose one of {', '.join(INTERPOLATIONS)}",
        )
    if outside not in OUTSIDE:
        raise SurveyError(f"unknown outside={outside!r}", fix=f"choose one of {', '.join(OUTSIDE)}")
    t = check_float_array("times", times)
    attitude = check_rotations("attitude", attitude, min_len=2)
    if t.size != len(attitude):
        raise SurveyError(
            f"times has {t.size} values but attitude has {len(attitude)} rotations",
            fix="pass one time per attitude record",
        )
    order = np.argsort(t, kind="stable")
    t_sorted = t[order]
    repeats = np.flatnonzero(np.diff(t_sorted) == 0)
    if repeats.size:
        first = order[repeats[0]], order[repeats[0] + 1]
        raise SurveyError(
            f"attitude times repeat: records {first[0]} and {first[1]} are both at "
            f"t = {t_sorted[repeats[0]]!r} s ({repeats.size} repeat(s) in all)",
            fix="drop repeated attitude records (or average them) before interpolating",
        )
    if not np.array_equal(order, np.arange(t.size)):
        attitude = attitude[order]
    new = np.atleast_1d(check_float_array("new_times", new_times, ndim=None, finite=False))
    new = new.reshape(-1)
    t0, t1 = t_sorted[0], t_sorted[-1]
    finite = np.isfinite(new)
    valid = finite & (new >= t0) & (new <= t1)
    if outside == "raise" and not valid.all():
        bad = int(np.flatnonzero(~valid)[0])
        raise SurveyError(
            f"{np.count_nonzero(~valid)} new time(s) lie outside the attitude record "
            f"[{t0!r}, {t1!r}] s, the first at index {bad} (t = {new[bad]!r} s)",
            fix="trim the fixes to the attitude record, or pass outside='mask'",
        )
    at = np.clip(np.where(finite, new, t0), t0, t1)
    interpolator = (
        Slerp(t_sorted, attitude) if method == "slerp" else RotationSpline(t_sorted, attitude)
    )
    return interpolator(at), valid


# --------------------------------------------------------------------------- smoothing


def _continuous_quats(rotations):
    """Quaternions (n, 4), each flipped to the hemisphere of its predecessor."""
    q = rotations.as_quat()
    if len(q) > 1:
        flips = np.cumprod(np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0, -1.0, 1.0))
        q[1:] *= flips[:, None]
    return q


def _chordal_means(outer, sign_ref):
    """Unit quaternions maximising q^T M q for stacked 4x4 matrices M, signed like sign_ref."""
    _, vectors = np.linalg.eigh(outer)
    q = vectors[..., -1]
    q *= np.where(np.einsum("ij,ij->i", q, sign_ref) < 0, -1.0, 1.0)[:, None]
    return q


def smooth_attitude(attitude, order=6, window="rectangular"):
    """Low-pass filter an attitude record in rotation space (never on Euler angles).

    Each output is the weighted chordal L2 mean of the k+1 attitudes centred on it,
    the rotation that ``Rotation.mean(weights=...)`` returns: the unit quaternion q
    maximising ``q^T (sum_j w_j q_j q_j^T) q``. The outer products ``q_j q_j^T`` do not
    change when q_j becomes −q_j, so the double cover cannot upset the mean; the output
    quaternions are then put in the hemisphere of the (sign-continuous) input. As in
    :func:`processing.positioning.lowpass`, the window shrinks symmetrically at the ends of
    the record. Samples are taken as equally spaced in time (or distance).

    Parameters
    ----------
    attitude : scipy.spatial.transform.Rotation
        n attitudes, in record order.
    order : int
        Filter order k, even; k+1 taps. 0 returns the input.
    window : {"rectangular", "triangular", "hamming"}
        Tap weights (:func:`processing.positioning.window_taps`).

    Returns
    -------
    scipy.spatial.transform.Rotation
        n smoothed attitudes.

    Examples
    --------
    About one fixed axis the chordal mean is the circular mean of the angles: headings
    0°, 10° and 50° with three equal taps give atan2(Σ sin, Σ cos) = 19.678° in the
    middle (not the arithmetic 20°):

    >>> att = attitude_from_euler(0.0, 0.0, [0.0, 10.0, 50.0])
    >>> print(f"{euler_from_attitude(smooth_attitude(att, order=2))[2][1]:.3f}")
    19.678
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise SurveyError(
            f"filter order must be a whole number >= 0, got {order!r}", fix="pass e.g. order=6"
        )
    window_taps(0, window)  # validates the window name
    if order % 2:
        raise SurveyError(
            f"the attitude filter order must be even (k+1 taps, centred), got {order}",
            fix=f"use {order - 1} or {order + 1}",
        )
    attitude = check_rotations("attitude", attitude)
    n = len(attitude)
    half = min(order // 2, (n - 1) // 2)
    if half == 0:
        return attitude
    q = _continuous_quats(attitude)
    outer = np.einsum("ni,nj->nij", q, q)
    out = np.empty_like(q)
    # interior: one correlation of the 16 outer-product components with the full window
    taps = window_taps(2 * half, window)
    full = ndimage.correlate1d(outer, taps, axis=0, mode="constant")
    out[half : n - half] = _chordal_means(full[half : n - half], q[half : n - half])
    # ends: the window shrinks to order 2h for the h samples nearest each end
    for h in range(half):
        w = window_taps(2 * h, window)
        for i in (h, n - 1 - h):
            m = np.einsum("j,jab->ab", w, outer[i - h : i + h + 1])
            out[i] = _chordal_means(m[None], q[i][None])[0]
    return Rotation.from_quat(out)


def rotation_path_length(attitude):
    """Total angle (degrees) turned through along a sequence of rotations.

    The sum over consecutive pairs of the magnitude of the relative rotation
    ``a[i-1].inv() * a[i]``: twice the length of the quaternion path on the unit
    3-sphere, the quantity the report's minimal-twist frame minimises.

    Parameters
    ----------
    attitude : scipy.spatial.transform.Rotation
        n rotations.

    Returns
    -------
    float
        Degrees.

    Examples
    --------
    >>> print(f"{rotation_path_length(attitude_from_euler(0.0, 0.0, [0.0, 30.0, 10.0])):.6f}")
    50.000000
    """
    attitude = check_rotations("attitude", attitude)
    if len(attitude) < 2:
        return 0.0
    return float(np.degrees((attitude[:-1].inv() * attitude[1:]).magnitude().sum()))


# --------------------------------------------------------------------------- lever arm


def _parse_offset(offset):
    if isinstance(offset, str):
        parts = offset.replace(" ", "").split(",")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            values = []
        if len(values) != 3:
            raise SurveyError(
                f"antenna offset {offset!r} is not three numbers FWD,LEFT,UP",
                fix="write it like --antenna-offset 0.3,0,0.1 (metres)",
            )
        offset = values
    arr = check_float_array("antenna offset (fwd, left, up)", offset)
    if arr.size != 3:
        raise SurveyError(
            f"antenna offset must be three numbers (fwd, left, up), got {arr.size}",
            fix="pass (fwd, left, up) in metres",
        )
    return arr


def mast_offset(height, offset_fwd_left_up=None):
    """Body-frame (FRD) offset of a mast-mounted antenna from the ground point.

    Parameters
    ----------
    height : float
        Height (m) of the antenna phase centre above the ground point along the mast
        (body up), >= 0.
    offset_fwd_left_up : sequence of 3 floats or str, optional
        Further displacement (m) of the antenna forward, to the left and up in the
        body frame, as ``(fwd, left, up)`` or as the command line's ``"FWD,LEFT,UP"``.

    Returns
    -------
    numpy.ndarray
        The FRD offset (fwd, −left, −(height + up)), shape (3,), metres.

    Examples
    --------
    >>> mast_offset(1.2, "0.3,0.1,0") + 0.0
    array([ 0.3, -0.1, -1.2])
    """
    if (
        isinstance(height, bool)
        or not isinstance(height, (int, float, np.integer, np.floating))
        or not np.isfinite(height)
    ):
        raise SurveyError(
            f"antenna height must be a number of metres, got {height!r}",
            fix="pass e.g. --antenna-height 1.2",
        )
    if height < 0:
        raise ValueRangeError(
            f"antenna height must be >= 0 m, got {height}",
            fix="give the height of the antenna above the ground point",
        )
    fwd, left, up = (
        (0.0, 0.0, 0.0) if offset_fwd_left_up is None else _parse_offset(offset_fwd_left_up)
    )
    return np.array([fwd, -left, -(float(height) + up)])


def _matrices(attitude, n):
    attitude = check_rotations("attitude", attitude)
    if len(attitude) not in (1, n):
        raise SurveyError(
            f"attitude holds {len(attitude)} rotations for {n} fixes",
            fix="pass one attitude per fix, or a single one",
        )
    return attitude.as_matrix()


def _positions(name, easting, northing, upward):
    e = np.atleast_1d(check_float_array(f"{name}easting", easting, ndim=None, finite=False))
    nn = np.atleast_1d(check_float_array(f"{name}northing", northing, ndim=None, finite=False))
    u = np.atleast_1d(check_float_array(f"{name}upward", upward, ndim=None, finite=False))
    if not (e.ndim == nn.ndim == u.ndim == 1 and e.shape == nn.shape == u.shape):
        raise SurveyError(
            f"{name}easting, {name}northing and {name}upward must be 1-D and of one length, "
            f"got shapes {e.shape}, {nn.shape}, {u.shape}",
            fix="pass one value of each per fix",
        )
    return np.column_stack([e, nn, u])


def _offsets(offsets, n):
    arr = check_float_array("offset", offsets, ndim=None)
    if arr.shape == (3,):
        return arr[None, :]
    if arr.ndim == 2 and arr.shape[1] == 3 and arr.shape[0] in (1, n):
        return arr
    raise SurveyError(
        f"offset must have shape (3,) or ({n}, 3) (FRD metres), got {arr.shape}",
        fix="pass one (fwd, right, down) vector, or one per fix",
    )


def lever_arm_correction(
    antenna_easting, antenna_northing, antenna_upward, attitude, antenna_offset
):
    """Ground-point position from the antenna position and the cart attitude.

    ``ground = antenna − R · offset``, with R the attitude (body FRD → world ENU) and
    the offset the antenna's position relative to the ground point in body FRD.

    Parameters
    ----------
    antenna_easting, antenna_northing, antenna_upward : float or array_like
        Antenna positions (m), shape (n,); NaN (a missing fix) stays NaN. Without a
        measured elevation pass zeros: the horizontal result does not depend on it.
    attitude : scipy.spatial.transform.Rotation
        n attitudes, or a single one for all fixes.
    antenna_offset : array_like
        Antenna offset from the ground point in body FRD (m), shape (3,) or (n, 3);
        (0, 0, −h) for a plain mast of height h (:func:`mast_offset`).

    Returns
    -------
    easting, northing, upward : numpy.ndarray or float
        Ground-point positions (m), shape (n,); floats if the antenna position was
        given as scalars.

    Examples
    --------
    A cart facing north, pitched 10° nose up: its 1 m mast leans back (south), so the
    ground point is sin 10° north of the antenna and cos 10° below it:

    >>> att = attitude_from_euler(0.0, 10.0, 0.0)
    >>> e, n, u = lever_arm_correction(100.0, 200.0, 50.0, att, mast_offset(1.0))
    >>> print(f"{e:.4f} {n:.4f} {u:.4f}")
    100.0000 200.1736 49.0152
    """
    scalar = all(np.ndim(a) == 0 for a in (antenna_easting, antenna_northing, antenna_upward))
    p = _positions("antenna_", antenna_easting, antenna_northing, antenna_upward)
    mats = _matrices(attitude, len(p))
    d = _offsets(antenna_offset, len(p))
    ground = p - np.einsum("nij,nj->ni", mats, d)
    if scalar:
        return float(ground[0, 0]), float(ground[0, 1]), float(ground[0, 2])
    return ground[:, 0], ground[:, 1], ground[:, 2]


def sensor_positions(ground_easting, ground_northing, ground_upward, attitude, sensor_offsets):
    """World positions of sensors fixed to the cart, one per sensor per fix.

    ``sensor = ground + R · offset`` for each sensor's body-frame offset.

    Parameters
    ----------
    ground_easting, ground_northing, ground_upward : array_like
        Ground-point positions (m), shape (n,).
    attitude : scipy.spatial.transform.Rotation
        n attitudes, or a single one for all fixes.
    sensor_offsets : array_like
        Offsets of the sensors from the ground point in body FRD (m), shape (m, 3), or
        (3,) for one sensor.

    Returns
    -------
    easting, northing, upward : numpy.ndarray
        Sensor positions (m), shape (n, m), or (n,) for a single offset of shape (3,).

    Examples
    --------
    Two coils 0.5 m either side of the centre of a cart facing east:

    >>> att = attitude_from_euler(0.0, 0.0, 90.0)
    >>> e, n, u = sensor_positions([0.0], [0.0], [0.0], att, [[0, -0.5, 0], [0, 0.5, 0]])
    >>> n.round(12) + 0.0
    array([[ 0.5, -0.5]])
    """
    p = _positions("ground_", ground_easting, ground_northing, ground_upward)
    mats = _matrices(attitude, len(p))
    offsets = check_float_array("sensor_offsets", sensor_offsets, ndim=None)
    single = offsets.shape == (3,)
    offsets = np.atleast_2d(offsets)
    if offsets.ndim != 2 or offsets.shape[1] != 3:
        raise SurveyError(
            f"sensor_offsets must have shape (m, 3) (FRD metres), got {offsets.shape}",
            fix="pass one (fwd, right, down) vector per sensor",
        )
    world = p[:, :, None] + np.einsum("nij,mj->nim", mats, offsets)
    if single:
        world = world[:, :, 0]
    return world[:, 0], world[:, 1], world[:, 2]
