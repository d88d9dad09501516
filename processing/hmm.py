"""Sparse hidden Markov model machinery: Viterbi and forward-backward on predecessor lists.

Generic algorithms for models with few finite transitions per state, used by the
cart-motion model of :mod:`processing.motion` and usable on their own
(:func:`viterbi`, :func:`forward_backward`).

Both algorithms work on predecessor lists (for each state j, the states i with a
finite ``log_transition[i, j]``, held as a CSR graph by :class:`_Graph`), so one
time step costs O(nnz) rather than O(S²): the cart model has about 2.2
transitions per state. Viterbi back-pointers are stored as the position of the
winner in j's predecessor list, in the smallest integer type that holds the
largest in-degree (one byte per state and fix for the cart model). The numba
kernels are pure; the public functions check their input and raise
:class:`~processing.errors.SurveyError` subclasses.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .errors import SurveyError, ValueRangeError

__all__ = ["forward_backward", "viterbi"]

#: Fixes per block between the forward-pass checkpoints that bound posterior memory.
_BLOCK = 512

# --------------------------------------------------------------------------- kernels
# The kernels take either a log-emission table (T, S), or, when that table has
# no rows, the observed steps and the parameters of isotropic Gaussians, so the
# cart model never holds a T x S float table (8 bytes a cell) in memory.


@njit(cache=False)
def _emission_row(t, log_emission, observed, mean, inv2var, lognorm, row):
    """Log-emissions of step t: a row of the table, or Gaussians about each state's mean step."""
    if log_emission.shape[0] > 0:
        return log_emission[t]
    de = observed[t, 0]
    dn = observed[t, 1]
    for j in range(row.size):
        re = de - mean[j, 0]
        rn = dn - mean[j, 1]
        row[j] = lognorm[j] - (re * re + rn * rn) * inv2var[j]
    return row


@njit(cache=False)
def _logsumexp_step(prev, ptr, src, logp, row, out):
    """out[j] = logsumexp over j's predecessors k of (prev[src[k]] + logp[k]), plus row[j]."""
    for j in range(out.size):
        best = -np.inf
        kbest = -1
        for k in range(ptr[j], ptr[j + 1]):
            v = prev[src[k]] + logp[k]
            if v > best:
                best = v
                kbest = k
        if kbest < 0:
            out[j] = -np.inf
            continue
        acc = 0.0
        for k in range(ptr[j], ptr[j + 1]):
            if k != kbest:
                acc += math.exp(prev[src[k]] + logp[k] - best)
        # The winner contributes exp(0) = 1; log1p keeps the rest's precision when it is tiny.
        out[j] = best + row[j] + (math.log1p(acc) if acc > 0.0 else 0.0)


@njit(cache=False)
def _viterbi_kernel(
    log_start, ptr, src, logp, log_emission, observed, mean, inv2var, lognorm, starts, stops, back
):
    """Max-product recursion and backtrace for every chain of steps [starts[c], stops[c]).

    Ties go to the lowest state index: predecessors are listed in increasing
    state order, and only a strictly better score replaces the winner.
    """
    n_states = log_start.size
    delta = np.empty(n_states)
    new = np.empty(n_states)
    buf = np.empty(n_states)
    path = np.zeros(back.shape[0], dtype=np.int64)
    chain_logp = np.empty(starts.size)
    for c in range(starts.size):
        a = starts[c]
        b = stops[c]
        for t in range(a, b):
            row = _emission_row(t, log_emission, observed, mean, inv2var, lognorm, buf)
            if t == a:
                for j in range(n_states):
                    delta[j] = log_start[j] + row[j]
                continue
            back_t = back[t]
            k0 = ptr[0]
            for j in range(n_states):
                k1 = ptr[j + 1]
                if k1 == k0:  # no predecessor: unreachable
                    new[j] = -np.inf
                    back_t[j] = 0
                    continue
                best = delta[src[k0]] + logp[k0]
                arg = 0
                for k in range(k0 + 1, k1):
                    v = delta[src[k]] + logp[k]
                    if v > best:
                        best = v
                        arg = k - k0
                new[j] = best + row[j]
                back_t[j] = arg
                k0 = k1
            delta, new = new, delta
        state = 0
        best = delta[0]
        for j in range(1, n_states):
            if delta[j] > best:
                best = delta[j]
                state = j
        chain_logp[c] = best
        path[b - 1] = state
        for t in range(b - 1, a, -1):
            if ptr[state + 1] > ptr[state]:  # an impossible chain may end in an unreachable state
                state = src[ptr[state] + back[t, state]]
            path[t - 1] = state
    return path, chain_logp


