"""The steps of processing.anomalies.fit_anomalies on small hand-made cases.

Grouping (against a brute-force single-linkage partition), joining residual picks, dedupe,
the close-fit refit, and the AnomalySettings that drives them (checks and effects).
"""

import dataclasses

import numpy as np
import pandas as pd
import pytest

from processing import read_survey
from processing.anomalies import (
    AnomalySettings,
    dedupe,
    grid,
    group_labels,
    join_picks,
    pick_anomalies,
    refit_close,
)
from processing.dipoles import EMI_PARAMETERS, DipoleFit, emi_response
from processing.errors import SurveyError, ValueRangeError
from processing.workflow import process_survey

DEFAULTS = AnomalySettings()
HEIGHT = 0.4  # EMI sensor height above the ground (m)
ORIGIN = (500000.0, 4400000.0)  # UTM-sized coordinates, as a real survey's


def _emi(easting, northing, depth, m1):
    """EMI target parameters by name: horizontal east-west axis, m2 = 2 m1 (mV·m⁶)."""
    return dict(
        zip(EMI_PARAMETERS, (easting, northing, depth, m1, 2.0 * m1, 0.0, 90.0), strict=True)
    )


def _emi_fit(easting, northing, depth, m1):
    """A DipoleFit of an EMI target at the given position (m) and strength (mV·m⁶)."""
    parameters = _emi(easting, northing, depth, m1)
    return DipoleFit(
        "emi",
        parameters,
        {name: 0.01 for name in parameters},
        np.eye(len(parameters)),
        tuple(parameters),
        misfit=0.1,
        coherence=0.95,
        n_points=100,
        m2_m1=2.0,
        converged=True,
        n_starts=1,
        cost=1.0,
    )


def _position(fit):
    return np.array([fit.parameters["target_easting"], fit.parameters["target_northing"]])


# ---- grouping ------------------------------------------------------------------------


def _groups_brute_force(easting, northing, radius):
    """The O(n²) union loop the grouping replaced: the reference partition."""
    n = len(easting)
    group = np.arange(n)
    for i in range(n):
        for j in range(i + 1, n):
            if np.hypot(easting[i] - easting[j], northing[i] - northing[j]) < 2 * radius:
                group[group == group[j]] = group[i]
    return group


def _partition(labels):
    return {frozenset(np.flatnonzero(labels == g).tolist()) for g in np.unique(labels)}


def test_groups_are_the_brute_force_partition():
    rng = np.random.default_rng(4)
    for trial in range(40):
        n = int(rng.integers(0, 60))
        east = ORIGIN[0] + rng.uniform(0, 10, n)
        north = ORIGIN[1] + rng.uniform(0, 6, n)
        if trial % 4 == 0 and n > 1:  # ties: points exactly 2 radius apart stay apart
            east[1], north[1] = east[0] + 1.0, north[0]
        radius = float(rng.uniform(0.1, 1.0)) if trial % 4 else 0.5
        labels = group_labels(east, north, radius)
        assert labels.shape == (n,)
        assert _partition(labels) == _partition(_groups_brute_force(east, north, radius))
        # numbered 0, 1, ... in the order of each group's first pick
        first = [int(labels[k]) for k in sorted(np.unique(labels, return_index=True)[1])]
        assert first == list(range(len(first)))


def _picks(easting, group_id=None):
    table = pd.DataFrame({"easting": np.asarray(easting, float), "northing": 0.0})
    if group_id is not None:
        table["group_id"] = group_id
    return table


def test_residual_picks_join_their_nearest_group_and_never_merge_two():
    found = _picks([0.0, 3.0, 3.4], group_id=[0, 1, 1])
    # 1.4 m from group 0 and 1.6 m from group 1: both within 2 m, the nearer wins and the
    # two old groups stay apart; 10 and 10.5 are far from all: one new group, numbered
    # after the old ones (new ids are unique, not necessarily consecutive)
    more = _picks([1.4, 10.0, 10.5, 20.0])
    joined = join_picks(found, more, 2.0)
    assert joined[0] == 0 and joined[1] == joined[2]
    assert len({joined[1], joined[3]}) == 2 and min(joined[1], joined[3]) > 1
    # nothing old to join: the new picks are linked among themselves only
    assert join_picks(_picks([], group_id=[]), _picks([0.0, 1.0, 5.0]), 2.0).tolist() == [0, 0, 1]


