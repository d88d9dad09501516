"""The sparse HMM algorithms (processing.motion._hmm) against independent references.

* hmmlearn's Viterbi and forward-backward (C++ ``_hmmc``), fed our log-emissions through a
  ``BaseHMM`` subclass whose ``_compute_log_likelihood`` looks them up by observation index,
  so both libraries decode exactly the same model;
* brute-force enumeration of every state sequence for tiny models.
"""

import itertools
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hmmlearn.base import BaseHMM

from processing.errors import SurveyError, ValueRangeError
from processing.motion import _motion as motion
from processing.motion import forward_backward, viterbi


# --------------------------------------------------------------------------- references
class TableHMM(BaseHMM):
    """hmmlearn model whose emission log-likelihoods are a given table, row X[t, 0] at time t."""

    def __init__(self, table):
        super().__init__(n_components=table.shape[1], implementation="log")
        self.table = table

    def _compute_log_likelihood(self, X):
        return self.table[X[:, 0].astype(int)]


def random_hmm(seed, n_states, n_obs, impossible):
    """A normalised random HMM; ``impossible`` is the fraction of transitions set to zero."""
    rng = np.random.default_rng(seed)
    start = rng.dirichlet(np.ones(n_states))
    trans = rng.dirichlet(np.ones(n_states), size=n_states)
    if impossible:
        trans[rng.random((n_states, n_states)) < impossible] = 0.0
        trans[np.arange(n_states), rng.permutation(n_states)] += 0.5  # every row keeps an exit
        start[rng.random(n_states) < impossible] = 0.0
        start[rng.integers(n_states)] += 0.5
        trans /= trans.sum(axis=1, keepdims=True)
        start /= start.sum()
    log_emission = rng.normal(scale=2.0, size=(n_obs, n_states))
    with np.errstate(divide="ignore"):
        return start, trans, np.log(start), np.log(trans), log_emission


def reference(start, trans, log_emission):
    model = TableHMM(log_emission)
    model.startprob_ = start
    model.transmat_ = trans
    return model, np.arange(len(log_emission))[:, None]


def path_log_prob(path, log_start, log_trans, log_emission):
    t = np.arange(len(path))
    return log_start[path[0]] + log_trans[path[:-1], path[1:]].sum() + log_emission[t, path].sum()


def brute_force(log_start, log_trans, log_emission):
    """Every state sequence: the best one, its log-prob, the log-likelihood and marginals."""
    n_obs, n_states = log_emission.shape
    seqs = np.array(list(itertools.product(range(n_states), repeat=n_obs)))
    scores = np.array([path_log_prob(s, log_start, log_trans, log_emission) for s in seqs])
    total = np.logaddexp.reduce(scores)
    weights = np.exp(scores - total)
    marginal = np.zeros((n_obs, n_states))
    for t in range(n_obs):
        np.add.at(marginal[t], seqs[:, t], weights)
    return seqs[np.argmax(scores)], scores.max(), total, marginal


CASES = [
    (seed, n_states, n_obs, impossible)
    for seed, (n_states, n_obs) in enumerate([(2, 50), (5, 500), (12, 300), (25, 200), (40, 500)])
    for impossible in (0.0, 0.9)
]


# --------------------------------------------------------------------------- algorithms
@pytest.mark.parametrize(("seed", "n_states", "n_obs", "impossible"), CASES)
def test_viterbi_matches_hmmlearn(seed, n_states, n_obs, impossible):
    start, trans, log_start, log_trans, log_em = random_hmm(seed, n_states, n_obs, impossible)
    path, log_prob = viterbi(log_start, log_trans, log_em)
    model, x = reference(start, trans, log_em)
    ref_log_prob, ref_path = model.decode(x, algorithm="viterbi")
    # Continuous random emissions leave no ties, so the paths must agree exactly; the
    # log-probs differ only by summation order (1e-8 relative is ~1e5 ulps of slack).
    assert log_prob == pytest.approx(ref_log_prob, rel=1e-8)
    np.testing.assert_array_equal(path, ref_path)
    assert path_log_prob(path, log_start, log_trans, log_em) == pytest.approx(log_prob, rel=1e-12)


