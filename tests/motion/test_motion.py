"""The cart-motion HMM (processing.motion._motion) against independent references.

* hmmlearn's Viterbi and forward-backward on the cart model's own states, transitions
  and Gaussian emissions, so the fused on-the-fly emissions decode exactly the same model;
* the simulator's truth labels, rotation and scale invariance, and the real EM31 track.

The generic algorithms are tested in ``test_hmm.py``.
"""

import itertools
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from _helpers import ARTIFACTS, REAL

from processing.errors import SurveyError, TooFewFixesError, ValueRangeError
from processing.motion import MOTION_KINDS, NO_FIX, CartMotionHMM
from processing.simulation import realistic_survey

EM31 = REAL / "geonics_em31_sea_ice" / "041118A.R31"

NO_JIT_SCRIPT = """
import json, numpy as np
from processing.motion import CartMotionHMM
east = np.r_[0.05 * np.arange(30), np.full(6, 1.45), 1.45 + 0.05 * np.arange(1, 20)]
hmm = CartMotionHMM().fit(east, 0.001 * np.sin(np.arange(east.size)))
print(json.dumps({"states": hmm.states_.tolist(), "hmm_ll": hmm.log_likelihood_,
                  "lp": hmm.viterbi_log_prob_, "post": hmm.posterior_.to_numpy().tolist()}))
"""


def run_script(script, disable_jit):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    if disable_jit:
        env["NUMBA_DISABLE_JIT"] = "1"
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def test_kernels_run_without_jit():
    plain = run_script(NO_JIT_SCRIPT, disable_jit=True)
    jitted = run_script(NO_JIT_SCRIPT, disable_jit=False)
    assert plain["states"] == jitted["states"]
    assert "stopped" in plain["states"]
    for key in ("lp", "hmm_ll"):
        assert plain[key] == pytest.approx(jitted[key], rel=1e-12)
    np.testing.assert_allclose(plain["post"], jitted["post"], atol=1e-12)


# --------------------------------------------------------------------------- cart model
def fit_sim(sigma2, seed, **params):
    sim = realistic_survey(sigma2=sigma2, seed=seed)
    hmm = CartMotionHMM(**params).fit(sim.data["easting"], sim.data["northing"])
    return hmm, sim.truth["true_state"].to_numpy()


# With seven detour sub-states about 99 % of the labels agree with the simulator's at
# sigma2 1e-6 to 1e-4 (88 % at 1e-3); with the report's five, as few as 86 % at 1e-6.
# The thresholds leave about two points of margin.
@pytest.mark.parametrize(("sigma2", "threshold"), [(1e-6, 0.965), (1e-4, 0.96)])
@pytest.mark.parametrize("seed", [0, 3])
def test_realistic_survey_labels(sigma2, threshold, seed):
    # Seven detour sub-states: the simulated cart's tilt over the bumps moves the antenna
    # sideways by a few cm, which the report's five sub-states (7 cm reach) take for
    # detours at low noise (report section 4.4); three away sub-states reach 10.6 cm.
    hmm, truth = fit_sim(sigma2, seed, detour_states=7)
    assert set(hmm.states_) <= set(MOTION_KINDS)
    assert np.mean(hmm.states_ == truth) >= threshold
    for kind in ("forward", "turn", "detour-left", "detour-right"):
        assert np.mean(hmm.states_[truth == kind] == kind) >= 0.75, kind


def test_longer_detours_resist_tilt():
    # The report's hypothesis (section 4.4): detours forced farther from the line stop the
    # tilt perturbations being taken for detours. Measured false detours, sigma2 = 1e-6,
    # seed 0: 54 fixes with 5 sub-states, 0 with 7.
    false = {}
    for n in (5, 7):
        hmm, truth = fit_sim(1e-6, 0, detour_states=n)
        false[n] = np.sum((truth == "forward") & np.char.startswith(hmm.states_, "detour"))
    assert false[7] < 10 < false[5]


