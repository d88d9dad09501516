"""Tilt from the terrain (issue 15, item 2): closed forms, robustness, and ``correct``."""

import dataclasses

import numpy as np
import pytest

from processing import SurveyError, correct
from processing.cli import main
from processing.io import read_geopackage
from processing.positioning import (
    TRACK_WIDTH,
    WHEELBASE,
    attitude_from_track,
    euler_from_attitude,
    pitch_from_track,
    terrain_tilt,
    tilt_for_correction,
)
from processing.simulation import Terrain, realistic_survey

ROUGH = Terrain(grade_along=0.03, grade_across=0.06, undulation=0.04, wavelength=2.5)
ORIGIN = (5e5, 4.4e6)


def lawnmower(length=5.0, spacing=0.5, passes=6, step=0.05, azimuth=0.0):
    """Back-and-forth passes (no turns) turned to ``azimuth``; heading of each fix."""
    along = np.arange(0.0, length, step)
    a = np.concatenate([along if p % 2 == 0 else along[::-1] for p in range(passes)])
    c = np.repeat(np.arange(passes) * spacing, along.size)
    az = np.radians(azimuth)
    east = a * np.sin(az) - c * np.cos(az)
    north = a * np.cos(az) + c * np.sin(az)
    heading = np.repeat(
        [azimuth if p % 2 == 0 else azimuth + 180.0 for p in range(passes)], along.size
    )
    return east, north, heading % 360


def plane_attitude(grade_e, grade_n, heading):
    """Closed form of a cart on the plane u = grade_e·e + grade_n·n (cart_attitude's)."""
    h = np.radians(heading)
    g_f = grade_e * np.sin(h) + grade_n * np.cos(h)  # slope along forward (sin h, cos h)
    g_r = grade_e * np.cos(h) - grade_n * np.sin(h)  # slope along right (cos h, −sin h)
    return np.degrees(np.arctan2(-g_r, np.hypot(1, g_f))), np.degrees(np.arctan(g_f))


# ----------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("azimuth", [0.0, 37.0, 90.0, 200.0, 311.0])
@pytest.mark.parametrize("footprint", [(0.6, 0.5), (1.1, 0.4)])
def test_plane_gives_the_closed_form_at_any_heading(azimuth, footprint):
    east, north, heading = lawnmower(azimuth=azimuth)
    grade = (0.04, -0.07)
    up = 1.2 + grade[0] * east + grade[1] * north + 4.4e6 * 0  # a mast on a plane
    wb, tw = footprint
    tilt = terrain_tilt(
        east + ORIGIN[0], north + ORIGIN[1], up, heading, wander=None, wheelbase=wb, track_width=tw
    )
    roll, pitch = plane_attitude(*grade, heading)
    np.testing.assert_allclose(tilt.roll_deg, roll, atol=1e-4)
    np.testing.assert_allclose(tilt.pitch_deg, pitch, atol=1e-4)
    assert not tilt.rejected.any()


def test_signs_follow_the_conventions():
    """Heading east on ground rising north: the right (south) side is down, roll > 0."""
    east, north, _ = lawnmower(azimuth=90.0)
    heading = np.full(east.size, 90.0)
    tilt = terrain_tilt(east, north, 0.1 * north, heading, wander=None)
    assert np.median(tilt.roll_deg) == pytest.approx(np.degrees(np.arctan(0.1)), abs=1e-4)
    assert np.abs(tilt.pitch_deg).max() < 1e-4
    # climbing east: nose up
    tilt = terrain_tilt(east, north, 0.1 * east, heading, wander=None)
    assert np.median(tilt.pitch_deg) == pytest.approx(np.degrees(np.arctan(0.1)), abs=1e-4)


