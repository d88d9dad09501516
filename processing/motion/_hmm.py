"""Sparse hidden Markov model machinery: Viterbi and forward-backward on predecessor lists.

Generic algorithms for models with few finite transitions per state, used by the
cart-motion model of :mod:`processing.motion._motion` and usable on their own
(:func:`viterbi`, :func:`forward_backward`).

Both algorithms work on predecessor lists (for each state j, the states i with a
finite ``log_transition[i, j]``, held as a CSR graph by :class:`_Graph`), so one
time step costs O(nnz) rather than O(S²): the cart model has about 2.2
transitions per state. Viterbi back-pointers are stored as the position of the
winner in j's predecessor list, in the smallest integer type that holds the
largest in-degree (one byte per state and fix for the cart model). The numba
kernels are pure; the public functions check their input and raise
:class:`~processing.errors.SurveyError` subclasses.

Forward-backward runs in scaled linear space (Rabiner's scaling, one exp per emission
class and step) and falls back, chain by chain, to the exact log-space kernels when a
scale factor underflows or the transitions are too extreme for linear space. Memory
is linear in T: Viterbi back-pointers (one byte per state and fix) and forward
checkpoints every :data:`_BLOCK` fixes, from which the backward pass recomputes one
block of alpha at a time.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import config as numba_config
from numba import njit, types
from numba.extending import intrinsic

from ..errors import SurveyError, ValueRangeError

__all__ = ["forward_backward", "viterbi"]

#: Fixes per block between the forward-pass checkpoints that bound posterior memory.
_BLOCK = 512

# --------------------------------------------------------------------------- kernels
# The kernels take either a log-emission table (T, S), or, when that table has
# no rows, the observed steps and the parameters of isotropic Gaussians, so the
# cart model never holds a T x S float table (8 bytes a cell) in memory.


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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


# --------------------------------------------------------------------------- scaled kernels
# The fast path. Viterbi works on a padded two-slot predecessor layout (every state of
# the cart model but two has exactly two predecessors), which the compiler vectorises;
# the states with more predecessors finish in a short scalar loop. Forward-backward
# runs in linear space with Rabiner's scaling: alpha is normalised at every step and
# the logs of the scale factors are summed, emissions enter as exp(logB - max logB) so
# the largest is 1 and none overflows, and the backward variables are normalised by
# their own sum (the posterior is normalised per step, so their scale never matters).
# That costs one exp per emission class and step instead of a log-sum-exp per state.
# A chain whose scale factor underflows is redone by the log-space kernels above.

#: Scale factor below which a chain is redone in log space (well above the subnormals).
_TINY = 1e-250
#: exp(x) is taken as 0 below this (the smallest normal double is exp(-708.4)).
_EXP_FLOOR = -708.0

if numba_config.DISABLE_JIT:

    def _exp_neg(x):
        """exp(x) for x <= 0, 0 below :data:`_EXP_FLOOR` (plain-Python twin of the kernel)."""
        return math.exp(x) if x > _EXP_FLOOR else 0.0

else:

    @intrinsic
    def _bits_to_float(typingctx, bits):
        """Reinterpret an int64 as the float64 with the same bits."""

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.DoubleType())

        return types.float64(types.int64), codegen

    @njit(inline="always", error_model="numpy")
    def _exp_neg(x):
        """exp(x) for x <= 0, 0 below :data:`_EXP_FLOOR`; vectorisable, within 1 ulp or so.

        Cody-Waite reduction x = k ln2 + r with |r| <= ln2 / 2, a degree-13 Taylor
        polynomial (truncation error below 2e-16 relative) and 2**k built from its
        exponent bits, so a loop over it compiles to SIMD code (libm's exp does not).
        """
        xc = max(x, _EXP_FLOOR)
        # Round to nearest by adding and subtracting 1.5 * 2**52 (no fastmath here).
        k = (xc * 1.4426950408889634 + 6755399441055744.0) - 6755399441055744.0
        r = (xc - k * 6.93147180369123816490e-01) - k * 1.90821492927058770002e-10
        p = 1.0 / 6227020800.0
        p = p * r + 1.0 / 479001600.0
        p = p * r + 1.0 / 39916800.0
        p = p * r + 1.0 / 3628800.0
        p = p * r + 1.0 / 362880.0
        p = p * r + 1.0 / 40320.0
        p = p * r + 1.0 / 5040.0
        p = p * r + 1.0 / 720.0
        p = p * r + 1.0 / 120.0
        p = p * r + 1.0 / 24.0
        p = p * r + 1.0 / 6.0
        p = p * r + 0.5
        p = p * r + 1.0
        p = p * r + 1.0
        scale = _bits_to_float((np.int64(k) + 1023) << 52)
        return p * scale if x > _EXP_FLOOR else 0.0


# fastmath lets the loop over classes vectorise; every operand is finite here (no -inf)
@njit(cache=True, fastmath=True)
def _class_log_emissions(t, log_emission, observed, mean, inv2var, lognorm, row):
    """Log-emissions of step t per emission class (a table row, or the Gaussians)."""
    if log_emission.shape[0] > 0:
        return log_emission[t]
    de = observed[t, 0]
    dn = observed[t, 1]
    for c in range(row.size):
        re = de - mean[c, 0]
        rn = dn - mean[c, 1]
        row[c] = lognorm[c] - (re * re + rn * rn) * inv2var[c]
    return row


@njit(cache=True)
def _viterbi_fast(
    log_start,
    s0,
    s1,
    l0,
    l1,
    xstate,
    xptr,
    xsrc,
    xlogp,
    log_emission,
    observed,
    mean,
    inv2var,
    lognorm,
    cls,
    starts,
    stops,
    back,
):
    """Max-product recursion and backtrace for every chain of steps [starts[c], stops[c]).

    Works on the two-slot layout: ``s0``/``s1`` are each state's first two predecessors
    (index S, a -inf sentinel, where there are fewer) with log-probabilities
    ``l0``/``l1``; ``xstate`` lists the
    states with more, whose further predecessors are ``xsrc[xptr[x]:xptr[x + 1]]``
    (back-pointer positions 2, 3, ...). Ties go to the lowest state index: predecessors
    are listed in increasing state order, and only a strictly better score replaces the
    winner.
    """
    n_states = log_start.size
    delta = np.full(n_states + 1, -np.inf)
    new = np.full(n_states + 1, -np.inf)
    buf = np.empty(mean.shape[0])
    path = np.zeros(back.shape[0], dtype=np.int64)
    chain_logp = np.empty(starts.size)
    for c in range(starts.size):
        a = starts[c]
        b = stops[c]
        for t in range(a, b):
            row = _class_log_emissions(t, log_emission, observed, mean, inv2var, lognorm, buf)
            if t == a:
                for j in range(n_states):
                    delta[j] = log_start[j] + row[cls[j]]
                continue
            back_t = back[t]
            for j in range(n_states):
                c0 = delta[s0[j]] + l0[j]
                c1 = delta[s1[j]] + l1[j]
                take = c1 > c0
                new[j] = (c1 if take else c0) + row[cls[j]]
                back_t[j] = 1 if take else 0
            for x in range(xstate.size):
                j = xstate[x]
                c0 = delta[s0[j]] + l0[j]
                c1 = delta[s1[j]] + l1[j]
                best = c1 if c1 > c0 else c0
                arg = 1 if c1 > c0 else 0
                for k in range(xptr[x], xptr[x + 1]):
                    v = delta[xsrc[k]] + xlogp[k]
                    if v > best:
                        best = v
                        arg = k - xptr[x] + 2
                new[j] = best + row[cls[j]]
                back_t[j] = arg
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
            k = back[t, state]
            if k == 0:
                nxt = s0[state]
            elif k == 1:
                nxt = s1[state]
            else:
                nxt = -1
                for x in range(xstate.size):
                    if xstate[x] == state:
                        nxt = xsrc[xptr[x] + k - 2]
            if nxt < n_states:  # an impossible chain may end in an unreachable state
                state = nxt
            path[t - 1] = state
    return path, chain_logp


@njit(cache=True)
def _scaled_step(alpha, s0, s1, a0, a1, xstate, xptr, xsrc, xa, emis, cls, out):
    """out[j] = emis[cls[j]] * sum over j's predecessors i of alpha[i] A_ij; returns the sum."""
    n_states = cls.size
    for j in range(n_states):
        out[j] = (alpha[s0[j]] * a0[j] + alpha[s1[j]] * a1[j]) * emis[cls[j]]
    for x in range(xstate.size):
        j = xstate[x]
        acc = 0.0
        for k in range(xptr[x], xptr[x + 1]):
            acc += alpha[xsrc[k]] * xa[k]
        out[j] += acc * emis[cls[j]]
    total = 0.0
    for j in range(n_states):
        total += out[j]
    return total


@njit(cache=True)
def _scaled_emissions(row, emis):
    """Fill ``emis`` with exp(row - max(row)); return max(row), -inf if all are impossible."""
    m = -np.inf
    for c in range(row.size):
        m = max(m, row[c])
    if m == -np.inf:
        return m
    for c in range(row.size):
        emis[c] = _exp_neg(row[c] - m)
    return m


@njit(cache=True)
def _forward_fast(
    start,
    start_shift,
    s0,
    s1,
    a0,
    a1,
    xstate,
    xptr,
    xsrc,
    xa,
    log_emission,
    observed,
    mean,
    inv2var,
    lognorm,
    cls,
    starts,
    stops,
    ckpt,
    chain_ll,
    failed,
):
    """Scaled forward pass; stores the normalised alpha at every t % _BLOCK == 0 in ``ckpt``.

    ``start`` is exp(log_start - start_shift). Writes each chain's log-likelihood in
    ``chain_ll`` and sets ``failed[c]`` where a scale factor underflowed.
    """
    n_states = cls.size
    alpha = np.zeros(n_states + 1)  # alpha[S] = 0 is the missing-predecessor sentinel
    new = np.zeros(n_states + 1)
    buf = np.empty(mean.shape[0])
    emis = np.empty(log_emission.shape[1] if log_emission.shape[0] > 0 else mean.shape[0])
    for c in range(starts.size):
        ll = start_shift
        failed[c] = False
        for t in range(starts[c], stops[c]):
            row = _class_log_emissions(t, log_emission, observed, mean, inv2var, lognorm, buf)
            m = _scaled_emissions(row, emis)
            if m == -np.inf:
                ll = -np.inf
                break
            if t == starts[c]:
                total = 0.0
                for j in range(n_states):
                    new[j] = start[j] * emis[cls[j]]
                    total += new[j]
            else:
                total = _scaled_step(alpha, s0, s1, a0, a1, xstate, xptr, xsrc, xa, emis, cls, new)
            if not total > _TINY:
                failed[c] = True
                break
            inv = 1.0 / total
            for j in range(n_states):
                alpha[j] = new[j] * inv
            ll += m + math.log(total)
            if t % _BLOCK == 0:
                ckpt[t // _BLOCK, :] = alpha[:n_states]
        chain_ll[c] = ll


@njit(cache=True)
def _posterior_fast(
    start,
    s0,
    s1,
    a0,
    a1,
    xstate,
    xptr,
    xsrc,
    xa,
    t0,
    t1,
    b0,
    b1,
    ystate,
    yptr,
    ydst,
    yb,
    log_emission,
    observed,
    mean,
    inv2var,
    lognorm,
    cls,
    starts,
    stops,
    ckpt,
    chain_ll,
    failed,
    group,
    posterior,
):
    """Scaled backward pass, a block at a time from the end, alpha recomputed from ``ckpt``.

    ``t0``/``t1``/``b0``/``b1``, ``ystate``/``yptr``/``ydst``/``yb`` are the successor
    lists in the two-slot layout, with linear probabilities. Adds p(state j at t | its
    chain) into ``posterior[t, group[j]]``; sets ``failed[c]`` (and leaves the chain's rows
    for the caller to redo) where the backward variables underflow.
    """
    n_states = cls.size
    n_class = log_emission.shape[1] if log_emission.shape[0] > 0 else mean.shape[0]
    abuf = np.zeros((_BLOCK, n_states + 1))
    ebuf = np.empty((_BLOCK, n_class))
    enext = np.empty(n_class)
    beta = np.zeros(n_states)
    new = np.zeros(n_states)
    tmp = np.zeros(n_states + 1)  # tmp[S] = 0 is the missing-successor sentinel
    prob = np.empty(n_states)
    buf = np.empty(mean.shape[0])
    for c in range(starts.size - 1, -1, -1):
        if failed[c]:
            continue
        a = starts[c]
        b = stops[c]
        if chain_ll[c] == -np.inf:
            posterior[a:b, :] = np.nan  # an impossible chain has no posterior
            continue
        beta[:] = 1.0
        ok = True
        for blk in range((b - 1) // _BLOCK, a // _BLOCK - 1, -1):
            s_start = max(a, blk * _BLOCK)
            s_stop = min(b, (blk + 1) * _BLOCK)
            for t in range(s_start, s_stop):
                i = t - s_start
                row = _class_log_emissions(t, log_emission, observed, mean, inv2var, lognorm, buf)
                _scaled_emissions(row, ebuf[i])
                if t == a:
                    total = 0.0
                    for j in range(n_states):
                        abuf[0, j] = start[j] * ebuf[0, cls[j]]
                        total += abuf[0, j]
                elif i == 0:
                    abuf[0, :n_states] = ckpt[blk]
                    continue
                else:
                    total = _scaled_step(
                        abuf[i - 1], s0, s1, a0, a1, xstate, xptr, xsrc, xa, ebuf[i], cls, abuf[i]
                    )
                inv = 1.0 / total
                for j in range(n_states):
                    abuf[i, j] *= inv
            for t in range(s_stop - 1, s_start - 1, -1):
                i = t - s_start
                if t < b - 1:
                    emis = ebuf[i + 1] if t + 1 < s_stop else enext
                    for j in range(n_states):
                        tmp[j] = emis[cls[j]] * beta[j]
                    # beta_t(i) = sum_j A_ij e_t+1(j) beta_t+1(j): the forward step over
                    # the successor lists, with unit emissions.
                    total = 0.0
                    for j in range(n_states):
                        new[j] = tmp[t0[j]] * b0[j] + tmp[t1[j]] * b1[j]
                    for x in range(ystate.size):
                        j = ystate[x]
                        acc = 0.0
                        for k in range(yptr[x], yptr[x + 1]):
                            acc += tmp[ydst[k]] * yb[k]
                        new[j] += acc
                    for j in range(n_states):
                        total += new[j]
                    if not total > _TINY:
                        ok = False
                        break
                    inv = 1.0 / total
                    for j in range(n_states):
                        beta[j] = new[j] * inv
                norm = 0.0
                for j in range(n_states):
                    prob[j] = abuf[i, j] * beta[j]
                    norm += prob[j]
                if not norm > _TINY:
                    ok = False
                    break
                inv = 1.0 / norm
                for j in range(n_states):
                    posterior[t, group[j]] += prob[j] * inv
            if not ok:
                break
            enext[:] = ebuf[0]
        if not ok:
            failed[c] = True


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
        # The two-slot layouts of the fast kernels, with linear probabilities.
        (self.p_s0, self.p_s1, self.p_l0, self.p_l1, self.p_x, self.p_xptr, self.p_xsrc,
         self.p_xlogp) = _two_slot(self.ptr, self.src, self.logp, n_states)  # fmt: skip
        (self.s_s0, self.s_s1, s_l0, s_l1, self.s_x, self.s_xptr, self.s_xsrc,
         s_xlogp) = _two_slot(self.sptr, self.dst, self.slogp, n_states)  # fmt: skip
        with np.errstate(under="ignore"):
            self.p_a0, self.p_a1 = np.exp(self.p_l0), np.exp(self.p_l1)
            self.p_xa = np.exp(self.p_xlogp)
            self.s_a0, self.s_a1, self.s_xa = np.exp(s_l0), np.exp(s_l1), np.exp(s_xlogp)
        # Linear space is exact enough while every transition stays far from under/overflow.
        self.linear_ok = bool(np.all(np.abs(self.logp) < 700.0))


# --------------------------------------------------------------------------- driver
def _two_slot(ptr, idx, logp, n_states):
    """Two-slot layout of CSR lists: first two entries padded with the sentinel S, rest apart."""
    deg = np.diff(ptr)
    first = np.full(n_states, n_states, dtype=np.int64)
    second = np.full(n_states, n_states, dtype=np.int64)
    l_first = np.full(n_states, -np.inf)
    l_second = np.full(n_states, -np.inf)
    has1 = deg >= 1
    has2 = deg >= 2
    first[has1] = idx[ptr[:-1][has1]]
    l_first[has1] = logp[ptr[:-1][has1]]
    second[has2] = idx[ptr[:-1][has2] + 1]
    l_second[has2] = logp[ptr[:-1][has2] + 1]
    extra = np.flatnonzero(deg > 2).astype(np.int64)
    xptr = np.zeros(extra.size + 1, dtype=np.int64)
    np.cumsum(deg[extra] - 2, out=xptr[1:])
    take = np.concatenate([np.arange(ptr[j] + 2, ptr[j + 1]) for j in extra] + [np.zeros(0, int)])
    take = take.astype(np.int64)
    xidx = np.ascontiguousarray(idx[take], dtype=np.int64)
    xlogp = np.ascontiguousarray(logp[take], dtype=float)
    return first, second, l_first, l_second, extra, xptr, xidx, xlogp


def _emission_classes(mean, inv2var, lognorm):
    """Distinct Gaussians among the states: per-class parameters and each state's class.

    Equality is exact, so a class's log-density is bit for bit each member's.
    """
    key = np.column_stack([mean, inv2var, lognorm])
    unique, cls = np.unique(key, axis=0, return_inverse=True)
    return (
        np.ascontiguousarray(unique[:, :2]),
        np.ascontiguousarray(unique[:, 2]),
        np.ascontiguousarray(unique[:, 3]),
        np.ascontiguousarray(cls.reshape(-1), dtype=np.int64),
    )


def _decode_chains(
    graph, log_start, emission, starts, stops, n_obs, group, n_groups, posterior, decode=True
):
    """Viterbi, and optionally the likelihood and grouped posteriors, of every chain.

    ``emission`` is ``(log_emission, observed, mean, inv2var, lognorm, cls)``: a
    (T, C) table of log-emissions per class (no Gaussians), or an empty table and the C
    classes' Gaussians; ``cls`` maps each state to its class. Chains are the steps
    ``[starts[c], stops[c])``. Returns ``path, chain_logp, chain_ll, post``
    (``chain_ll`` and ``post`` None without ``posterior``; ``path`` and ``chain_logp``
    None without ``decode``).
    """
    log_emission, observed, mean, inv2var, lognorm, cls = emission
    g = graph
    n_states = log_start.size
    path = chain_logp = None
    if decode:
        back = np.zeros((n_obs, n_states), dtype=g.back_dtype)
        path, chain_logp = _viterbi_fast(
            log_start, g.p_s0, g.p_s1, g.p_l0, g.p_l1, g.p_x, g.p_xptr, g.p_xsrc, g.p_xlogp,
            *emission, starts, stops, back,
        )  # fmt: skip
        del back
    if not posterior:
        return path, chain_logp, None, None
    shift = float(log_start.max())
    chain_ll = np.empty(starts.size)
    failed = np.ones(starts.size, dtype=np.bool_)
    post = np.zeros((n_obs, n_groups))
    ckpt = np.empty((n_obs // _BLOCK + 1, n_states))
    with np.errstate(under="ignore"):
        start = np.exp(log_start - shift) if np.isfinite(shift) else np.zeros(n_states)
    if g.linear_ok and np.isfinite(shift):
        lin = (g.p_s0, g.p_s1, g.p_a0, g.p_a1, g.p_x, g.p_xptr, g.p_xsrc, g.p_xa)
        _forward_fast(start, shift, *lin, *emission, starts, stops, ckpt, chain_ll, failed)
        succ = (g.s_s0, g.s_s1, g.s_a0, g.s_a1, g.s_x, g.s_xptr, g.s_xsrc, g.s_xa)
        _posterior_fast(
            start, *lin, *succ, *emission, starts, stops, ckpt, chain_ll, failed, group, post
        )
    if failed.any():  # redo these chains in log space
        redo = np.flatnonzero(failed)
        a, b = starts[redo], stops[redo]
        for lo, hi in zip(a, b, strict=True):
            post[lo:hi] = 0.0
        if log_emission.shape[0] > 0:
            state_model = (log_emission[:, cls], observed, mean, inv2var, lognorm)
        else:
            state_model = (log_emission, observed, mean[cls], inv2var[cls], lognorm[cls])
        ll = _forward_kernel(log_start, g.ptr, g.src, g.logp, *state_model, a, b, ckpt)
        _posterior_kernel(
            log_start, g.ptr, g.src, g.logp, g.sptr, g.dst, g.slogp, *state_model,
            a, b, ckpt, ll, group, post,
        )  # fmt: skip
        chain_ll[redo] = ll
    return path, chain_logp, chain_ll, post


def _table_model(log_emission):
    """The emission tuple of :func:`_decode_chains` for a (T, S) table: one class per state."""
    return (log_emission, _NO_STEPS, _NO_STEPS, _NO_PARAMS, _NO_PARAMS,
            np.arange(log_emission.shape[1], dtype=np.int64))  # fmt: skip


def _one_chain(log_emission):
    """``starts, stops, n_obs`` of a table that is one chain."""
    n_obs = log_emission.shape[0]
    return np.zeros(1, dtype=np.int64), np.full(1, n_obs, dtype=np.int64), n_obs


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
    path, chain_logp, _, _ = _decode_chains(
        _Graph(log_transition), log_start, _table_model(log_emission), *_one_chain(log_emission),
        None, 0, posterior=False,
    )  # fmt: skip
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
    The recursions run in linear space with per-step scaling (O(T nnz)); a
    sequence whose scale factors underflow (observations almost impossible under
    the model) is redone with log-sum-exp over each state's finite predecessors,
    so nothing underflows however long the sequence.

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
    n_obs, n_states = log_emission.shape
    _, _, chain_ll, posterior = _decode_chains(
        _Graph(log_transition), log_start, _table_model(log_emission), *_one_chain(log_emission),
        np.arange(n_states, dtype=np.int64), n_states, posterior=True, decode=False,
    )  # fmt: skip
    return float(chain_ll[0]), posterior