def test_rotation_and_scale_invariance():
    sim = realistic_survey(sigma2=1e-4, seed=1)
    east, north = sim.data["easting"].to_numpy(), sim.data["northing"].to_numpy()
    base = CartMotionHMM(detour_states=7).fit(east, north)
    turn = np.radians(60.0)  # anticlockwise: passes along 90 degrees turn to 30 degrees
    c, s = np.cos(turn), np.sin(turn)
    rotated = CartMotionHMM(detour_states=7).fit(c * east - s * north + 7.0, s * east + c * north)
    assert base.azimuth_ == pytest.approx(90.0, abs=1.0)
    assert rotated.azimuth_ == pytest.approx(30.0, abs=1.0)
    np.testing.assert_array_equal(rotated.states_, base.states_)
    # Three times larger (15 cm steps, 1.5 m passes): the step comes from the data.
    scaled = CartMotionHMM(detour_states=7, pass_spacing=1.5).fit(3 * east, 3 * north)
    assert scaled.step_from_data_ and scaled.step_ == pytest.approx(0.15, rel=0.05)
    assert np.mean(scaled.states_ == base.states_) >= 0.97


def test_estimator_conventions():
    hmm = CartMotionHMM()
    with pytest.raises(AttributeError, match="call fit"):
        _ = hmm.states_
    assert hmm.get_params()["detour_states"] == 5
    sim = realistic_survey(sigma2=1e-5, seed=2)
    east, north = sim.data["easting"].to_numpy(), sim.data["northing"].to_numpy()
    assert hmm.fit(east, north) is hmm
    n = east.size
    assert hmm.states_.shape == hmm.direction_.shape == hmm.state_index_.shape == (n,)
    assert hmm.n_states_ == 2 * (1 + 2 * 5 + 2 * 16 + 1) == len(hmm.expected_steps_)
    assert hmm.turn_states_ == 16 and hmm.step_ == 0.05 and not hmm.step_from_data_
    assert hmm.sigma_ == pytest.approx(np.sqrt(1e-5), rel=0.35)
    np.testing.assert_allclose(hmm.posterior_.sum(axis=1), 1.0, atol=1e-9)
    assert list(hmm.posterior_.columns) == list(MOTION_KINDS)
    # posterior and Viterbi agree on the kind of nearly every fix
    assert np.mean(hmm.posterior_.idxmax(axis=1).to_numpy() == hmm.states_) > 0.95
    seg = hmm.segments_
    assert seg["start"].iloc[0] == 0 and seg["stop"].iloc[-1] == n
    np.testing.assert_array_equal(seg["start"].iloc[1:], seg["stop"].iloc[:-1])
    for row in seg.itertuples():
        assert set(hmm.states_[row.start : row.stop]) == {row.kind}
        assert set(hmm.direction_[row.start : row.stop]) == {row.direction}
    # forward steps of the model point along +-azimuth, one step long
    fwd = hmm.expected_steps_[hmm.state_kinds_ == "forward"]
    np.testing.assert_allclose(np.hypot(*fwd.T), 0.05)
    az = np.degrees(np.arctan2(fwd[:, 0], fwd[:, 1])) % 360
    np.testing.assert_allclose(np.sort(az), np.sort([hmm.azimuth_, hmm.azimuth_ + 180]))


def test_lengths_and_gaps_split_chains():
    sim = realistic_survey(sigma2=1e-5, seed=4)
    east, north = sim.data["easting"].to_numpy(), sim.data["northing"].to_numpy()
    fixed = {"sigma": 0.004, "azimuth": 90.0}  # so that every piece sees the same model
    cuts = [0, 150, 151, 400, east.size]
    whole = CartMotionHMM(**fixed).fit(east, north, lengths=np.diff(cuts))
    pieces = [(a, b) for a, b in itertools.pairwise(cuts) if b - a > 1]  # 150:151 is one fix
    parts = [CartMotionHMM(**fixed).fit(east[a:b], north[a:b]) for a, b in pieces]
    keep = np.r_[0:150, 151 : east.size]
    np.testing.assert_array_equal(whole.states_[keep], np.concatenate([p.states_ for p in parts]))
    np.testing.assert_array_equal(
        whole.direction_[keep], np.concatenate([p.direction_ for p in parts])
    )
    assert whole.log_likelihood_ == pytest.approx(sum(p.log_likelihood_ for p in parts))
    assert (whole.states_[150], whole.direction_[150], whole.state_index_[150]) == (
        "forward",
        0,
        -1,
    )
    assert np.isnan(whole.posterior_.iloc[150]).all()  # a chain of one fix has no step
    # NaN rows: labelled no-fix, direction 0, and the chains on either side are independent.
    gap_e, gap_n = east.copy(), north.copy()
    gap_e[[150, 151]] = np.nan
    gap_n[[151]] = np.nan
    gapped = CartMotionHMM(**fixed).fit(gap_e, gap_n)
    ref = CartMotionHMM(**fixed).fit(east, north, lengths=[150, 2, east.size - 152])
    assert list(gapped.states_[150:152]) == [NO_FIX, NO_FIX]
    np.testing.assert_array_equal(gapped.direction_[150:152], 0)
    np.testing.assert_array_equal(gapped.states_[:150], ref.states_[:150])
    np.testing.assert_array_equal(gapped.states_[152:], ref.states_[152:])
    assert gapped.posterior_.iloc[150:152].isna().all().all()
    assert NO_FIX in set(gapped.segments_["kind"])


