"""Tests of processing.dipoles._search and _linear: linear parts at a trial position, starts.

References: the forward models of processing.dipoles._forward (the design matrices must
reproduce them exactly), eigen-decomposition of a known tensor, and recovery of
random noise-free targets and close pairs, whose global minimum is the truth.
"""

import numpy as np
import pytest

from processing.dipoles import (
    axisymmetric,
    best_tensor,
    candidates,
    emi_response,
    fit_emi,
    fit_mag,
    joint_positions,
    mag_anomaly,
    mag_design,
    refine_joint,
    tensor_design,
)
from processing.dipoles._forward import field_direction

FIELD = (65.0, 2.0)


def cart_patch():
    """Five cart passes 0.5 m apart, readings every 5 cm over 3 m."""
    e, n = np.meshgrid(np.arange(-1.0, 1.0001, 0.5), np.arange(-1.5, 1.5001, 0.05))
    return e.ravel(), n.ravel()


def random_emi_targets(count, seed=3, offset=0.3, shallowest=0.3):
    """UXO-like EMI targets within ``offset`` (m) of the origin (the report's Table 1 ranges)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        m1 = rng.uniform(3.0, 10.0)
        yield {
            "target_easting": rng.uniform(-offset, offset),
            "target_northing": rng.uniform(-offset, offset),
            "depth": rng.uniform(shallowest, 1.0),
            "m1": m1,
            "m2": float(np.clip(m1 * rng.uniform(2.0, 10.0), 10.0, 100.0)),
            # θ from the vertical and φ from east drawn as before, given in our senses
            "axis_inclination": float(np.degrees(np.arccos(rng.uniform(-1, 1)))) - 90.0,
            "axis_azimuth": (90.0 - rng.uniform(0.0, 360.0)) % 360.0,
        }


def test_tensor_design_reproduces_the_axisymmetric_response():
    e, n = cart_patch()
    up = np.full(e.size, 0.4)
    for truth in random_emi_targets(5):
        i, z = np.radians(truth["axis_inclination"]), np.radians(truth["axis_azimuth"])
        a = np.array([np.cos(i) * np.sin(z), np.cos(i) * np.cos(z), -np.sin(i)])  # (e, n, u)
        tensor = truth["m1"] * np.eye(3) + (truth["m2"] - truth["m1"]) * np.outer(a, a)
        entries = tensor[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]
        position = [[truth["target_easting"], truth["target_northing"], truth["depth"]]]
        design = tensor_design(e, n, up, position)[0]
        np.testing.assert_allclose(design @ entries, emi_response(e, n, up, **truth), rtol=1e-10)
        found, rss = best_tensor(e, n, up, emi_response(e, n, up, **truth), position[0])
        np.testing.assert_allclose(found, tensor, rtol=1e-6, atol=1e-6)
        m1, m2, inc, az = axisymmetric(found)[0]
        assert m1 == pytest.approx(truth["m1"], rel=1e-6)
        assert m2 == pytest.approx(truth["m2"], rel=1e-6)
        # the axis up to its sign; axisymmetric gives degrees, azimuth in [0, 180)
        assert 0.0 <= az < 180.0 and -90.0 <= inc <= 90.0
        inc, az = np.radians(inc), np.radians(az)
        b = np.array([np.cos(inc) * np.sin(az), np.cos(inc) * np.cos(az), -np.sin(inc)])
        assert abs(b @ a) == pytest.approx(1.0, abs=1e-8)


def test_plate_like_reading_of_a_plate():
    m1, m2, inc, _ = axisymmetric(np.diag([9.0, 9.0, 2.0]))[1]
    assert (m1, m2, inc) == pytest.approx((9.0, 2.0, -90.0))  # vertical: the upper end


def test_mag_design_reproduces_mag_anomaly():
    e, n = cart_patch()
    up = np.full(e.size, 0.3)
    moment = (0.2, -0.4, 0.3)
    design = mag_design(e, n, up, [[0.1, -0.2, 0.6]], field_direction(*FIELD))[0]
    expected = mag_anomaly(
        e,
        n,
        up,
        target_easting=0.1,
        target_northing=-0.2,
        depth=0.6,
        moment=moment,
        field_inclination=FIELD[0],
        field_declination=FIELD[1],
    )
    np.testing.assert_allclose(design @ moment, expected, rtol=1e-10)


def test_candidates_find_random_targets_from_the_patch_centre():
    e, n = cart_patch()
    up = np.full(e.size, 0.4)
    for truth in random_emi_targets(8):
        data = emi_response(e, n, up, **truth)
        best = candidates("emi", e, n, up, data, (0.0, 0.0), depth_bounds=(0.05, 3.0))[0]
        np.testing.assert_allclose(
            best[:3], [truth[k] for k in ("target_easting", "target_northing", "depth")], atol=1e-3
        )


def utm_window(azimuth=114.0, origin=(501100.0, 4400500.0)):
    """Cart passes 0.5 m apart at a survey's azimuth and UTM origin, within 1 m of it."""
    e, n = np.meshgrid(np.arange(-1.25, 1.2501, 0.5), np.arange(-1.5, 1.5001, 0.05))
    e, n = e.ravel(), n.ravel()
    keep = np.hypot(e, n) <= 1.0
    a = np.radians(azimuth)
    e, n = e[keep], n[keep]
    return np.cos(a) * e - np.sin(a) * n + origin[0], np.sin(a) * e + np.cos(a) * n + origin[1]


