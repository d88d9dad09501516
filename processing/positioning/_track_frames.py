"""Frames along a 3-D GPS track, and the cart attitude estimated from the track alone.

The report's section 6.3, for carts without an IMU: unit tangents along the track
(:func:`tangent_frames`), the minimal-twist (rotation-minimising) frames that carry
the up direction along it with the least total rotation
(:func:`minimal_twist_frames`), and heading and pitch fitted over a baseline of
about a wheelbase (:func:`pitch_from_track`, :func:`attitude_from_track`), roll
being invisible to the track. Frames and angles: ``docs/conventions.md`` (attitudes
as in :mod:`processing.positioning._orientation`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .._validation import check_float_array
from ..errors import SurveyError, TooFewFixesError, ValueRangeError
from ._orientation import attitude_from_euler

__all__ = [
    "attitude_from_track",
    "minimal_twist_frames",
    "pitch_from_track",
    "tangent_frames",
]


# --------------------------------------------------------------------------- checks


def _track(easting, northing, upward, *, min_len=2):
    e = check_float_array("easting", easting)
    n = check_float_array("northing", northing)
    u = check_float_array("upward", upward)
    if not e.shape == n.shape == u.shape:
        raise SurveyError(
            f"easting, northing and upward differ in length ({e.size}, {n.size}, {u.size})",
            fix="pass one value of each per fix",
        )
    if e.size < min_len:
        raise TooFewFixesError(
            f"the track has {e.size} fix(es); at least {min_len} are needed",
            fix="pass a longer track",
        )
    return np.column_stack([e, n, u])


def _check_baseline(baseline):
    if isinstance(baseline, bool) or not np.isscalar(baseline) or not np.isfinite(baseline):
        raise SurveyError(
            f"baseline must be a distance in metres, got {baseline!r}", fix="pass e.g. 1.0"
        )
    if baseline <= 0:
        raise ValueRangeError(
            f"baseline must be > 0 m, got {baseline}", fix="pass about the wheelbase, e.g. 1.0"
        )
    return float(baseline)


# --------------------------------------------------------------------------- frames from GPS


def _distinct(points):
    """Indices of points that differ from their predecessor, and each point's distinct index."""
    moved = np.r_[True, np.any(np.diff(points, axis=0) != 0, axis=1)]
    keep = np.flatnonzero(moved)
    return keep, np.cumsum(moved) - 1


def tangent_frames(easting, northing, upward):
    """Unit tangents along a 3-D track, by central differences in arc length.

    The tangent is the direction of travel (step 2 of the report's section 6.3). Interior
    points use the second-order central difference of ``numpy.gradient`` with the chord
    arc length as coordinate, the ends second-order one-sided differences. A fix that repeats its
    predecessor (a stopped cart) takes the tangent of the last distinct fix.

    Parameters
    ----------
    easting, northing, upward : array_like
        Track positions (m), shape (n,), finite, in travel order; at least two distinct
        positions.

    Returns
    -------
    numpy.ndarray
        Unit tangents (east, north, up), shape (n, 3).

    Examples
    --------
    >>> tangent_frames([0.0, 1.0, 2.0], [0.0, 0.0, 0.0], [0.0, 1.0, 2.0]).round(6) + 0.0
    array([[0.707107, 0.      , 0.707107],
           [0.707107, 0.      , 0.707107],
           [0.707107, 0.      , 0.707107]])
    """
    p = _track(easting, northing, upward)
    keep, index = _distinct(p)
    if keep.size < 2:
        raise TooFewFixesError(
            "the track has fewer than two distinct positions, so no direction of travel",
            fix="pass a track along which the cart moves",
        )
    q = p[keep]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))]
    t = np.gradient(q, s, axis=0, edge_order=2 if len(q) > 2 else 1)
    norm = np.linalg.norm(t, axis=1)
    # a central difference can vanish where the cart reverses exactly; use the forward step
    flat = norm <= 1e-12 * max(1.0, float(np.abs(q).max()))
    if flat.any():
        step = np.diff(q, axis=0)
        step = np.vstack([step, step[-1:]])
        t[flat] = step[flat]
        norm[flat] = np.linalg.norm(step[flat], axis=1)
    t /= norm[:, None]
    return t[index]