@njit(cache=False)
def _forward_kernel(
    log_start, ptr, src, logp, log_emission, observed, mean, inv2var, lognorm, starts, stops, ckpt
):
    """Log forward pass; stores alpha at every step t with t % _BLOCK == 0 in ``ckpt``.

    Returns the log-likelihood of each chain.
    """
    n_states = log_start.size
    alpha = np.empty(n_states)
    new = np.empty(n_states)
    buf = np.empty(n_states)
    chain_ll = np.empty(starts.size)
    for c in range(starts.size):
        for t in range(starts[c], stops[c]):
            row = _emission_row(t, log_emission, observed, mean, inv2var, lognorm, buf)
            if t == starts[c]:
                for j in range(n_states):
                    alpha[j] = log_start[j] + row[j]
            else:
                _logsumexp_step(alpha, ptr, src, logp, row, new)
                alpha, new = new, alpha
            if t % _BLOCK == 0:
                ckpt[t // _BLOCK, :] = alpha
        m = alpha.max()
        if m == -np.inf:
            chain_ll[c] = -np.inf
            continue
        acc = 0.0
        for j in range(n_states):
            acc += math.exp(alpha[j] - m)
        chain_ll[c] = m + math.log(acc)
    return chain_ll


@njit(cache=False)
def _posterior_kernel(
    log_start,
    ptr,
    src,
    logp,
    sptr,
    dst,
    slogp,
    log_emission,
    observed,
    mean,
    inv2var,
    lognorm,
    starts,
    stops,
    ckpt,
    chain_ll,
    group,
    posterior,
):
    """Backward pass, one block at a time from the end, recomputing alpha from the checkpoints.

    Adds p(state j at step t | its chain) into ``posterior[t, group[j]]``, so
    memory is one block of alpha rather than T x S.
    """
    n_states = log_start.size
    abuf = np.empty((_BLOCK, n_states))
    beta = np.empty(n_states)
    new = np.empty(n_states)
    tmp = np.empty(n_states)
    buf = np.empty(n_states)
    zero = np.zeros(n_states)
    for c in range(starts.size - 1, -1, -1):
        a = starts[c]
        b = stops[c]
        if chain_ll[c] == -np.inf:
            posterior[a:b, :] = np.nan  # an impossible chain has no posterior
            continue
        beta[:] = 0.0
        for blk in range((b - 1) // _BLOCK, a // _BLOCK - 1, -1):
            s0 = max(a, blk * _BLOCK)
            s1 = min(b, (blk + 1) * _BLOCK)
            for t in range(s0, s1):
                if t == a:
                    row = _emission_row(t, log_emission, observed, mean, inv2var, lognorm, buf)
                    for j in range(n_states):
                        abuf[0, j] = log_start[j] + row[j]
                elif t == s0:
                    abuf[0, :] = ckpt[blk]
                else:
                    row = _emission_row(t, log_emission, observed, mean, inv2var, lognorm, buf)
                    _logsumexp_step(abuf[t - s0 - 1], ptr, src, logp, row, abuf[t - s0])
            for t in range(s1 - 1, s0 - 1, -1):
                if t < b - 1:
                    row = _emission_row(t + 1, log_emission, observed, mean, inv2var, lognorm, buf)
                    for j in range(n_states):
                        tmp[j] = row[j] + beta[j]
                    # beta_t(i) = logsumexp_j(log A_ij + e_t+1(j) + beta_t+1(j)): the same
                    # step as the forward one, over the successor lists.
                    _logsumexp_step(tmp, sptr, dst, slogp, zero, new)
                    beta, new = new, beta
                for j in range(n_states):
                    posterior[t, group[j]] += math.exp(abuf[t - s0, j] + beta[j] - chain_ll[c])


# --------------------------------------------------------------------------- wrappers
_NO_TABLE = np.zeros((0, 1))
_NO_STEPS = np.zeros((0, 2))
_NO_PARAMS = np.zeros(0)


class _Graph:
    """Predecessor (CSR by target) and successor (CSR by source) lists of log-transitions."""

    def __init__(self, log_transition):
        finite = np.isfinite(log_transition)
        n_states = log_transition.shape[0]
        # np.nonzero walks row-major, so each list comes out in increasing state order,
        # which the lowest-index tie-breaking relies on.
        j, i = np.nonzero(finite.T)
        self.ptr = np.zeros(n_states + 1, dtype=np.int64)
        np.cumsum(np.bincount(j, minlength=n_states), out=self.ptr[1:])
        self.src = i.astype(np.int64)
        self.logp = np.ascontiguousarray(log_transition[i, j], dtype=float)
        i2, j2 = np.nonzero(finite)
        self.sptr = np.zeros(n_states + 1, dtype=np.int64)
        np.cumsum(np.bincount(i2, minlength=n_states), out=self.sptr[1:])
        self.dst = j2.astype(np.int64)
        self.slogp = np.ascontiguousarray(log_transition[i2, j2], dtype=float)
        in_degree = int(np.diff(self.ptr).max()) if n_states else 0
        self.back_dtype = (
            np.int8 if in_degree < 2**7 else np.int16 if in_degree < 2**15 else np.int32
        )
        self.nnz = self.src.size


def _check_array(name, value, ndim):
    try:
        array = np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SurveyError(
            f"{name} must be an array of numbers ({exc})", fix=f"pass {name} as a float array"
        ) from None
    if array.ndim != ndim:
        raise SurveyError(
            f"{name} must be {ndim}-D, got shape {array.shape}",
            fix="see the shapes in the docstring",
        )
    if np.isnan(array).any():
        raise ValueRangeError(
            f"{name} holds NaN at index {tuple(int(i) for i in np.argwhere(np.isnan(array))[0])}",
            fix="use -inf for impossible events; NaN is not a log-probability",
        )
    if np.isposinf(array).any():
        raise ValueRangeError(
            f"{name} holds +inf at index "
            f"{tuple(int(i) for i in np.argwhere(np.isposinf(array))[0])}",
            fix="log-probabilities must be finite or -inf",
        )
    return array


def _check_hmm(log_start, log_transition, log_emission):
    log_start = _check_array("log_start", log_start, 1)
    log_transition = _check_array("log_transition", log_transition, 2)
    log_emission = _check_array("log_emission", log_emission, 2)
    n_states = log_start.size
    if n_states == 0:
        raise SurveyError("the model has no states", fix="pass at least one state")
    if log_transition.shape != (n_states, n_states):
        raise SurveyError(
            f"log_transition must have shape ({n_states}, {n_states}) to match log_start, "
            f"got {log_transition.shape}",
            fix="pass one row and one column per state",
        )
    if log_emission.shape[1] != n_states or log_emission.shape[0] == 0:
        raise SurveyError(
            f"log_emission must have shape (T >= 1, {n_states}), got {log_emission.shape}",
            fix="pass one row per observation and one column per state",
        )
    return log_start, log_transition, log_emission


def viterbi(log_start, log_transition, log_emission):
    """Most probable state sequence of a hidden Markov model (Viterbi, in log space).

    Parameters
    ----------
    log_start : array_like, shape (S,)
        Log-probability of each state at the first observation; -inf for none.
    log_transition : array_like, shape (S, S)
        ``log_transition[i, j]`` is the log-probability of moving from state i
        to state j; -inf marks an impossible move. Rows need not be normalised.
    log_emission : array_like, shape (T, S)
        Log-likelihood of each observation under each state.

    Returns
    -------
    path : numpy.ndarray of int, shape (T,)
        The maximum a posteriori state sequence.
    log_prob : float
        Joint log-probability of ``path`` and the observations (what
        ``hmmlearn``'s ``decode(algorithm="viterbi")`` returns); -inf if every
        sequence is impossible, and ``path`` is then arbitrary.

    Notes
    -----
    The cost is O(T nnz) for nnz finite transitions, and memory is T x S
    back-pointers of one byte while no state has 128 predecessors or more
    (two bytes below 32768, four otherwise). Among equally probable paths the
    one returned is fixed: the last state is the lowest-numbered best one, and
    each back-pointer goes to the lowest-numbered best predecessor.

    Examples
    --------
    >>> import numpy as np
    >>> log_a = np.array([[np.log(0.9), np.log(0.1)], [-np.inf, 0.0]])  # 1 never returns to 0
    >>> log_e = np.log([[0.8, 0.2], [0.3, 0.7], [0.2, 0.8]])
    >>> path, log_prob = viterbi(np.log([0.5, 0.5]), log_a, log_e)
    >>> path.tolist(), round(float(np.exp(log_prob)), 4)
    ([1, 1, 1], 0.056)
    """
    log_start, log_transition, log_emission = _check_hmm(log_start, log_transition, log_emission)
    graph = _Graph(log_transition)
    n_obs = log_emission.shape[0]
    back = np.zeros((n_obs, log_start.size), dtype=graph.back_dtype)
    path, chain_logp = _viterbi_kernel(
        log_start,
        graph.ptr,
        graph.src,
        graph.logp,
        log_emission,
        _NO_STEPS,
        _NO_STEPS,
        _NO_PARAMS,
        _NO_PARAMS,
        np.zeros(1, dtype=np.int64),
        np.full(1, n_obs, dtype=np.int64),
        back,
    )
    return path, float(chain_logp[0])


def forward_backward(log_start, log_transition, log_emission):
    """Log-likelihood and per-observation state posteriors (forward-backward, in log space).

    Parameters
    ----------
    log_start, log_transition, log_emission : array_like
        The model, as for :func:`viterbi`.

    Returns
    -------
    log_likelihood : float
        Log-probability of the observations summed over every state sequence.
    posterior : numpy.ndarray, shape (T, S)
        Probability of each state at each observation given all of them; rows
        sum to 1 (NaN if the observations are impossible under the model).

    Notes
    -----
    Sums of probabilities are taken as log-sum-exp over each state's finite
    predecessors (O(T nnz)), so nothing underflows however long the sequence.

    Examples
    --------
    >>> import numpy as np
    >>> log_a = np.log([[0.9, 0.1], [0.2, 0.8]])
    >>> log_e = np.log([[0.8, 0.2], [0.3, 0.7]])
    >>> ll, post = forward_backward(np.log([0.5, 0.5]), log_a, log_e)
    >>> round(float(np.exp(ll)), 4), post.sum(axis=1).round(12).tolist()
    (0.198, [1.0, 1.0])
    """
    log_start, log_transition, log_emission = _check_hmm(log_start, log_transition, log_emission)
    graph = _Graph(log_transition)
    n_obs, n_states = log_emission.shape
    starts = np.zeros(1, dtype=np.int64)
    stops = np.full(1, n_obs, dtype=np.int64)
    ckpt = np.empty((n_obs // _BLOCK + 1, n_states))
    model = (log_emission, _NO_STEPS, _NO_STEPS, _NO_PARAMS, _NO_PARAMS)
    chain_ll = _forward_kernel(
        log_start, graph.ptr, graph.src, graph.logp, *model, starts, stops, ckpt
    )
    posterior = np.zeros((n_obs, n_states))
    _posterior_kernel(
        log_start,
        graph.ptr,
        graph.src,
        graph.logp,
        graph.sptr,
        graph.dst,
        graph.slogp,
        *model,
        starts,
        stops,
        ckpt,
        chain_ll,
        np.arange(n_states, dtype=np.int64),
        posterior,
    )
    return float(chain_ll[0]), posterior