def test_group_distance_decides_which_picks_are_fitted_together():
    # two EMI anomalies 1.5 m apart: apart at the default 1.2 window radii, one group at 1.6
    e, n = np.meshgrid(np.arange(0, 6.0001, 0.05), np.arange(0, 3.0001, 0.05))
    values = sum(40.0 * np.exp(-((e - a) ** 2 + (n - 1.5) ** 2) / 0.1) for a in (2.25, 3.75))
    g = grid(e.ravel(), n.ravel(), values.ravel(), spacing=0.1)
    apart = pick_anomalies("emi", "EM61", g, 0.1)
    together = pick_anomalies("emi", "EM61", g, 0.1, settings=AnomalySettings(group_distance=1.6))
    assert len(apart) == len(together) == 2
    assert apart.group_id.tolist() == [0, 1] and together.group_id.tolist() == [0, 0]


# ---- dedupe --------------------------------------------------------------------------


def test_dedupe_keeps_the_stronger_of_two_close_fits_in_order():
    weak, strong = _emi_fit(10.0, 5.0, 0.5, 2.0), _emi_fit(10.2, 5.0, 0.5, 8.0)
    far = _emi_fit(12.0, 5.0, 0.5, 1.0)
    distance = DEFAULTS.dedupe_distance
    assert 0.2 < distance
    assert dedupe([weak, strong, far], 0.4, distance) == [strong, far]
    # a deeper dipole of the same moment gives less signal: the shallow one is the target
    shallow, deep = _emi_fit(10.0, 5.0, 0.3, 5.0), _emi_fit(10.1, 5.1, 0.9, 5.0)
    assert dedupe([deep, shallow], 0.4, distance) == [shallow]


def test_dedupe_keeps_fits_farther_apart_than_its_distance():
    fits = [_emi_fit(0.0, 0.0, 0.5, 5.0), _emi_fit(0.4, 0.0, 0.5, 9.0)]
    assert dedupe(fits, 0.4, 0.3) == fits
    assert dedupe(fits, 0.4, 0.5) == [fits[1]]
    assert dedupe([], 0.4, 0.3) == []


def test_dedupe_is_greedy_from_the_strongest():
    # A chain strong - middle - weak, 0.25 m steps: the middle is within 0.3 m of the
    # strong fit and goes; the weak one is 0.5 m from it, and the dropped middle
    # removes nothing, so it stays.
    strong, middle, weak = (_emi_fit(0.25 * k, 0.0, 0.5, m) for k, m in enumerate((9, 5, 2)))
    assert dedupe([weak, middle, strong], 0.4, 0.3) == [weak, strong]


# ---- the close-fit refit -------------------------------------------------------------

NOISE = 0.02  # mV, against peaks of about 50 mV
TRUE_PAIR = [  # 0.66 m apart, the stronger shallower: one anomaly, two targets
    _emi(ORIGIN[0] - 0.3, ORIGIN[1], 0.5, 6.0),
    _emi(ORIGIN[0] + 0.35, ORIGIN[1] + 0.1, 0.55, 3.0),
]


def _pair_survey():
    """Cart passes 0.25 m apart over the close pair, 5 cm along track, with noise."""
    e, n = np.meshgrid(np.arange(-2, 2.001, 0.05), np.arange(-2, 2.001, 0.25))
    e, n = e.ravel() + ORIGIN[0], n.ravel() + ORIGIN[1]
    rng = np.random.default_rng(1)
    data = sum(emi_response(e, n, HEIGHT, **t) for t in TRUE_PAIR)
    return e, n, data + rng.normal(0, NOISE, e.size)


def _rms(fits, e, n, data):
    model = sum(f.predict(e, n, np.full(e.size, HEIGHT)) for f in fits)
    return float(np.sqrt(np.mean((data - model) ** 2)))


def _refit(fits, e, n, data, settings=DEFAULTS):
    return refit_close(
        "emi",
        e,
        n,
        HEIGHT,
        data,
        np.zeros(e.size),
        fits,
        radius=settings.window_radius("emi"),
        sd=np.full(e.size, NOISE),
        fit_kwargs={"bounds": {"depth": settings.depth_bounds}},
        settings=settings,
    )


def _first_pass():
    """How a group's fit leaves such a pair: the strong dipole between the two, the weak off."""
    return [
        _emi_fit(ORIGIN[0], ORIGIN[1] + 0.05, 0.5, 9.0),
        _emi_fit(ORIGIN[0], ORIGIN[1] + 0.6, 0.6, 1.0),
    ]