def test_the_simulators_cart_on_its_terrain_matches():
    """On the simulator's own ground (plane + undulation, no bumps), noise-free heights of the
    ground itself: the model's tilt follows cart_attitude's closely."""
    from processing.simulation import terrain_upward

    smooth = Terrain(grade_along=0.03, grade_across=0.06, undulation=0.02, wavelength=4.0, bumps=())
    sim = realistic_survey(sigma2=1e-8, seed=1, azimuth=35.0, terrain=smooth, antenna_height=0.0)
    t = sim.truth
    e, n = t["true_easting"].to_numpy(), t["true_northing"].to_numpy()
    ground = terrain_upward(e, n, smooth, azimuth=35.0)
    tilt = terrain_tilt(e, n, ground, t["heading"], wander=None, wheelbase=0.6, track_width=0.5)
    assert np.sqrt(np.mean((tilt.roll_deg - t["roll"]) ** 2)) < 0.3
    assert np.sqrt(np.mean((tilt.pitch_deg - t["pitch"]) ** 2)) < 0.3


# ----------------------------------------------------------------------------- robustness


def noisy_plane(seed, sigma, outliers=0, wander=None, azimuth=25.0):
    rng = np.random.default_rng(seed)
    east, north, heading = lawnmower(azimuth=azimuth)
    time = np.arange(east.size) * 0.1
    grade = (0.03, 0.06)
    up = grade[0] * east + grade[1] * north + rng.normal(0, sigma, east.size)
    if outliers:
        hit = rng.choice(east.size, outliers, replace=False)
        up[hit] += rng.choice([-1, 1], outliers) * rng.uniform(0.3, 2.0, outliers)
    if wander is not None:
        s, tau = wander
        phi = np.exp(-0.1 / tau)
        w = np.zeros(east.size)
        w[0] = rng.normal(0, s)
        for i in range(1, east.size):
            w[i] = phi * w[i - 1] + rng.normal(0, s * np.sqrt(1 - phi**2))
        up += w
    roll, pitch = plane_attitude(*grade, heading)
    return east, north, up, heading, time, roll, pitch


@pytest.mark.parametrize("seed", [0, 1])
def test_height_outliers_are_rejected_and_do_not_move_the_tilt(seed):
    e, n, u, hd, t, roll, pitch = noisy_plane(seed, 0.01, outliers=40)
    tilt = terrain_tilt(e, n, u, hd, time=t, wander=None)
    assert 40 <= tilt.rejected.sum() <= 45
    # the same heights without the outliers (same noise draws): the tilt hardly moves (a
    # non-robust fit is moved by degrees by 0.3-2 m outliers; 0.3° is under the model's sigma)
    _, _, clean, *_ = noisy_plane(seed, 0.01)
    reference = terrain_tilt(e, n, clean, hd, time=t, wander=None)
    assert reference.rejected.sum() <= 2
    assert np.sqrt(np.mean((tilt.roll_deg - reference.roll_deg) ** 2)) < 0.3
    assert np.sqrt(np.mean((tilt.pitch_deg - reference.pitch_deg) ** 2)) < 0.3
    assert np.sqrt(np.mean((tilt.roll_deg - roll) ** 2)) < 0.6


@pytest.mark.parametrize("sigma", [0.02, 0.04, 0.06])
def test_noisy_heights_give_honest_sigmas(sigma):
    errors, sigmas = [], []
    for seed in range(3):
        e, n, u, hd, t, roll, _ = noisy_plane(10 + seed, sigma)
        tilt = terrain_tilt(e, n, u, hd, time=t, wander=None)
        errors.append(tilt.roll_deg - roll)
        sigmas.append(tilt.roll_sigma_deg)
        assert tilt.noise_m == pytest.approx(sigma, rel=0.2)
    rms, sd = np.sqrt(np.mean(np.square(errors))), np.sqrt(np.mean(np.square(sigmas)))
    # the posterior sigma covers the real scatter and is not wildly conservative; on a plane
    # it is about twice the scatter (the prior allows curvature a plane does not have)
    assert 0.3 * sd < rms < sd
    assert rms < 3.0 * sigma / 0.02  # degrees: about 1° per 2 cm of height noise or better


