"""Tests of processing.positioning._orientation against independent references.

References used: the textbook direction-cosine matrix of the Z-Y-X (yaw-pitch-roll)
sequence written out below, hand-worked cases, terrain normals from plane geometry,
and brute-force loops over ``Rotation.mean``. The frames along a track are tested in
``test_track_frames.py``.
"""

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from processing.errors import SurveyError, TooFewFixesError, ValueRangeError
from processing.positioning import (
    INTERPOLATIONS,
    OUTSIDE,
    WINDOWS,
    attitude_from_euler,
    euler_from_attitude,
    interpolate_attitude,
    lever_arm_correction,
    mast_offset,
    sensor_positions,
    smooth_attitude,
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
    from processing.positioning import window_taps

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


def test_track_names_are_public_in_positioning_and_not_forwarded():
    """The track frames are public through processing.positioning, and the attitude module no
    longer forwards them (no module ``__getattr__``)."""
    import processing.positioning as positioning
    from processing.positioning import _orientation as orientation
    from processing.positioning import _track_frames as track_frames

    assert positioning.attitude_from_track is track_frames.attitude_from_track
    assert positioning.minimal_twist_frames is track_frames.minimal_twist_frames
    assert positioning.tangent_frames is track_frames.tangent_frames
    assert positioning.pitch_from_track is track_frames.pitch_from_track
    assert not hasattr(orientation, "tangent_frames")
    assert not hasattr(orientation, "__getattr__")