def test_fits_reach_the_global_minimum_on_inclined_targets():
    # On a pick's 1 m window in UTM coordinates, inclined targets with m2 >> m1 used
    # to trap the angle search in sphere- or plate-like false minima (5 of these 10
    # fits, with misfits many times the noise).
    e, n = utm_window()
    rng = np.random.default_rng(0)
    elsewhere = 0
    for truth in random_emi_targets(10, seed=11, offset=0.35, shallowest=0.4):
        truth["target_easting"] += 501100.0
        truth["target_northing"] += 4400500.0
        clean = emi_response(e, n, 0.4, **truth)
        data = clean + rng.normal(0.0, 0.2, e.size)
        fit = fit_emi(e, n, 0.4, data, bounds={"depth": (0.05, 3.0)})
        # No false minimum: the fit explains the data at least as well as the truth does.
        at_truth = np.sqrt(np.mean((data - clean) ** 2))
        assert fit.misfit <= at_truth * (1 + 1e-6)
        close = all(
            fit.parameters[name] == pytest.approx(truth[name], abs=0.05)
            for name in ("target_easting", "target_northing", "depth")
        )
        # A fit away from the truth must fit strictly better: then the data, not the
        # search, chose it (one of these, a weak 0.94 m deep target on a 1 m window, lies
        # 0.4 m shallower with a lower misfit, as it does placed near (0, 0)).
        if not close:
            assert fit.misfit < at_truth * 0.99
            elsewhere += 1
    assert elsewhere <= 1


def test_magnetic_fit_of_a_random_moment():
    e, n = cart_patch()
    rng = np.random.default_rng(5)
    for _ in range(4):
        moment = rng.normal(size=3)
        moment *= rng.uniform(0.05, 1.0) / np.linalg.norm(moment)
        truth = dict(target_easting=rng.uniform(-0.3, 0.3), target_northing=0.1, depth=0.7)
        data = mag_anomaly(
            e,
            n,
            0.3,
            **truth,
            moment=moment,
            field_inclination=FIELD[0],
            field_declination=FIELD[1],
        )
        fit = fit_mag(e, n, 0.3, data, field_inclination=FIELD[0], field_declination=FIELD[1])
        for name, value in truth.items():
            assert fit.parameters[name] == pytest.approx(value, abs=1e-3), name


def close_pairs(count, seed=5):
    """Pairs of UXO-like EMI targets 0.6-0.9 m apart around the origin, at different depths."""
    rng = np.random.default_rng(seed)
    for first, second in zip(
        random_emi_targets(count, seed, offset=0.1),
        random_emi_targets(count, seed + 1, 0.1),
        strict=True,
    ):
        gap, angle = rng.uniform(0.6, 0.9), rng.uniform(0, 2 * np.pi)
        first["target_easting"] -= 0.5 * gap * np.cos(angle)
        first["target_northing"] -= 0.5 * gap * np.sin(angle)
        second["target_easting"] += 0.5 * gap * np.cos(angle)
        second["target_northing"] += 0.5 * gap * np.sin(angle)
        yield first, second


def test_joint_positions_find_close_pairs_from_offset_starts():
    # Noise-free, so the global minimum is the truth (residual zero); the starts are
    # 0.3 m off at a wrong depth, where one-at-a-time placement stalls between the two.
    e, n = cart_patch()
    up = np.full(e.size, 0.4)
    rng = np.random.default_rng(9)
    for first, second in close_pairs(6):
        data = emi_response(e, n, up, **first) + emi_response(e, n, up, **second)
        truth = np.array(
            [[t["target_easting"], t["target_northing"], t["depth"]] for t in (first, second)]
        )
        start = truth + np.column_stack([rng.normal(0, 0.2, (2, 2)), [0.0, 0.0]])
        start[:, 2] = 0.5
        found, tensors, rss = joint_positions("emi", e, n, up, data, start, depth_bounds=(0.05, 3))
        order = np.argsort(found[:, 0])  # which dipole took which target is free
        np.testing.assert_allclose(found[order], truth[np.argsort(truth[:, 0])], atol=0.01)
        assert rss < 1e-6 * float(data @ data)
        rank = np.argsort(np.argsort(truth[:, 0]))
        for t, tensor in zip((first, second), tensors[order][rank], strict=True):
            m1, m2 = axisymmetric(
                np.array(
                    [
                        [tensor[0], tensor[3], tensor[4]],
                        [tensor[3], tensor[1], tensor[5]],
                        [tensor[4], tensor[5], tensor[2]],
                    ]
                )
            )[0][:2]
            assert (m1, m2) == pytest.approx((t["m1"], t["m2"]), rel=0.02)