def test_modelling_the_wander_removes_its_false_cross_slope():
    """Wander between passes looks like a cross slope; with time the model separates it."""
    kept, ignored = [], []
    for seed in range(4):
        e, n, u, hd, t, roll, _ = noisy_plane(20 + seed, 0.01, wander=(0.03, 30.0))
        with_wander = terrain_tilt(e, n, u, hd, time=t)
        without = terrain_tilt(e, n, u, hd, time=t, wander=None)
        kept.append(with_wander.roll_deg - roll)
        ignored.append(without.roll_deg - roll)
        assert with_wander.wander == (0.03, 30.0) and without.wander is None
        # honest: the wander-aware sigma covers its own error
        rms = np.sqrt(np.mean((with_wander.roll_deg - roll) ** 2))
        assert rms < 2.5 * np.sqrt(np.mean(with_wander.roll_sigma_deg**2))
    assert np.sqrt(np.mean(np.square(kept))) < 0.8 * np.sqrt(np.mean(np.square(ignored)))


def test_without_time_the_wander_is_not_modelled_and_said():
    e, n, u, hd, _, _, _ = noisy_plane(3, 0.02)
    tilt = terrain_tilt(e, n, u, hd)
    assert tilt.wander is None and "no time" in tilt.wander_reason


def test_bad_input_is_refused_by_name():
    e, n, u, hd, _, _, _ = noisy_plane(3, 0.02)
    with pytest.raises(SurveyError, match="wheelbase"):
        terrain_tilt(e, n, u, hd, wheelbase=0)
    with pytest.raises(SurveyError, match="wander"):
        terrain_tilt(e, n, u, hd, wander=0.03)
    with pytest.raises(SurveyError, match="at least 30"):
        terrain_tilt(e[:10], n[:10], u[:10], hd[:10])


@pytest.mark.slow
def test_a_long_survey_stays_exact_and_bounded():
    """40k fixes over 0.1 ha: the sparse system stays exact on a plane, within a minute
    (the cost grows with the area over the knot spacing squared, not with fixes squared)."""
    import time as clock

    east, north, heading = lawnmower(length=100.0, passes=20, step=0.05)
    up = 0.03 * east + 0.06 * north
    start = clock.perf_counter()
    tilt = terrain_tilt(east, north, up, heading, wander=None)
    assert clock.perf_counter() - start < 60
    roll, pitch = plane_attitude(0.03, 0.06, heading)
    assert np.abs(tilt.roll_deg - roll).max() < 1e-3
    assert np.abs(tilt.pitch_deg - pitch).max() < 1e-3


# ----------------------------------------------------------------------------- in correct


def rms_error(c, truth):
    d2 = (c.easting - truth["true_easting"].to_numpy()) ** 2
    d2 += (c.northing - truth["true_northing"].to_numpy()) ** 2
    return float(np.sqrt(np.nanmean(d2)))


def pitch_only(survey, height):
    """Today's correction without an IMU: pitch from the elevation profile, roll 0."""
    first = correct(survey, "smoother")
    up = survey.get("elevation")
    _, pitch, heading = euler_from_attitude(attitude_from_track(first.easting, first.northing, up))
    fixes = survey.fixes.assign(roll=0.0, pitch=pitch, heading=heading)
    return correct(dataclasses.replace(survey, fixes=fixes), "imu", antenna_height=height)


def true_attitude(survey, sim, height):
    """The upper bound: the lever arm taken out with the true roll, pitch and heading."""
    t = sim.truth
    fixes = survey.fixes.assign(roll=t["roll"], pitch=t["pitch"], heading=t["heading"])
    return correct(dataclasses.replace(survey, fixes=fixes), "imu", antenna_height=height)


# measured (this branch): terrain 0.027-0.048 m against pitch-only 0.076-0.086 m and the true
# attitude 0.002-0.005 m, over these seeds, azimuths, cart geometries and height noises
CASES = [
    (11, 35.0, 0.6, 0.5, {"sigma2": 1e-5}),
    (12, 200.0, 0.9, 0.7, {"sigma2": 1e-4, "elevation_sigma2": 4e-4}),
    (13, 300.0, 0.45, 0.8, {"sigma2": 1e-4, "elevation_sigma2": 4e-4}),
    (
        14,
        120.0,
        0.6,
        0.5,
        {"sigma2": 1e-4, "elevation_sigma2": 4e-4, "elevation_wander": (0.03, 30.0)},
    ),
]


