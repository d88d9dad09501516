"""Tests of processing.positioning._track_frames against independent references.

References used: the analytic rotation-minimising frame of a helix, the quaternion path
length by traces, hand-worked ramps and plane geometry for the attitude from a track.
"""

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from processing.errors import SurveyError, TooFewFixesError, ValueRangeError
from processing.positioning import (
    attitude_from_euler,
    attitude_from_track,
    euler_from_attitude,
    lever_arm_correction,
    mast_offset,
    minimal_twist_frames,
    pitch_from_track,
    rotation_path_length,
    tangent_frames,
)

# --------------------------------------------------------------------------- frames from GPS


def helix(a, b, t):
    return a * np.cos(t), a * np.sin(t), b * t


def test_tangents_of_a_helix_and_of_stops():
    a, b = 2.0, 0.5
    t = np.linspace(0.0, 6.0, 6001)
    tangents = tangent_frames(*helix(a, b, t))
    c = np.hypot(a, b)
    exact = np.column_stack([-a * np.sin(t), a * np.cos(t), np.full_like(t, b)]) / c
    # central differences, and second-order one-sided ones at the ends: O(h^2), h = 1e-3
    np.testing.assert_allclose(tangents[1:-1], exact[1:-1], atol=1e-6)
    np.testing.assert_allclose(tangents[[0, -1]], exact[[0, -1]], atol=3e-6)
    # a stopped cart repeats its fix: it keeps the last tangent
    e, n, u = [0.0, 1.0, 1.0, 1.0, 2.0], [0.0, 0.0, 0.0, 0.0, 1.0], [0.0] * 5
    got = tangent_frames(e, n, u)
    np.testing.assert_allclose(got[1:4], np.repeat(got[1:2], 3, axis=0))
    with pytest.raises(TooFewFixesError, match="fewer than two distinct"):
        tangent_frames([1.0] * 4, [2.0] * 4, [3.0] * 4)
    with pytest.raises(ValueRangeError, match="northing holds a non-finite"):
        tangent_frames([0.0, 1.0], [0.0, np.nan], [0.0, 0.0])


@pytest.mark.parametrize(("a", "b"), [(2.0, 0.5), (1.0, 3.0), (1.0, -0.4)])
def test_minimal_twist_frame_is_parallel_transport_along_a_helix(a, b):
    # (1, 3) climbs at 72 deg, where the frames are built from a reference about north
    c2 = a * a + b * b
    c = np.sqrt(c2)
    tau = b / c2  # torsion; curvature a / c2
    t = np.linspace(0.0, 4.0 * np.pi, 20001)
    frames = minimal_twist_frames(*helix(a, b, t))
    # Frenet frame of the helix
    tt = np.column_stack([-a * np.sin(t), a * np.cos(t), np.full_like(t, b)]) / c
    nn = np.column_stack([-np.cos(t), -np.sin(t), np.zeros_like(t)])
    bb = np.column_stack([b * np.sin(t), -b * np.cos(t), np.full_like(t, a)]) / c
    # world up, made perpendicular to T(0), is B(0); the rotation-minimising normal then
    # turns against the Frenet frame at the rate -tau per unit arc length s = c t
    theta = np.pi / 2 - tau * c * t
    expected_up = np.cos(theta)[:, None] * nn + np.sin(theta)[:, None] * bb
    forward = frames.apply([1.0, 0.0, 0.0])
    up = frames.apply([0.0, 0.0, -1.0])
    np.testing.assert_allclose(forward[1:-1], tt[1:-1], atol=1e-6)
    # tolerance: discrete transport of central-difference tangents, step 6e-4 rad (3e-7 seen)
    np.testing.assert_allclose(up, expected_up, atol=2e-6)
    # after two turns the twist relative to Frenet is -tau * arc length, not zero
    twist = np.unwrap(np.arctan2(np.einsum("ij,ij->i", up, bb), np.einsum("ij,ij->i", up, nn)))
    assert twist[-1] - twist[0] == pytest.approx(-tau * c * 4.0 * np.pi, abs=1e-4)


def path_length_by_traces(rot):
    """Total rotation angle (rad) from the traces of the relative matrices."""
    m = rot.as_matrix()
    rel = np.einsum("nji,njk->nik", m[:-1], m[1:])
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    return np.arccos(cos).sum()


def test_minimal_twist_frame_has_the_shortest_quaternion_path():
    a, b = 2.0, 0.5
    t = np.linspace(0.0, 4.0 * np.pi, 2001)
    frames = minimal_twist_frames(*helix(a, b, t))
    tangents = tangent_frames(*helix(a, b, t))
    # the Frenet frame (up = binormal) follows the same tangents
    nn = np.column_stack([-np.cos(t), -np.sin(t), np.zeros_like(t)])
    bb = np.cross(tangents, nn)
    bb /= np.linalg.norm(bb, axis=1)[:, None]
    frenet = Rotation.from_matrix(np.stack([tangents, np.cross(-bb, tangents), -bb], axis=-1))
    rng = np.random.default_rng(10)
    twisted = frames * Rotation.from_rotvec(
        np.outer(np.cumsum(rng.normal(scale=0.01, size=t.size)), [1.0, 0.0, 0.0])
    )
    minimal = path_length_by_traces(frames)
    assert np.degrees(minimal) == pytest.approx(rotation_path_length(frames), rel=1e-9)
    assert minimal < path_length_by_traces(frenet)
    assert minimal < path_length_by_traces(twisted)
    # each step turns exactly through the angle between consecutive tangents
    angles = np.arccos(np.clip(np.einsum("ij,ij->i", tangents[:-1], tangents[1:]), -1, 1))
    assert minimal == pytest.approx(angles.sum(), rel=1e-9)