def test_refit_recovers_both_of_a_close_pair_the_first_pass_got_wrong():
    e, n, data = _pair_survey()
    before = _first_pass()
    after = _refit(before, e, n, data)
    assert len(after) == 2
    # the first pass misfits by far more than the noise; the refit is down to it
    assert _rms(before, e, n, data) > 100 * NOISE
    assert _rms(after, e, n, data) < 1.1 * NOISE
    # each true target has its own fit within 3 cm horizontally and in depth
    # (the noise is 0.04 % of the peak, so a few mm is what the data allow)
    for target in TRUE_PAIR:
        where = np.array([target["target_easting"], target["target_northing"]])
        gaps = [np.hypot(*(_position(f) - where)) for f in after]
        best = after[int(np.argmin(gaps))]
        assert min(gaps) < 0.03
        assert abs(best.parameters["depth"] - target["depth"]) < 0.03


def test_refit_leaves_fits_farther_apart_than_the_close_distance_alone():
    e, n, data = _pair_survey()
    before = _first_pass()
    # the first-pass fits are 0.55 m apart: under a 0.5 m close distance they are not a pair
    after = _refit(before, e, n, data, AnomalySettings(close_distance=0.5))
    assert all(a is b for a, b in zip(after, before, strict=True))
    # one fit alone, nothing to refit
    assert _refit(before[:1], e, n, data)[0] is before[0]


def test_refit_leaves_chains_longer_than_close_max_and_thin_windows_alone():
    e, n, data = _pair_survey()
    before = [*_first_pass(), _emi_fit(ORIGIN[0] + 0.5, ORIGIN[1] + 0.6, 0.6, 1.0)]
    after = _refit(before, e, n, data, AnomalySettings(close_max=2))
    assert all(a is b for a, b in zip(after, before, strict=True))
    # too few data in the window to fix two dipoles
    thin = AnomalySettings(min_window_points=e.size + 1)
    assert all(a is b for a, b in zip(_refit(before[:2], e, n, data, thin), before, strict=False))


# ---- settings ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"sweeps": 0}, r"AnomalySettings\.sweeps must be a whole number >= 1, got 0"),
        ({"max_extra": 1.5}, r"AnomalySettings\.max_extra must be a whole number"),
        ({"close_max": 1}, r"close_max must be a whole number >= 2.*Fix: give"),
        ({"residual_rounds": True}, r"residual_rounds must be a whole number"),
        ({"fit_radius": -1.0}, r"AnomalySettings\.fit_radius must be finite and > 0"),
        ({"fit_radius": float("nan")}, r"fit_radius must be finite and > 0.0, got nan"),
        ({"spacing": float("inf")}, r"spacing must be finite.*Fix: give the grid cell"),
        ({"n_sigma": "six"}, r"AnomalySettings\.n_sigma must be a number, got 'six'"),
        ({"dedupe_distance": -0.1}, r"dedupe_distance must be finite and >= 0"),
        ({"min_coherence": 1.5}, r"min_coherence is a share of variance, at most 1"),
        ({"depth_bounds": (3.0, 0.05)}, r"0 < shallowest < deepest, got \(3, 0\.05\)"),
        ({"depth_bounds": (0.0, 3.0)}, r"0 < shallowest < deepest"),
        ({"depth_bounds": 3.0}, r"depth_bounds must be two depths \(m\), got 3\.0"),
        ({"weight_emi": "yes"}, r"AnomalySettings\.weight_emi must be True or False"),
    ],
)
def test_settings_refuse_values_out_of_range(changes, match):
    with pytest.raises(ValueRangeError, match=match):
        AnomalySettings(**changes)


def test_settings_are_frozen_and_kind_checked():
    settings = AnomalySettings(depth_bounds=[0.1, 2])
    assert settings.depth_bounds == (0.1, 2.0)  # a list becomes a tuple of floats
    assert AnomalySettings(**settings.as_dict()) == settings
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.fit_radius = 2.0
    with pytest.raises(ValueRangeError, match="unknown channel kind 'gps'"):
        settings.window_radius("gps")
    with pytest.raises(SurveyError, match="settings must be an AnomalySettings, got dict"):
        pick_anomalies("emi", "EM61", None, 0.1, settings={"fit_radius": 1.0})


def test_process_survey_refuses_bad_fit_settings_before_any_work():
    survey = read_survey("example_surveys/realistic_survey.csv", crs="EPSG:32616")
    seen = []
    with pytest.raises(ValueRangeError, match=r"fit_radius must be finite and > 0"):
        process_survey(
            survey,
            emi_channel="EM61",
            fit_radius=0.0,
            progress=lambda f, m: seen.append(m),
        )
    assert seen == []  # not even the correction started