def _minimal_rotations(a, b):
    """Rotations taking unit vectors a[i] to b[i] about a × b (the shortest arc)."""
    cross = np.cross(a, b)
    sin = np.linalg.norm(cross, axis=1)
    cos = np.einsum("ij,ij->i", a, b)
    angle = np.arctan2(sin, cos)
    scale = np.divide(angle, sin, out=np.ones_like(angle), where=sin > 1e-12)
    rotvec = cross * scale[:, None]
    opposite = (sin <= 1e-12) & (cos < 0)
    if opposite.any():
        # a half turn between opposite directions: about the vertical (the cart turns round)
        # or, for a vertical tangent, about east
        aa = a[opposite]
        axis = np.array([0.0, 0.0, 1.0]) - aa[:, 2:3] * aa
        weak = np.linalg.norm(axis, axis=1) < 1e-6
        axis[weak] = np.array([1.0, 0.0, 0.0]) - aa[weak, 0:1] * aa[weak]
        axis /= np.linalg.norm(axis, axis=1)[:, None]
        rotvec[opposite] = np.pi * axis
    return Rotation.from_rotvec(rotvec)


def _frames_from_forward_up(forward, up):
    """Frame matrices (FRD → ENU, shape (n, 3, 3)): forward axis ``forward``, up nearest ``up``.

    ``up`` must not be parallel to ``forward`` (callers check).
    """
    up = up - np.einsum("ij,ij->i", up, forward)[:, None] * forward
    down = -up / np.linalg.norm(up, axis=1)[:, None]
    right = np.cross(down, forward)
    return np.stack([forward, right, down], axis=-1)


def _reference_frames(tangents):
    """Frames following the tangents with their up nearest world up (north if near vertical)."""
    up = np.zeros_like(tangents)
    steep = np.abs(tangents[:, 2]) > 0.9
    up[~steep, 2] = 1.0
    up[steep, 1] = 1.0
    return _frames_from_forward_up(tangents, up)


def _twist(a, b):
    """Angle (rad) of the rotation a^T b about body x, for frames a, b sharing their x axis."""
    rel = np.einsum("nji,njk->nik", a, b)
    return np.arctan2(rel[:, 2, 1], rel[:, 1, 1])


def minimal_twist_frames(easting, northing, upward, initial_up=(0.0, 0.0, 1.0)):
    """Body frames along a track with minimal twist (Hanson's sliding ring, report section 6.3).

    The body forward axis follows the unit tangent T_i (:func:`tangent_frames`). Each
    frame is the previous one turned by the rotation of the report's sliding-ring family
    ``p_i(ξ) = q_T_i(ξ) q_i`` with the shortest quaternion arc, ξ = 0: the minimal
    rotation q_i about T_{i-1} × T_i through the angle between T_{i-1} and T_i. This is
    the discrete parallel transport (rotation-minimising frame) of the first frame
    along the track; the total rotation angle (:func:`rotation_path_length`) is the
    smallest of all frame assignments that follow the tangents.

    The recursion ``F_i = q_i F_{i-1}`` is evaluated without a loop: with reference
    frames ``M_i`` that follow the tangents (up nearest world up), ``F_i = M_i X(φ_i)``,
    where ``X(φ)`` turns about body x and ``φ_i`` is the cumulative sum of the twists
    ``δ_i`` of ``M_i^T q_i M_{i-1}``, a rotation about x since it keeps x fixed.

    The result depends on the first frame, as the report notes. Its roll is not the
    cart's roll: parallel transport around a closed loop, or a turn on sloping ground,
    leaves a twist (holonomy) about the tangent that no cart on wheels has. For the
    lever-arm correction without an IMU, :func:`attitude_from_track` (roll zero about
    the horizontal) is the better estimate; this frame is the report's proposal for
    describing the orientation evolution from GPS alone.

    Parameters
    ----------
    easting, northing, upward : array_like
        Track positions (m), shape (n,), finite, in travel order.
    initial_up : sequence of 3 floats
        World (ENU) direction of the body up axis (−z) at the first fix, made
        perpendicular to the first tangent; world up by default.

    Returns
    -------
    scipy.spatial.transform.Rotation
        n attitudes, body FRD → world ENU.

    Examples
    --------
    On a straight ramp heading north and climbing 45°, the frame keeps its up axis in
    the vertical plane of the track:

    >>> from processing.positioning import euler_from_attitude
    >>> frames = minimal_twist_frames([0.0, 0.0, 0.0], [0.0, 1.0, 2.0], [0.0, 1.0, 2.0])
    >>> roll, pitch, heading = euler_from_attitude(frames)
    >>> print(roll.round(6) + 0.0, pitch.round(6) + 0.0, heading.round(6) + 0.0)
    [0. 0. 0.] [45. 45. 45.] [0. 0. 0.]
    """
    tangents = tangent_frames(easting, northing, upward)
    up0 = check_float_array("initial_up", initial_up)
    if up0.shape != (3,) or not np.linalg.norm(up0) > 0:
        raise SurveyError(
            f"initial_up must be a non-zero 3-vector (east, north, up), got {initial_up!r}",
            fix="pass e.g. (0, 0, 1)",
        )
    up0 = up0 / np.linalg.norm(up0)
    if np.linalg.norm(np.cross(up0, tangents[0])) < 1e-9:
        raise SurveyError(
            "the initial up direction is parallel to the direction of travel at the first fix",
            fix="pass an initial_up that is not along the first tangent",
        )
    reference = _reference_frames(tangents)
    first = _frames_from_forward_up(tangents[:1], up0[None, :])
    steps = _minimal_rotations(tangents[:-1], tangents[1:]).as_matrix()
    delta = _twist(reference[1:], steps @ reference[:-1])
    phi = _twist(reference[:1], first)[0] + np.r_[0.0, np.cumsum(delta)]
    cos, sin = np.cos(phi), np.sin(phi)
    frames = reference.copy()  # M_i X(φ_i): turn the right and down columns about forward
    frames[:, :, 1] = cos[:, None] * reference[:, :, 1] + sin[:, None] * reference[:, :, 2]
    frames[:, :, 2] = -sin[:, None] * reference[:, :, 1] + cos[:, None] * reference[:, :, 2]
    return Rotation.from_matrix(frames)