def test_bad_estimator_input():
    good = np.arange(10) * 0.05
    with pytest.raises(ValueRangeError, match="row 3.*NaN"):
        CartMotionHMM().fit(np.r_[good[:3], np.inf, good[4:]], good)
    with pytest.raises(SurveyError, match="equal length"):
        CartMotionHMM().fit(good, good[:5])
    with pytest.raises(SurveyError, match="add up"):
        CartMotionHMM().fit(good, good, lengths=[4, 4])
    with pytest.raises(TooFewFixesError):
        CartMotionHMM().fit([1.0, np.nan, 2.0], [1.0, np.nan, 2.0])
    with pytest.raises(SurveyError, match="odd"):
        CartMotionHMM(detour_states=4).fit(good, good)
    with pytest.raises(SurveyError, match="between 0 and 1"):
        CartMotionHMM(p_stay=1.0).fit(good, good)
    with pytest.raises(SurveyError, match="detour_states above"):
        CartMotionHMM(detour_offset=1.0).fit(good, good)


def test_real_em31_track():
    from processing.io import _readers as readers

    survey = readers.read_survey(EM31)
    east = survey.fixes["easting"].to_numpy()
    north = survey.fixes["northing"].to_numpy()
    # Towed at ~1.2 m per 1 Hz fix: the step comes from the data; turns are wide.
    hmm = CartMotionHMM(step=None, pass_spacing=20.0).fit(east, north)
    assert hmm.step_from_data_ and 0.8 < hmm.step_ < 1.6
    moved = np.hypot(np.diff(east), np.diff(north))
    still = np.r_[moved < 0.05, False]
    assert 0.15 < still.mean() < 0.5  # the sled stood still for a quarter of the record
    assert np.mean(hmm.states_[still] == "stopped") > 0.95
    assert np.mean(hmm.states_[np.r_[moved > 0.5, False]] == "stopped") < 0.01
    assert (hmm.segments_["kind"] == "turn").sum() >= 1
    assert np.isin(hmm.states_, ("forward", "stopped")).mean() > 0.7
    _plot_segments(east, north, hmm, ARTIFACTS / "em31_segments.png")


def _plot_segments(east, north, hmm, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 9))
    ax.plot(east - east[0], north - north[0], color="0.8", lw=0.5, zorder=0)
    for kind in MOTION_KINDS:
        here = hmm.states_ == kind
        ax.scatter(east[here] - east[0], north[here] - north[0], s=4, label=kind)
    ax.set(aspect="equal", xlabel="easting - start (m)", ylabel="northing - start (m)")
    ax.set_title("EM31 sea-ice track: decoded cart motion")
    ax.legend(markerscale=3)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    assert path.stat().st_size > 10_000


def cart_model_reference(hmm, east, north):
    """hmmlearn on the fitted cart model: its start, transitions and Gaussian emission table."""
    from hmmlearn.base import BaseHMM

    class TableHMM(BaseHMM):
        def __init__(self, table):
            super().__init__(n_components=table.shape[1], implementation="log")
            self.table = table

        def _compute_log_likelihood(self, X):
            return self.table[X[:, 0].astype(int)]

    g = hmm._graph
    log_trans = np.full((hmm.n_states_, hmm.n_states_), -np.inf)
    log_trans[g.src, np.repeat(np.arange(hmm.n_states_), np.diff(g.ptr))] = g.logp
    steps = np.column_stack([np.diff(east), np.diff(north)])
    mean, inv2var, lognorm = hmm._gauss
    d2 = ((steps[:, None, :] - mean[None]) ** 2).sum(axis=2)
    model = TableHMM(lognorm[None, :] - d2 * inv2var[None, :])
    model.startprob_ = np.exp(hmm._log_start)
    model.transmat_ = np.exp(log_trans)
    return model, np.arange(len(steps))[:, None]


