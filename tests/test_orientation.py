"""Tests of processing.orientation against independent references.

References used: the textbook direction-cosine matrix of the Z-Y-X (yaw-pitch-roll)
sequence written out below, hand-worked cases, terrain normals from plane geometry,
the analytic rotation-minimising frame of a helix, and brute-force loops over
``Rotation.mean``.
"""

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from processing.errors import SurveyError, TooFewFixesError, ValueRangeError
from processing.orientation import (
    INTERPOLATIONS,
    OUTSIDE,
    WINDOWS,
    attitude_from_euler,
    attitude_from_track,
    euler_from_attitude,
    interpolate_attitude,
    lever_arm_correction,
    mast_offset,
    minimal_twist_frames,
    pitch_from_track,
    rotation_path_length,
    sensor_positions,
    smooth_attitude,
    tangent_frames,
)

#: NED -> ENU, written out: (n, e, d) -> (e, n, -d).
P_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def dcm_body_to_enu(roll, pitch, heading):
    """Textbook body(FRD) -> NED direction-cosine matrix for Z-Y-X angles, then NED -> ENU.

    Shape (n, 3, 3) for arrays of angles in degrees.
    """
    phi, theta, psi = (
        np.radians(np.atleast_1d(np.asarray(a, float))) for a in (roll, pitch, heading)
    )
    phi, theta, psi = np.broadcast_arrays(phi, theta, psi)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    c = np.empty(phi.shape + (3, 3))
    c[..., 0, 0] = ct * cp
    c[..., 0, 1] = sf * st * cp - cf * sp
    c[..., 0, 2] = cf * st * cp + sf * sp
    c[..., 1, 0] = ct * sp
    c[..., 1, 1] = sf * st * sp + cf * cp
    c[..., 1, 2] = cf * st * sp - sf * cp
    c[..., 2, 0] = -st
    c[..., 2, 1] = sf * ct
    c[..., 2, 2] = cf * ct
    return P_NED_ENU @ c


def same_rotations(a, b):
    """Largest angle (rad) between two rotation sequences (sign of q irrelevant)."""
    return float(np.max((a.inv() * b).magnitude()))


def random_attitudes(rng, n, tilt=15.0):
    roll = rng.uniform(-tilt, tilt, n)
    pitch = rng.uniform(-tilt, tilt, n)
    heading = rng.uniform(0.0, 360.0, n)
    return roll, pitch, heading


def smooth_track_attitude(n, rate=1.0):
    """A smoothly varying attitude record (degrees), as an IMU would log it."""
    t = np.arange(n) / rate
    roll = 6.0 * np.sin(0.3 * t)
    pitch = 4.0 * np.cos(0.17 * t + 0.4)
    heading = np.mod(40.0 + 25.0 * t, 360.0)
    return t, roll, pitch, heading


def flip_alternate(rot):
    """The same rotations with every other quaternion negated (q -> -q)."""
    q = rot.as_quat()
    q[1::2] *= -1.0
    flipped = Rotation.from_quat(q)
    # make sure the test exercises the other sign: scipy must not canonicalise
    assert np.allclose(flipped.as_quat()[1::2], -rot.as_quat()[1::2])
    return flipped


# --------------------------------------------------------------------------- conventions


def test_option_constants():
    assert INTERPOLATIONS == ("slerp", "spline")
    assert OUTSIDE == ("raise", "mask")
    assert "hamming" in WINDOWS