def test_minimal_twist_frame_on_flat_ground_keeps_the_mast_vertical():
    t = np.linspace(0.0, 1.5 * np.pi, 3000)
    e, n = 5.0 * np.sin(t), 5.0 * np.cos(t)  # clockwise circle from north: heading = t
    frames = minimal_twist_frames(e, n, np.zeros_like(t))
    roll, pitch, heading = euler_from_attitude(frames)
    np.testing.assert_allclose(
        frames.apply([0.0, 0.0, -1.0]), np.tile([0.0, 0.0, 1.0], (t.size, 1)), atol=1e-12
    )
    np.testing.assert_allclose(roll, 0.0, atol=1e-9)
    np.testing.assert_allclose(pitch, 0.0, atol=1e-9)
    np.testing.assert_allclose(heading[1:-1], np.degrees(t[1:-1]) + 90.0, atol=1e-4)


def test_minimal_twist_frame_survives_a_reversal_and_checks_initial_up():
    # out and straight back: the tangent reverses in one step
    e = np.r_[np.arange(5.0), np.arange(3.0, -1.0, -1.0)]
    frames = minimal_twist_frames(e, np.zeros_like(e), np.zeros_like(e))
    np.testing.assert_allclose(frames.apply([0.0, 0.0, -1.0])[-1], [0.0, 0.0, 1.0], atol=1e-12)
    with pytest.raises(SurveyError, match="parallel to the direction of travel"):
        minimal_twist_frames([0.0, 1.0], [0.0, 0.0], [0.0, 0.0], initial_up=(1.0, 0.0, 0.0))


def test_minimal_twist_frame_100k_fixes_is_fast():
    t = np.linspace(0.0, 200.0, 100_000)
    start = time.perf_counter()
    frames = minimal_twist_frames(*helix(3.0, 0.2, t))
    elapsed = time.perf_counter() - start
    assert len(frames) == 100_000
    forward = frames.apply([1.0, 0.0, 0.0])
    np.testing.assert_allclose(forward, tangent_frames(*helix(3.0, 0.2, t)), atol=1e-12)
    assert elapsed < 10.0  # about 0.2 s on a laptop; generous for loaded CI machines


def ramp(n, spacing, azimuth, slope):
    """A straight ramp: fixes ``spacing`` m apart toward ``azimuth``, rising at ``slope``."""
    s = spacing * np.arange(n)
    az = np.radians(azimuth)
    return s * np.sin(az), s * np.cos(az), s * np.tan(np.radians(slope))


def test_pitch_from_track_recovers_a_constant_ramp():
    e, n, u = ramp(200, 0.05, 30.0, 4.0)
    np.testing.assert_allclose(pitch_from_track(e, n, u), 4.0, atol=1e-9)
    # the same ramp driven back down
    np.testing.assert_allclose(pitch_from_track(e[::-1], n[::-1], u[::-1]), -4.0, atol=1e-9)
    roll, pitch, heading = euler_from_attitude(attitude_from_track(e, n, u))
    np.testing.assert_allclose(heading, 30.0, atol=1e-9)
    np.testing.assert_allclose(pitch, 4.0, atol=1e-9)
    np.testing.assert_allclose(roll, 0.0, atol=1e-9)
    _, _, back = euler_from_attitude(attitude_from_track(e[::-1], n[::-1], u[::-1]))
    np.testing.assert_allclose(back, 210.0, atol=1e-9)


def test_pitch_from_track_with_noise_and_far_from_the_origin():
    rng = np.random.default_rng(11)
    e, n, u = ramp(4000, 0.05, 100.0, -3.0)
    e = e + 500_000.0 + rng.normal(scale=0.005, size=e.size)
    n = n + 4_000_000.0 + rng.normal(scale=0.005, size=e.size)
    u = u + 150.0 + rng.normal(scale=0.01, size=e.size)
    pitch = pitch_from_track(e, n, u, baseline=2.0)
    # 1 cm vertical noise, 40 fixes over 2 m: each estimate scatters by about 0.3 deg
    assert np.mean(pitch) == pytest.approx(-3.0, abs=0.05)
    assert np.std(pitch) < 0.6


def test_track_attitude_corrects_the_along_track_tilt():
    h = 1.2
    ground = np.column_stack(ramp(300, 0.05, 250.0, 6.0))
    att = attitude_from_euler(0.0, 6.0, 250.0)
    antenna = ground + att.apply(mast_offset(h))
    # the antenna runs parallel to the ground on a constant slope, so its profile gives the pitch
    estimated = attitude_from_track(antenna[:, 0], antenna[:, 1], antenna[:, 2])
    e, n, u = lever_arm_correction(
        antenna[:, 0], antenna[:, 1], antenna[:, 2], estimated, mast_offset(h)
    )
    np.testing.assert_allclose(np.column_stack([e, n, u]), ground, atol=1e-9)


def test_track_estimates_check_their_input():
    e, n, u = ramp(10, 0.05, 0.0, 1.0)
    with pytest.raises(TooFewFixesError, match="too little for a 10 m baseline"):
        pitch_from_track(e, n, u, baseline=10.0)
    with pytest.raises(ValueRangeError, match="baseline must be > 0"):
        pitch_from_track(e, n, u, baseline=0.0)
    with pytest.raises(SurveyError, match="differ in length"):
        attitude_from_track(e, n, u[:-1])
    # a stop in the middle takes the estimate of its neighbours
    e2 = np.r_[e[:5], np.full(50, e[5]), e[5:]]
    n2 = np.r_[n[:5], np.full(50, n[5]), n[5:]]
    u2 = np.r_[u[:5], np.full(50, u[5]), u[5:]]
    np.testing.assert_allclose(pitch_from_track(e2, n2, u2, baseline=0.2), 1.0, atol=1e-9)