@pytest.mark.parametrize("sigma2", [1e-6, 1e-4])
def test_cart_model_matches_hmmlearn(sigma2):
    sim = realistic_survey(sigma2=sigma2, seed=1)
    east, north = sim.data["easting"].to_numpy(), sim.data["northing"].to_numpy()
    hmm = CartMotionHMM().fit(east, north)
    model, x = cart_model_reference(hmm, east, north)
    ref_lp, _ = model.decode(x, algorithm="viterbi")
    ref_ll, ref_post = model.score_samples(x)
    # Same model, different summation orders: 1e-8 relative is ~1e5 ulps of slack.
    assert hmm.viterbi_log_prob_ == pytest.approx(ref_lp, rel=1e-8)
    assert hmm.log_likelihood_ == pytest.approx(ref_ll, rel=1e-8)
    kinds = np.zeros((len(x), len(MOTION_KINDS)))
    for k, kind in enumerate(MOTION_KINDS):
        kinds[:, k] = ref_post[:, hmm.state_kinds_ == kind].sum(axis=1)
    np.testing.assert_allclose(hmm.posterior_.to_numpy()[:-1], kinds, atol=1e-8)


def test_tilt_aware_decoding_stops_mistaking_tilt_for_detours():
    """Report section 5: tilt bumps look like small detours; attitude resolves it."""
    from processing.positioning import attitude_from_euler, lever_arm_correction, mast_offset
    from processing.simulation import realistic_survey

    sim = realistic_survey(sigma2=1e-6, seed=3, antenna_height=1.2, attitude=True, azimuth=25.0)
    data, truth = sim.data, sim.truth
    forward = truth["true_state"].to_numpy() == "forward"
    detour = np.char.startswith(truth["true_state"].to_numpy().astype(str), "detour")
    plain = CartMotionHMM().fit(data["easting"], data["northing"])
    imu = attitude_from_euler(data["roll"], data["pitch"], data["heading"])
    # the ground-point track (positioning's lever arm), as correct(method="imu") decodes it
    ground_e, ground_n, _ = lever_arm_correction(
        data["easting"].to_numpy(), data["northing"].to_numpy(), np.zeros(len(data)), imu,
        mast_offset(1.2),
    )  # fmt: skip
    aware = CartMotionHMM().fit(ground_e, ground_n)

    def false_detours(model):
        return int(np.char.startswith(model.states_[forward].astype(str), "detour").sum())

    # the report's failure, reproduced, then removed
    assert false_detours(plain) >= 20
    assert false_detours(aware) <= false_detours(plain) // 4
    # real detours are still found
    found = np.char.startswith(aware.states_[detour].astype(str), "detour").mean()
    assert found > 0.8


def test_clone_and_set_params_follow_scikit_learn():
    """``sklearn.base.clone`` (grid searches, pipelines) needs ``get_params`` and ``set_params``."""
    from sklearn.base import clone
    from sklearn.utils.estimator_checks import check_get_params_invariance, check_set_params

    sim = realistic_survey(sigma2=1e-5, seed=2)
    east, north = sim.data["easting"].to_numpy(), sim.data["northing"].to_numpy()
    fitted = CartMotionHMM(detour_states=7, p_stay=0.97, posterior=False).fit(east, north)
    copy = clone(fitted)
    assert copy is not fitted and copy.get_params() == fitted.get_params()
    with pytest.raises(AttributeError, match="call fit"):
        _ = copy.states_
    np.testing.assert_array_equal(copy.fit(east, north).states_, fitted.states_)

    hmm = CartMotionHMM()
    assert hmm.set_params(step=0.1, turn_states=12) is hmm
    assert hmm.get_params() == CartMotionHMM(step=0.1, turn_states=12).get_params()
    assert clone(hmm).get_params()["turn_states"] == 12
    check_get_params_invariance("CartMotionHMM", hmm)
    check_set_params("CartMotionHMM", hmm)

    # an unknown name is refused, naming it and the valid ones, and nothing is set
    with pytest.raises(ValueError, match=r"no parameter 'stepp'.*use one of step, pass_spacing"):
        hmm.set_params(p_stay=0.5, stepp=0.2)
    assert hmm.p_stay == 0.98
    # values are checked when fitting, as in scikit-learn
    with pytest.raises(SurveyError, match="p_stay must be a probability"):
        hmm.set_params(p_stay=1.5).fit(east, north)