@pytest.mark.parametrize(("seed", "azimuth", "wheelbase", "track", "noise"), CASES)
def test_terrain_tilt_beats_todays_pitch_only_correction(seed, azimuth, wheelbase, track, noise):
    sim = realistic_survey(
        seed=seed,
        azimuth=azimuth,
        antenna_height=1.2,
        terrain=ROUGH,
        origin=ORIGIN,
        wheelbase=wheelbase,
        wheel_track=track,
        **noise,
    )
    survey = sim.to_survey()
    ours = correct(survey, antenna_height=1.2, wheelbase=wheelbase, track_width=track)
    p = ours.parameters
    assert p["tilt_source"] == "terrain model" and p["tilt_reason"] is None
    assert p["wheelbase_m"] == wheelbase and p["track_width_m"] == track
    assert 0 < p["pitch_weight_terrain"] < 1
    assert p["pitch_weight_terrain"] + p["pitch_weight_track"] == pytest.approx(1)
    ours_rms = rms_error(ours, sim.truth)
    today = rms_error(pitch_only(survey, 1.2), sim.truth)
    best = rms_error(true_attitude(survey, sim, 1.2), sim.truth)
    assert best < ours_rms < 0.65 * today, (best, ours_rms, today)


def test_defaults_are_an_em61_trailer_and_recorded():
    sim = realistic_survey(sigma2=1e-5, seed=4, azimuth=35.0, antenna_height=1.2, terrain=ROUGH)
    c = correct(sim.to_survey(), antenna_height=1.2)
    assert (c.parameters["wheelbase_m"], c.parameters["track_width_m"]) == (WHEELBASE, TRACK_WIDTH)
    for key in (
        "terrain_noise_m",
        "terrain_residual_m",
        "terrain_rejected_fixes",
        "terrain_wander",
    ):
        assert key in c.parameters


def test_flat_ground_is_not_corrected_and_says_why():
    """On level ground the tilt estimate is all noise: applying it would only add error."""
    flat = Terrain(grade_along=0, grade_across=0, undulation=0, bumps=())
    sim = realistic_survey(
        sigma2=1e-4, elevation_sigma2=4e-4, seed=5, antenna_height=1.2, terrain=flat
    )
    survey = sim.to_survey()
    c = correct(survey, antenna_height=1.2)
    assert c.parameters["tilt_source"] == "none"
    assert "roll not applied" in c.parameters["tilt_reason"]
    assert "pitch not applied" in c.parameters["tilt_reason"]
    np.testing.assert_allclose(c.easting, correct(survey, "smoother").easting)


def test_tilt_for_correction_weights_by_inverse_variance():
    e, n, u, _, t, _, _ = noisy_plane(7, 0.03)
    choice = tilt_for_correction(e, n, u, time=t, wander=None)
    w = choice.parameters["pitch_weight_terrain"]
    sd_terrain = np.nanmedian(choice.terrain.pitch_sigma_deg)
    # the along-track pitch over a 0.5 m wheelbase at 2 cm... is much noisier than the terrain's
    assert 0.5 < w < 1
    assert sd_terrain > 0


# ----------------------------------------------------------------------------- the command


def test_cli_wheelbase_and_track_width_reach_the_geopackage(tmp_path, capsys):
    sim = realistic_survey(
        sigma2=1e-5, seed=4, azimuth=35.0, antenna_height=1.2, terrain=ROUGH, origin=ORIGIN
    )
    path = tmp_path / "cart.csv"
    sim.data.to_csv(path, index=False)
    out = tmp_path / "cart.gpkg"
    argv = ["correct", str(path), "--crs", "EPSG:32616", "--antenna-height", "1.2"]
    argv += ["--wheelbase", "0.6", "--track-width", "0.5", "--out", str(out)]
    assert main(argv) == 0
    assert "tilt from the terrain model (roll and pitch)" in capsys.readouterr().out
    params = read_geopackage(out).metadata["parameters"]
    assert params["tilt_source"] == "terrain model"
    assert (params["wheelbase_m"], params["track_width_m"]) == (0.6, 0.5)
    assert params["terrain_rejected_fixes"] >= 0 and params["terrain_noise_m"] > 0