def test_joint_positions_of_a_magnetic_pair_match_the_truth():
    e, n = cart_patch()
    up = np.full(e.size, 0.3)
    direction = field_direction(*FIELD)
    moments = [(0.3, -0.2, 0.5), (-0.4, 0.1, 0.2)]
    truth = np.array([[-0.35, 0.1, 0.5], [0.35, -0.15, 0.8]])
    data = sum(
        mag_anomaly(
            e,
            n,
            up,
            target_easting=t[0],
            target_northing=t[1],
            depth=t[2],
            moment=m,
            field_inclination=FIELD[0],
            field_declination=FIELD[1],
        )
        for t, m in zip(truth, moments, strict=True)
    )
    start = truth + [[0.25, -0.2, -0.2], [-0.2, 0.25, -0.4]]
    found, found_moments, _ = joint_positions(
        "mag", e, n, up, data, start, direction=direction, depth_bounds=(0.05, 3)
    )
    order = np.argsort(found[:, 0])  # truth is sorted by easting
    np.testing.assert_allclose(found[order], truth, atol=0.01)
    np.testing.assert_allclose(found_moments[order], moments, atol=0.01)


def test_refine_joint_search_recovers_a_pair_a_local_refinement_cannot():
    # The start a one-at-a-time fit leaves: the strong target's dipole between the
    # two, the weak one off to the side. Locally refined it stays wrong; with the
    # joint position search both targets are found.
    e, n = cart_patch()
    up = np.full(e.size, 0.4)
    strong = dict(
        target_easting=-0.3,
        target_northing=0.0,
        depth=0.45,
        m1=8.0,
        m2=60.0,
        axis_inclination=-10.0,
        axis_azimuth=60.0,
    )
    weak = dict(
        target_easting=0.4,
        target_northing=0.1,
        depth=0.8,
        m1=4.0,
        m2=30.0,
        axis_inclination=-50.0,
        axis_azimuth=330.0,
    )
    data = emi_response(e, n, up, **strong) + emi_response(e, n, up, **weak)
    middle = dict(strong, target_easting=0.0, target_northing=0.05, depth=0.55)
    side = dict(weak, target_easting=0.9, target_northing=-0.5, depth=0.3)
    starts = [fit_emi(e, n, up, emi_response(e, n, up, **d), n_starts=1) for d in (middle, side)]
    local = refine_joint("emi", e, n, up, data, starts)
    searched = refine_joint("emi", e, n, up, data, starts, search=True)

    def error(fits):
        return max(
            min(
                np.hypot(
                    f.parameters["target_easting"] - t["target_easting"],
                    f.parameters["target_northing"] - t["target_northing"],
                )
                + abs(f.parameters["depth"] - t["depth"])
                for f in fits
            )
            for t in (strong, weak)
        )

    assert error(local) > 0.1
    assert error(searched) < 0.01
    assert searched[0].misfit < 1e-3 * local[0].misfit


def test_noise_correlated_along_track_does_not_earn_a_second_dipole():
    """One target under wandering (AR(1)) noise: BIC counting the residual as independent
    data added a dipole to soak up the wander in 7 of 12 windows; counting its effective
    size (``effective_size``) it keeps one in at least 9."""
    from scipy.signal import lfilter

    from processing.dipoles import effective_size, fit_seeded

    xs = np.arange(-1.2, 1.2, 0.05)
    east = np.tile(xs, 3)
    north = np.repeat([-0.5, 0.0, 0.5], xs.size)
    target = dict(target_easting=0.05, target_northing=0.1, depth=0.3, m1=0.5, m2=2.0,
                  axis_inclination=20.0, axis_azimuth=60.0)  # fmt: skip
    signal = emi_response(east, north, 0.4, **target)
    single = 0
    for seed in range(12):
        rng = np.random.default_rng(seed)
        wander = lfilter(
            [1.0], [1.0, -0.95], rng.normal(0.0, 0.5 * np.sqrt(1 - 0.95**2), xs.size * 3)
        )
        assert effective_size(wander) < 0.2 * wander.size
        result = fit_seeded("emi", east, north, np.full(east.size, 0.4), signal + wander,
                            [(0.0, 0.0)], max_extra=1, noise=np.full(east.size, 0.5),
                            bounds={"depth": (0.05, 3.0)})  # fmt: skip
        single += result.n_dipoles == 1
    assert single >= 9