@pytest.mark.parametrize(("seed", "n_states", "n_obs", "impossible"), CASES)
def test_forward_backward_matches_hmmlearn(seed, n_states, n_obs, impossible):
    start, trans, log_start, log_trans, log_em = random_hmm(seed, n_states, n_obs, impossible)
    log_likelihood, posterior = forward_backward(log_start, log_trans, log_em)
    model, x = reference(start, trans, log_em)
    ref_ll, ref_post = model.score_samples(x)
    assert log_likelihood == pytest.approx(ref_ll, rel=1e-8)
    np.testing.assert_allclose(posterior.sum(axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(posterior, ref_post, atol=1e-8)


@pytest.mark.parametrize("seed", range(4))
def test_tiny_models_against_brute_force(seed):
    _, _, log_start, log_trans, log_em = random_hmm(seed, 3, 6, 0.3 * seed)
    best, best_score, total, marginal = brute_force(log_start, log_trans, log_em)
    path, log_prob = viterbi(log_start, log_trans, log_em)
    np.testing.assert_array_equal(path, best)
    assert log_prob == pytest.approx(best_score, rel=1e-12)
    log_likelihood, posterior = forward_backward(log_start, log_trans, log_em)
    assert log_likelihood == pytest.approx(total, rel=1e-12)
    np.testing.assert_allclose(posterior, marginal, atol=1e-12)


def test_viterbi_sparse_long_chain_and_ties():
    # A left-to-right chain of 130 states: in-degree 2, and the only path that fits walks it.
    n = 130
    log_trans = np.full((n, n), -np.inf)
    log_trans[np.arange(n), np.arange(n)] = np.log(0.5)
    log_trans[np.arange(n - 1), np.arange(1, n)] = np.log(0.5)
    log_trans[n - 1, n - 1] = 0.0
    log_em = np.full((n, n), -50.0)
    log_em[np.arange(n), np.arange(n)] = 0.0
    log_start = np.full(n, -np.inf)
    log_start[0] = 0.0
    path, log_prob = viterbi(log_start, log_trans, log_em)
    np.testing.assert_array_equal(path, np.arange(n))
    assert log_prob == pytest.approx((n - 1) * np.log(0.5))
    # Ties: everything equal, so the lowest index wins everywhere.
    path, _ = viterbi(np.zeros(4), np.zeros((4, 4)), np.zeros((7, 4)))
    np.testing.assert_array_equal(path, 0)
    # Impossible observations: -inf, not an exception.
    _, log_prob = viterbi(np.zeros(2), np.zeros((2, 2)), np.full((3, 2), -np.inf))
    assert log_prob == -np.inf


@pytest.mark.parametrize(
    ("args", "error", "match"),
    [
        ((np.zeros(3), np.zeros((3, 2)), np.zeros((5, 3))), SurveyError, r"shape \(3, 3\)"),
        ((np.zeros(3), np.zeros((3, 3)), np.zeros((5, 2))), SurveyError, r"log_emission"),
        ((np.zeros(3), np.zeros((3, 3)), np.zeros((0, 3))), SurveyError, r"T >= 1"),
        ((np.zeros((3, 1)), np.zeros((3, 3)), np.zeros((5, 3))), SurveyError, r"1-D"),
        ((np.zeros(2), [[0, np.nan], [0, 0]], np.zeros((5, 2))), ValueRangeError, r"NaN.*-inf"),
        ((np.zeros(2), np.zeros((2, 2)), [[np.inf, 0]]), ValueRangeError, r"\+inf"),
        ((["a", "b"], np.zeros((2, 2)), np.zeros((1, 2))), SurveyError, r"array of numbers"),
    ],
)
def test_bad_model_input(args, error, match):
    for func in (viterbi, forward_backward):
        with pytest.raises(error, match=match) as info:
            func(*args)
        assert info.value.fix  # every error says what to do


NO_JIT_SCRIPT = """
import json, numpy as np
from processing.motion import forward_backward, viterbi
rng = np.random.default_rng(3)
ls, lt, le = rng.normal(size=4), rng.normal(size=(4, 4)), rng.normal(size=(9, 4))
lt[0, 1] = -np.inf
path, lp = viterbi(ls, lt, le)
ll, post = forward_backward(ls, lt, le)
print(json.dumps({"path": path.tolist(), "lp": lp, "ll": ll, "post": post.tolist()}))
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
    assert plain["path"] == jitted["path"]
    for key in ("lp", "ll"):
        assert plain[key] == pytest.approx(jitted[key], rel=1e-12)
    np.testing.assert_allclose(plain["post"], jitted["post"], atol=1e-12)


def test_algorithms_stay_reachable_from_motion():
    """viterbi and forward_backward moved to processing.motion._hmm; the old path still works."""
    assert motion.viterbi is viterbi
    assert motion.forward_backward is forward_backward


def test_public_driver_decodes_many_chains_as_each_alone():
    """decode_chains on several chains at once equals viterbi/forward_backward on each."""
    from processing.motion import TransitionGraph, decode_chains, table_emissions

    _, _, log_start, log_trans, log_em = random_hmm(4, 5, 40, 0.3)
    starts, stops = np.array([0, 7, 25]), np.array([7, 25, 40])
    group = np.array([0, 1, 0, 1, 2])
    path, chain_logp, chain_ll, post = decode_chains(
        TransitionGraph(log_trans), log_start, table_emissions(log_em), starts, stops, 40,
        group, 3, posterior=True,
    )  # fmt: skip
    for c, (a, b) in enumerate(zip(starts, stops, strict=True)):
        ref_path, ref_lp = viterbi(log_start, log_trans, log_em[a:b])
        ref_ll, ref_post = forward_backward(log_start, log_trans, log_em[a:b])
        np.testing.assert_array_equal(path[a:b], ref_path)
        assert chain_logp[c] == pytest.approx(ref_lp, rel=1e-12)
        assert chain_ll[c] == pytest.approx(ref_ll, rel=1e-12)
        grouped = np.stack([ref_post[:, group == g].sum(axis=1) for g in range(3)], axis=1)
        np.testing.assert_allclose(post[a:b], grouped, atol=1e-12)