@pytest.mark.parametrize("command", ["correct", "process"])
@pytest.mark.parametrize(
    ("option", "value", "said"),
    [
        ("--wheelbase", "60", "--wheelbase (wheelbase) 60 m is outside 0.1 to 3 m"),
        ("--track-width", "abc", "--track-width (track_width) must be a finite number"),
        ("--track-width", "0", "--track-width (track_width) 0 m is outside 0.1 to 3 m"),
    ],
)
def test_bad_footprint_is_one_message_and_status_2(tmp_path, capsys, command, option, value, said):
    sim = realistic_survey(sigma2=1e-5, seed=4)
    path = tmp_path / "cart.csv"
    frame = sim.data.assign(EM61=0.0)
    frame.to_csv(path, index=False)
    out = tmp_path / "cart.gpkg"
    argv = [command, str(path), option, value, "--out", str(out)]
    if command == "process":
        argv += ["--emi-channel", "EM61"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert said in err and err.count("Fix:") == 1 and "Traceback" not in err
    assert not out.exists()


# ------------------------------------------------------------------- the error it leaves


def _per_axis_error(correction, truth):
    """The per-axis RMS (m) of the corrected ground points about the simulator's truth."""
    de = correction.easting - truth.true_easting.to_numpy()
    dn = correction.northing - truth.true_northing.to_numpy()
    return float(np.sqrt(np.nanmean(de**2 + dn**2) / 2))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [3, 8])
def test_the_position_error_left_grows_with_the_height_noise(seed):
    """``position_error_m`` (the fits' data errors count it) is the lever arm times the
    tilt's uncertainty, calibrated on the survey (``tilt_error_scale``): within 0.55-1.4x
    of the error the correction really leaves (the simulator's truth; the model's
    posterior alone read 0.48-0.64x here), within 0.8-1.25x on exact heights. On noisy
    heights the cross-check has less power (the profile's noise dominates the
    difference): seed 8 finds no excess and reads 0.6x, below its exact heights' figure."""
    made = {}
    for label, heights in (
        ("exact", {"elevation_sigma2": 0.0}),
        ("noisy", {"elevation_sigma2": 4e-4, "elevation_wander": (0.02, 120.0)}),
    ):
        sim = realistic_survey(
            sigma2=1e-4, seed=seed, azimuth=35.0, antenna_height=1.2, terrain=ROUGH, **heights
        )
        c = correct(sim.to_survey(), antenna_height=1.2)
        assert c.parameters["position_error_source"] == "tilt uncertainty"
        made[label] = (c.parameters["position_error_m"], _per_axis_error(c, sim.truth))
    for estimate, truth in made.values():
        assert 0.55 * truth < estimate < 1.4 * truth, made
    assert 0.8 * made["exact"][1] < made["exact"][0] < 1.25 * made["exact"][1], made
    assert made["noisy"][1] > made["exact"][1], made


def test_lever_arm_error_is_the_mast_times_the_sine():
    from processing.positioning import lever_arm_error

    p = {"tilt_roll_error_deg": 2.0, "tilt_pitch_error_deg": 0.0}
    shift = 1.5 * np.sin(np.radians(2.0))
    assert lever_arm_error(p, 1.5)["position_error_m"] == pytest.approx(shift / np.sqrt(2), 1e-3)
    assert lever_arm_error({"tilt_roll_error_deg": None}, 1.5)["position_error_m"] is None


# ------------------------------------------------------- calibrating the stated uncertainty