def test_heading_east_points_forward_east():
    att = attitude_from_euler(0.0, 0.0, 90.0)
    np.testing.assert_allclose(att.apply([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-15)
    # right of a cart facing east is south; down is down
    np.testing.assert_allclose(att.apply([0.0, 1.0, 0.0]), [0.0, -1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(att.apply([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0], atol=1e-15)


def test_level_north_is_the_fixed_ned_to_enu_swap():
    att = attitude_from_euler(0.0, 0.0, 0.0)
    np.testing.assert_allclose(att.as_matrix(), P_NED_ENU, atol=1e-15)


def test_pitch_up_raises_the_nose():
    s10, c10 = np.sin(np.radians(10.0)), np.cos(np.radians(10.0))
    att = attitude_from_euler(0.0, 10.0, 0.0)
    np.testing.assert_allclose(att.apply([1.0, 0.0, 0.0]), [0.0, c10, s10], atol=1e-15)
    # the mast (body up, -z) leans back, toward the south
    np.testing.assert_allclose(att.apply([0.0, 0.0, -1.0]), [0.0, -s10, c10], atol=1e-15)


def test_roll_right_down_tilts_mast_to_the_right():
    s10, c10 = np.sin(np.radians(10.0)), np.cos(np.radians(10.0))
    att = attitude_from_euler(10.0, 0.0, 0.0)  # facing north, right side (east) down
    np.testing.assert_allclose(att.apply([0.0, 1.0, 0.0]), [c10, 0.0, -s10], atol=1e-15)
    np.testing.assert_allclose(att.apply([0.0, 0.0, -1.0]), [s10, 0.0, c10], atol=1e-15)


def test_attitude_matches_textbook_dcm():
    rng = np.random.default_rng(1)
    roll, pitch, heading = random_attitudes(rng, 200, tilt=80.0)
    att = attitude_from_euler(roll, pitch, heading)
    np.testing.assert_allclose(att.as_matrix(), dcm_body_to_enu(roll, pitch, heading), atol=1e-14)


def test_attitude_is_composition_of_elementary_rotations():
    # heading about body down (z), then pitch about the new right (y), then roll about x
    roll, pitch, heading = 7.0, -12.0, 233.0
    rz = Rotation.from_rotvec(np.radians(heading) * np.array([0.0, 0.0, 1.0]))
    ry = Rotation.from_rotvec(np.radians(pitch) * np.array([0.0, 1.0, 0.0]))
    rx = Rotation.from_rotvec(np.radians(roll) * np.array([1.0, 0.0, 0.0]))
    expected = Rotation.from_matrix(P_NED_ENU) * rz * ry * rx
    assert same_rotations(attitude_from_euler(roll, pitch, heading), expected) < 1e-14


def test_composition_agrees_with_matrix_products():
    rng = np.random.default_rng(2)
    a = attitude_from_euler(*random_attitudes(rng, 50, tilt=60.0))
    b = attitude_from_euler(*random_attitudes(rng, 50, tilt=60.0))
    np.testing.assert_allclose((a * b).as_matrix(), a.as_matrix() @ b.as_matrix(), atol=1e-14)
    np.testing.assert_allclose(
        (a * b).as_matrix(),
        dcm_body_to_enu(*euler_from_attitude(a)) @ dcm_body_to_enu(*euler_from_attitude(b)),
        atol=1e-12,
    )


def test_scalar_input_gives_single_rotation():
    att = attitude_from_euler(1.0, 2.0, 3.0)
    assert att.single
    roll, pitch, heading = euler_from_attitude(att)
    assert isinstance(heading, float)
    assert (roll, pitch, heading) == pytest.approx((1.0, 2.0, 3.0), abs=1e-12)


def test_euler_round_trip_and_heading_range():
    rng = np.random.default_rng(3)
    roll, pitch, heading = random_attitudes(rng, 500, tilt=85.0)
    heading[:3] = [0.0, 359.9999999, 1e-13]
    r, p, h = euler_from_attitude(attitude_from_euler(roll, pitch, heading))
    np.testing.assert_allclose(r, roll, atol=1e-9)
    np.testing.assert_allclose(p, pitch, atol=1e-9)
    dh = np.mod(h - heading + 180.0, 360.0) - 180.0
    np.testing.assert_allclose(dh, 0.0, atol=1e-9)
    assert np.all((h >= 0.0) & (h < 360.0))


def test_negative_headings_wrap_into_range():
    _, _, h = euler_from_attitude(attitude_from_euler([0.0, 0.0], [0.0, 0.0], [-90.0, 450.0]))
    np.testing.assert_allclose(h, [270.0, 90.0], atol=1e-12)


def test_euler_at_gimbal_lock_warns_nothing():
    # pyproject turns warnings into errors: the gimbal-lock warning must not escape
    roll, pitch, heading = euler_from_attitude(attitude_from_euler(0.0, 90.0, 30.0))
    assert pitch == pytest.approx(90.0)


def test_euler_rejects_non_finite_angles():
    with pytest.raises(ValueRangeError, match="non-finite"):
        attitude_from_euler([0.0, np.nan], 0.0, 0.0)
    with pytest.raises(SurveyError, match="do not broadcast"):
        attitude_from_euler([0.0, 1.0], [0.0, 1.0, 2.0], 0.0)
    with pytest.raises(SurveyError, match="Rotation"):
        euler_from_attitude(np.eye(3))


# --------------------------------------------------------------------------- interpolation


def test_slerp_runs_at_constant_angular_speed():
    a = attitude_from_euler([5.0, -10.0], [-3.0, 8.0], [20.0, 140.0])
    out, valid = interpolate_attitude([0.0, 2.0], a, np.linspace(0.0, 2.0, 21))
    assert valid.all()
    steps = (out[:-1].inv() * out[1:]).magnitude()
    total = (a[0].inv() * a[1]).magnitude()
    np.testing.assert_allclose(steps, total / 20, rtol=1e-10)
    # the ends are the records themselves
    assert same_rotations(out[[0, -1]], a) < 1e-12


def test_slerp_takes_the_short_way_whatever_the_sign():
    a = attitude_from_euler([0.0, 0.0], [0.0, 0.0], [10.0, 50.0])
    q = a.as_quat()
    q[1] *= -1.0
    out, _ = interpolate_attitude([0.0, 1.0], Rotation.from_quat(q), [0.5])
    assert euler_from_attitude(out)[2][0] == pytest.approx(30.0, abs=1e-10)


@pytest.mark.parametrize("method", INTERPOLATIONS)
def test_interpolation_ignores_quaternion_signs(method):
    t, roll, pitch, heading = smooth_track_attitude(200, rate=10.0)
    att = attitude_from_euler(roll, pitch, heading)
    new = np.linspace(t[0], t[-1], 777)
    expected, _ = interpolate_attitude(t, att, new, method=method)
    got, _ = interpolate_attitude(t, flip_alternate(att), new, method=method)
    assert same_rotations(got, expected) < 1e-12


@pytest.mark.parametrize("method", INTERPOLATIONS)
def test_interpolation_recovers_a_smooth_rotation(method):
    # constant angular rate about a fixed tilted axis: slerp is exact, the spline nearly
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    t = np.arange(0.0, 10.0, 0.1)
    rate = np.radians(20.0)  # rad/s
    att = Rotation.from_rotvec(np.outer(rate * t, axis))
    new = np.linspace(0.0, t[-1], 333)
    got, _ = interpolate_attitude(t, att, new, method=method)
    truth = Rotation.from_rotvec(np.outer(rate * new, axis))
    assert same_rotations(got, truth) < 1e-9


def test_interpolation_sorts_unsorted_records():
    t, roll, pitch, heading = smooth_track_attitude(50, rate=5.0)
    att = attitude_from_euler(roll, pitch, heading)
    new = np.linspace(1.0, 8.0, 40)
    expected, _ = interpolate_attitude(t, att, new)
    perm = np.random.default_rng(4).permutation(t.size)
    got, _ = interpolate_attitude(t[perm], att[perm], new)
    assert same_rotations(got, expected) < 1e-14


def test_interpolation_rejects_repeated_times():
    att = attitude_from_euler(0.0, 0.0, [0.0, 10.0, 20.0])
    with pytest.raises(SurveyError, match=r"repeat: records 1 and 2 .*Fix: drop repeated"):
        interpolate_attitude([0.0, 1.0, 1.0], att, [0.5])


def test_interpolation_outside_the_record():
    att = attitude_from_euler(0.0, 0.0, [0.0, 10.0])
    with pytest.raises(
        SurveyError, match=r"1 new time\(s\) lie outside .*index 2 .*outside='mask'"
    ):
        interpolate_attitude([0.0, 1.0], att, [0.0, 0.5, 1.5])
    out, valid = interpolate_attitude([0.0, 1.0], att, [-0.5, 0.5, np.nan, 1.5], outside="mask")
    np.testing.assert_array_equal(valid, [False, True, False, False])
    assert len(out) == 4
    assert euler_from_attitude(out)[2][1] == pytest.approx(5.0, abs=1e-10)


def test_interpolation_bad_options_and_lengths():
    att = attitude_from_euler(0.0, 0.0, [0.0, 10.0])
    with pytest.raises(SurveyError, match="unknown attitude interpolation 'cubic'"):
        interpolate_attitude([0.0, 1.0], att, [0.5], method="cubic")
    with pytest.raises(SurveyError, match="unknown outside"):
        interpolate_attitude([0.0, 1.0], att, [0.5], outside="clip")
    with pytest.raises(SurveyError, match="3 values but attitude has 2"):
        interpolate_attitude([0.0, 1.0, 2.0], att, [0.5])
    with pytest.raises(TooFewFixesError):
        interpolate_attitude([0.0], att[:1], [0.0])
    with pytest.raises(ValueRangeError, match="times holds a non-finite"):
        interpolate_attitude([0.0, np.nan], att, [0.5])


# --------------------------------------------------------------------------- smoothing


def reference_smooth(att, taps_for):
    """Brute force: Rotation.mean over each window, shrinking symmetrically at the ends."""
    n = len(att)
    half = (len(taps_for(None)) - 1) // 2
    out = []
    for i in range(n):
        h = min(i, n - 1 - i, half)
        out.append(att[i - h : i + h + 1].mean(weights=taps_for(2 * h)))
    return Rotation.concatenate(out)


@pytest.mark.parametrize("window", WINDOWS)
def test_smoothing_matches_rotation_mean_over_windows(window):
    from processing.filters import window_taps

    rng = np.random.default_rng(5)
    _, roll, pitch, heading = smooth_track_attitude(60, rate=2.0)
    att = attitude_from_euler(roll, pitch, heading) * Rotation.from_rotvec(
        rng.normal(scale=np.radians(3.0), size=(60, 3))
    )
    order = 8
    got = smooth_attitude(att, order=order, window=window)
    expected = reference_smooth(att, lambda k: window_taps(order if k is None else k, window))
    assert same_rotations(got, expected) < 1e-12


def test_smoothing_a_constant_attitude_returns_it():
    att = attitude_from_euler(np.full(1000, 3.0), -7.0, 123.0)
    got = smooth_attitude(att, order=10, window="hamming")
    assert same_rotations(got, att) < 1e-12


def test_smoothing_ignores_quaternion_signs():
    _, roll, pitch, heading = smooth_track_attitude(300)
    att = attitude_from_euler(roll, pitch, heading)
    expected = smooth_attitude(att, order=6)
    got = smooth_attitude(flip_alternate(att), order=6)
    assert same_rotations(got, expected) < 1e-12
    # the output is hemisphere-continuous: no sign jump between neighbours
    q = got.as_quat()
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0)


def test_smoothing_reduces_attitude_noise():
    rng = np.random.default_rng(6)
    _, roll, pitch, heading = smooth_track_attitude(2000, rate=20.0)
    truth = attitude_from_euler(roll, pitch, heading)
    noisy = truth * Rotation.from_rotvec(rng.normal(scale=np.radians(1.0), size=(2000, 3)))
    smoothed = smooth_attitude(noisy, order=10)
    raw_err = np.sqrt(np.mean((truth.inv() * noisy).magnitude() ** 2))
    smooth_err = np.sqrt(np.mean((truth.inv() * smoothed).magnitude() ** 2))
    assert smooth_err < 0.4 * raw_err  # 11 taps: about 1/sqrt(11) of the noise, plus bias


def test_smoothing_orders():
    att = attitude_from_euler(0.0, 0.0, [0.0, 10.0, 50.0, 20.0])
    assert same_rotations(smooth_attitude(att, order=0), att) == 0.0
    with pytest.raises(SurveyError, match="must be even"):
        smooth_attitude(att, order=3)
    with pytest.raises(SurveyError, match="whole number"):
        smooth_attitude(att, order=2.5)
    with pytest.raises(SurveyError, match="unknown window"):
        smooth_attitude(att, window="gaussian")
    # an order longer than the record shrinks to the record
    assert len(smooth_attitude(att, order=100)) == 4


def test_smoothing_100k_samples_is_fast():
    _, roll, pitch, heading = smooth_track_attitude(100_000, rate=100.0)
    att = attitude_from_euler(roll, pitch, heading)
    start = time.perf_counter()
    out = smooth_attitude(att, order=20, window="triangular")
    elapsed = time.perf_counter() - start
    assert len(out) == 100_000
    assert elapsed < 10.0  # about 0.2 s on a laptop; generous for loaded CI machines


# --------------------------------------------------------------------------- lever arm


def test_mast_offset():
    np.testing.assert_array_equal(mast_offset(1.2), [0.0, 0.0, -1.2])
    np.testing.assert_array_equal(mast_offset(1.0, (0.3, 0.2, 0.1)), [0.3, -0.2, -1.1])
    np.testing.assert_array_equal(mast_offset(0.0, " 0.3, 0.2 ,0.1"), [0.3, -0.2, -0.1])
    with pytest.raises(ValueRangeError, match=">= 0 m"):
        mast_offset(-1.0)
    with pytest.raises(SurveyError, match="not three numbers FWD,LEFT,UP"):
        mast_offset(1.0, "0.3,0.2")
    with pytest.raises(SurveyError, match="antenna height must be a number"):
        mast_offset("tall")


def test_lever_arm_correction_undoes_a_known_tilt():
    rng = np.random.default_rng(8)
    n = 5000
    ground = np.cumsum(rng.normal(scale=0.05, size=(n, 3)), axis=0) + [300.0, 200.0, 50.0]
    roll, pitch, heading = random_attitudes(rng, n, tilt=20.0)
    offset = np.array([0.3, -0.2, -1.2])
    antenna = ground + dcm_body_to_enu(roll, pitch, heading) @ offset  # independent forward model
    e, nn, u = lever_arm_correction(
        antenna[:, 0],
        antenna[:, 1],
        antenna[:, 2],
        attitude_from_euler(roll, pitch, heading),
        offset,
    )
    np.testing.assert_allclose(np.column_stack([e, nn, u]), ground, rtol=0, atol=1e-12)


def test_lever_arm_correction_with_an_offset_per_fix_and_nan():
    att = attitude_from_euler([0.0, 0.0, 0.0], 0.0, 90.0)
    offsets = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    e, n, u = lever_arm_correction(
        [0.0, 0.0, np.nan], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], att, offsets
    )
    # facing east: forward is east, right is south
    np.testing.assert_allclose(e[:2], [-1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(n[:2], [0.0, 1.0], atol=1e-15)
    assert np.isnan(e[2]) and u[2] == pytest.approx(-1.0)


def test_cross_slope_displaces_antenna_downhill_and_correction_removes_it():
    h, slope = 1.2, np.radians(5.0)
    # terrain z = y tan(5 deg): falls toward the south; its normal is the cart's up
    normal = np.array([0.0, -np.tan(slope), 1.0])
    normal /= np.linalg.norm(normal)
    ground = np.array([[10.0, 20.0, 20.0 * np.tan(slope)], [30.0, 20.0, 20.0 * np.tan(slope)]])
    antenna = ground + h * normal
    np.testing.assert_allclose(antenna[:, 1] - ground[:, 1], -h * np.sin(slope), atol=1e-15)
    # going east the downhill (south) side is on the right: roll +5; going west, roll -5
    att = attitude_from_euler([5.0, -5.0], [0.0, 0.0], [90.0, 270.0])
    np.testing.assert_allclose(att.apply([0.0, 0.0, -1.0]), [normal, normal], atol=1e-15)
    e, n, u = lever_arm_correction(antenna[:, 0], antenna[:, 1], antenna[:, 2], att, mast_offset(h))
    np.testing.assert_allclose(np.column_stack([e, n, u]), ground, atol=1e-12)
    # the track alone cannot see it: roll 0 leaves the antenna h sin(5 deg) downhill
    e0, n0, _ = lever_arm_correction(
        antenna[:, 0],
        antenna[:, 1],
        antenna[:, 2],
        attitude_from_euler(0.0, 0.0, [90.0, 270.0]),
        mast_offset(h),
    )
    np.testing.assert_allclose(n0 - ground[:, 1], -h * np.sin(slope), atol=1e-12)


def test_sensor_positions_and_round_trip():
    rng = np.random.default_rng(9)
    n = 100
    ground = rng.normal(scale=10.0, size=(n, 3))
    roll, pitch, heading = random_attitudes(rng, n)
    att = attitude_from_euler(roll, pitch, heading)
    coils = np.array([[0.0, -0.5, -0.3], [0.0, 0.5, -0.3], [0.8, 0.0, -1.2]])
    e, nn, u = sensor_positions(ground[:, 0], ground[:, 1], ground[:, 2], att, coils)
    assert e.shape == (n, 3)
    expected = ground[:, :, None] + np.einsum(
        "nij,mj->nim", dcm_body_to_enu(roll, pitch, heading), coils
    )
    np.testing.assert_allclose(np.stack([e, nn, u], axis=1), expected, atol=1e-12)
    # the third "sensor" is an antenna: correcting it gives the ground back
    g = lever_arm_correction(e[:, 2], nn[:, 2], u[:, 2], att, coils[2])
    np.testing.assert_allclose(np.column_stack(g), ground, atol=1e-12)
    single = sensor_positions(ground[:, 0], ground[:, 1], ground[:, 2], att, coils[0])
    assert single[0].shape == (n,)


def test_lever_arm_rejects_bad_shapes():
    att = attitude_from_euler([0.0, 0.0], 0.0, 0.0)
    with pytest.raises(SurveyError, match="2 rotations for 3 fixes"):
        lever_arm_correction([0.0] * 3, [0.0] * 3, [0.0] * 3, att, mast_offset(1.0))
    with pytest.raises(SurveyError, match=r"shape \(3,\) or \(2, 3\)"):
        lever_arm_correction([0.0] * 2, [0.0] * 2, [0.0] * 2, att, [0.0, 1.0])
    with pytest.raises(SurveyError, match="one length"):
        lever_arm_correction([0.0] * 2, [0.0] * 3, [0.0] * 2, att, mast_offset(1.0))
    with pytest.raises(SurveyError, match=r"sensor_offsets must have shape \(m, 3\)"):
        sensor_positions([0.0] * 2, [0.0] * 2, [0.0] * 2, att, [[0.0, 1.0]])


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