def _window_slopes(s, values, half, chunk=4096):
    """Least-squares slopes d(values)/ds over the fixes within ``half`` of each s (s sorted).

    Returns the slopes (n, k) and the extent in s of each window (n,). Sums are taken
    over chunks of fixes with a local origin so that long tracks lose no precision.
    """
    n = s.size
    lo = np.searchsorted(s, s - half, side="left")
    hi = np.searchsorted(s, s + half, side="right")
    slopes = np.empty((n, values.shape[1]))
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        a, b = lo[start], hi[stop - 1]
        ss = s[a:b] - s[start]
        vv = values[a:b] - values[start]
        terms = np.column_stack([np.ones_like(ss), ss, ss * ss, vv, ss[:, None] * vv])
        prefix = np.vstack([np.zeros((1, terms.shape[1])), np.cumsum(terms, axis=0)])
        sums = prefix[hi[start:stop] - a] - prefix[lo[start:stop] - a]
        k = values.shape[1]
        m, s1, s2 = sums[:, 0], sums[:, 1], sums[:, 2]
        v1, sv = sums[:, 3 : 3 + k], sums[:, 3 + k :]
        sxx = s2 - s1 * s1 / m
        sxy = sv - s1[:, None] * v1 / m[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            slopes[start:stop] = sxy / sxx[:, None]
    extent = s[hi - 1] - s[lo]
    return slopes, extent


def _fill_nearest(values, valid):
    """Replace invalid rows by the nearest valid row (earlier wins ties)."""
    n = valid.size
    idx = np.arange(n)
    before = np.maximum.accumulate(np.where(valid, idx, -1))
    after = np.minimum.accumulate(np.where(valid, idx, n)[::-1])[::-1]
    use_before = (before >= 0) & ((after >= n) | (idx - before <= after - idx))
    source = np.where(use_before, before, after)
    return values[source]


def _track_slopes(easting, northing, upward, baseline):
    p = _track(easting, northing, upward)
    half = _check_baseline(baseline) / 2
    step = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))
    s = np.r_[0.0, np.cumsum(step)]
    slopes, extent = _window_slopes(s, p, half)
    valid = (extent >= half / 2) & np.isfinite(slopes).all(axis=1)
    if not valid.any():
        raise TooFewFixesError(
            f"the track covers {s[-1]:.3g} m horizontally, too little for a "
            f"{2 * half:g} m baseline",
            fix="pass a shorter baseline or a longer track",
        )
    return _fill_nearest(slopes, valid)