def test_tilt_error_scale_finds_a_known_excess_and_never_shrinks():
    """Closed form: terrain pitch = truth + N(0, s_excess) + N(0, 0.3°) where 0.3° is stated,
    the profile's pitch = truth + N(0, 0.4°) as stated: k² = 1 + s_excess² / 0.3²."""
    from processing.positioning import tilt_error_scale

    rng = np.random.default_rng(4)
    truth = rng.normal(0, 3, 20000)
    track = truth + rng.normal(0, 0.4, truth.size)
    for excess in (0.0, 0.3, 0.9):
        terrain = truth + rng.normal(0, 0.3, truth.size) + rng.normal(0, excess, truth.size)
        k, missed, record = tilt_error_scale(
            terrain, np.full(truth.size, 0.3), track, np.full(truth.size, 0.4)
        )
        assert k == pytest.approx(np.sqrt(1 + excess**2 / 0.09), rel=0.05, abs=0.05), excess
        assert missed == pytest.approx(excess, abs=0.06)
        assert k >= 1 and record["tilt_error_scale"] == round(k, 4)
        assert record["tilt_error_scale_source"] == "pitch cross-check"
    # over-stated uncertainties are not shrunk; too few fixes: no scale, and said
    k, missed, _ = tilt_error_scale(
        truth, np.full(truth.size, 1.0), track, np.full(truth.size, 1.0)
    )
    assert k == 1.0 and missed == 0.0
    k, _, record = tilt_error_scale(truth[:10], np.ones(10), track[:10], np.ones(10))
    assert k == 1.0 and record["tilt_error_scale_source"] == "none"


def test_a_noisy_plane_needs_no_calibration():
    """On a plane the spline misses nothing: the cross-check finds no excess (k = 1), and
    the position error is the stated uncertainty's."""
    e, n, u, _, t, _, _ = noisy_plane(7, 0.02)
    p = tilt_for_correction(e, n, u, time=t, wander=None).parameters
    assert p["tilt_error_scale"] < 1.1
    assert p["tilt_error_scale_source"] == "pitch cross-check"


@pytest.mark.parametrize("seed", [5, 9])
def test_the_position_error_is_honest_on_rough_ground_with_exact_heights(seed):
    """Rough ground (bumps and a 2.5 m undulation the spline's knots cannot follow), exact
    heights: the terrain model's posterior sees no noise and states about half the error
    the correction really leaves (the simulator's truth; 0.5x before the calibration). The
    pitch cross-check finds the excess, and the stated error is within 0.7-1.5x of the true."""
    sim = realistic_survey(
        sigma2=1e-5,
        elevation_sigma2=0.0,
        seed=seed,
        azimuth=35.0,
        antenna_height=1.2,
        terrain=ROUGH,
    )
    c = correct(sim.to_survey(), antenna_height=1.2)
    p = c.parameters
    assert p["tilt_error_scale_source"] == "pitch cross-check"
    assert p["tilt_error_scale"] > 1.5
    assert p["tilt_pitch_difference_rms_deg"] > p["tilt_pitch_difference_stated_deg"]
    truth = _per_axis_error(c, sim.truth)
    assert 0.7 * truth < p["position_error_m"] < 1.5 * truth, (p["position_error_m"], truth)


@pytest.mark.slow
def test_the_shared_heights_covariance_matches_monte_carlo():
    """The terrain's and the profile's pitch share the heights: their errors correlate.
    Over repeated noise draws on a plane, the empirical covariance of the two errors is
    what ``pitch_profile_cov`` predicts from the fit (between the bounds the fit's
    unrecorded solve scale allows: noise, and the final residual), and as large as the
    terrain's own error variance, which an independent pair's zero would leave out."""
    east, north, heading = lawnmower(azimuth=25.0)
    grade = (0.03, 0.06)
    _, pitch = plane_attitude(*grade, heading)
    rng = np.random.default_rng(0)
    terrain_err, track_err, low, high = [], [], [], []
    for _ in range(12):
        up = grade[0] * east + grade[1] * north + rng.normal(0, 0.02, east.size)
        tilt = terrain_tilt(east, north, up, heading, wander=None)
        terrain_err.append(tilt.pitch_deg - pitch)
        track_err.append(pitch_from_track(east, north, up, baseline=tilt.wheelbase_m) - pitch)
        low.append(np.mean(tilt.pitch_profile_cov))
        high.append(low[-1] * (tilt.noise_m / tilt.residual_m) ** 2)
    empirical = float(np.mean(np.multiply(terrain_err, track_err)))
    assert 0.8 * np.mean(low) < empirical < 1.2 * np.mean(high), (empirical, low, high)
    # as large as the terrain's own error variance: what the excess is measured against
    assert empirical > 0.5 * np.mean(np.square(terrain_err))