def pitch_from_track(easting, northing, upward, baseline=1.0):
    """Cart pitch (degrees) estimated from the elevation profile along the track.

    At each fix the pitch is ``atan(dU/ds)``, with dU/ds the least-squares slope of
    elevation against horizontal distance travelled over the fixes within
    ``baseline / 2`` of it along the track (fewer at the ends). A baseline about the
    cart's wheelbase matches the physics (the wheels set the pitch) and averages the
    vertical GPS noise; a constant slope is recovered exactly. Fixes whose window spans
    less than a quarter of the baseline take the nearest estimate. See
    :func:`attitude_from_track` for what this cannot recover.

    Parameters
    ----------
    easting, northing, upward : array_like
        Antenna (or ground-point) positions (m), shape (n,), finite, in travel order.
    baseline : float
        Length (m) of horizontal path over which the slope is fitted.

    Returns
    -------
    numpy.ndarray
        Pitch (degrees), positive climbing in the direction of travel, shape (n,).

    Examples
    --------
    A ramp rising 1 in 10, fixes every 0.25 m:

    >>> dist = np.linspace(0.0, 1.5, 7)
    >>> pitch_from_track(dist, 0 * dist, 0.1 * dist).round(4)
    array([5.7106, 5.7106, 5.7106, 5.7106, 5.7106, 5.7106, 5.7106])
    """
    slopes = _track_slopes(easting, northing, upward, baseline)
    return np.degrees(np.arctan(slopes[:, 2]))


def attitude_from_track(easting, northing, upward, baseline=1.0):
    """Cart attitude estimated from the GPS track alone: heading and pitch, roll zero.

    The heading is the direction of the least-squares slopes of easting and northing
    against horizontal distance over ``baseline`` (the direction of travel), the pitch
    that of :func:`pitch_from_track`, and the roll is set to 0. With
    :func:`lever_arm_correction` this gives a partial tilt correction when no IMU was
    carried: the along-track part.

    What the track cannot tell:

    * **Roll.** A cross-slope tilts the mast sideways and moves the antenna by
      h·sin(roll) toward the downhill side. On a constant cross-slope this displacement
      is constant and leaves no trace in the horizontal track (which stays straight,
      only shifted) nor in the elevation profile along it. Passes in both directions are
      shifted the same way (downhill), so they do not even disagree where they overlap.
      Only changes of cross-slope show, as wiggles that look like small detours.
    * **Fast tilt.** Pitch and roll changes shorter than the baseline or faster than
      the fix rate (a wheel over a clod) are averaged away or aliased.
    * **Vertical noise.** GPS elevation is noisier than position: with σ_U = 2 cm and
      20 fixes per metre of baseline, the pitch scatters by about 1°, i.e. 2 cm at the
      top of a 1.2 m mast.
    * **Pointing versus travel.** The heading is the direction of travel, not the one
      the cart points: crabbing on a slope or sliding through a turn are invisible. A
      cart pulled backwards gets heading and pitch both reversed; for a plain mast the
      correction is still right, for a forward or sideways offset it is not.
    * **Stops.** A stopped cart has no direction of travel; the GPS jitter there gives
      arbitrary headings. Drop or hold such fixes (the motion segmentation finds them).
    * **Slope bias of the track itself.** The elevation profile is that of the antenna,
      displaced downhill by h·sin(pitch); the slope it gives is right on a constant
      slope, slightly off where the slope changes.

    Parameters
    ----------
    easting, northing, upward : array_like
        Antenna positions (m), shape (n,), finite, in travel order.
    baseline : float
        Length (m) of horizontal path over which heading and slope are fitted.

    Returns
    -------
    scipy.spatial.transform.Rotation
        n attitudes, body FRD → world ENU.

    Examples
    --------
    >>> dist = np.linspace(0.0, 2.0, 9)
    >>> from processing.positioning import euler_from_attitude
    >>> att = attitude_from_track(dist, dist, 0 * dist)
    >>> roll, pitch, heading = euler_from_attitude(att)
    >>> print(f"{heading[0]:.6f} {pitch[0]:.6f} {roll[0]:.6f}")
    45.000000 0.000000 0.000000
    """
    slopes = _track_slopes(easting, northing, upward, baseline)
    heading = np.degrees(np.arctan2(slopes[:, 0], slopes[:, 1]))
    pitch = np.degrees(np.arctan(slopes[:, 2]))
    return attitude_from_euler(np.zeros_like(pitch), pitch, heading)
