"""Time CartMotionHMM against hmmlearn's Viterbi on the same states and fixes.

A long survey is made by tiling the realistic simulated survey (each copy shifted
north so the track never overlaps itself). hmmlearn decodes the same model: its
log-emissions are our Gaussian table, handed over through a ``BaseHMM``
subclass exactly as ``decode(algorithm="viterbi")`` calls ``_hmmc.viterbi``.

Run: ``.venv/bin/python benchmarks/bench_viterbi.py [n_fixes]``.
"""

import resource
import sys
import time
import tracemalloc

import numpy as np
from hmmlearn.base import BaseHMM

from processing.motion import CartMotionHMM
from processing.simulation import realistic_survey

N_FIXES = 400_000
N_BIG = 1_000_000
REPEATS = 3  # best of, because the machine is shared


class TableHMM(BaseHMM):
    def __init__(self, table):
        super().__init__(n_components=table.shape[1], implementation="log")
        self.table = table

    def _compute_log_likelihood(self, X):
        return self.table[X[:, 0].astype(int)]


def long_survey(n, sigma2=1e-4, seed=0):
    east, north, k = [], [], 0
    while sum(map(len, east)) < n:
        sim = realistic_survey(sigma2=sigma2, seed=seed + k)
        east.append(sim.data["easting"].to_numpy())
        north.append(sim.data["northing"].to_numpy() + 3.0 * k)  # 6 passes span 2.5 m
        k += 1
    return np.concatenate(east)[:n], np.concatenate(north)[:n]


def best_time(func, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - t0)
    return min(times), out


def emission_table(hmm, east, north):
    """The fitted model's log-emissions of every step, T x S (what hmmlearn needs)."""
    steps = np.column_stack([np.diff(east), np.diff(north)])
    mean, inv2var, lognorm = hmm._gauss
    d2 = (steps[:, None, 0] - mean[None, :, 0]) ** 2 + (steps[:, None, 1] - mean[None, :, 1]) ** 2
    return lognorm[None, :] - d2 * inv2var[None, :]


def time_hmmlearn(hmm, east, north):
    """hmmlearn's Viterbi on the fitted model: its start, transitions and emission table."""
    g = hmm._graph
    log_trans = np.full((hmm.n_states_, hmm.n_states_), -np.inf)
    target = np.repeat(np.arange(hmm.n_states_), np.diff(g.ptr))
    log_trans[g.src, target] = g.logp
    ref = TableHMM(emission_table(hmm, east, north))
    ref.startprob_ = np.exp(hmm._log_start)
    ref.transmat_ = np.exp(log_trans)
    x = np.arange(len(ref.table))[:, None]
    t_ref, (ref_lp, ref_path) = best_time(lambda: ref.decode(x, algorithm="viterbi"), 1)
    return t_ref, ref_lp, np.mean(ref_path == hmm.state_index_[:-1])


def main(n=N_FIXES):
    east, north = long_survey(max(n, N_BIG))
    e, nn = east[:n], north[:n]
    CartMotionHMM().fit(e[:2000], nn[:2000])  # compile the kernels outside the timings

    t_vit, hmm = best_time(lambda: CartMotionHMM(posterior=False).fit(e, nn))
    t_fit, full = best_time(lambda: CartMotionHMM().fit(e, nn))
    # posteriors are computed when first read: time that too, for the whole picture
    t_post, _ = best_time(lambda: CartMotionHMM().fit(e, nn).posterior_)

    t_ref, ref_lp, same = time_hmmlearn(hmm, e, nn)

    tracemalloc.start()
    CartMotionHMM().fit(e, nn)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    t_big, big = best_time(lambda: CartMotionHMM().fit(east[:N_BIG], north[:N_BIG]), 1)
    tracemalloc.start()
    CartMotionHMM().fit(east[:N_BIG], north[:N_BIG])
    _, peak_big = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    s = hmm.n_states_
    print(f"model: {s} states, {hmm._graph.nnz} finite transitions (dense: {s * s})")
    print(f"fixes: {n:,}")
    print(f"hmmlearn Viterbi (decode):           {t_ref:7.3f} s  {n / t_ref:12,.0f} fixes/s")
    print(
        f"CartMotionHMM.fit(posterior=False):  {t_vit:7.3f} s  {n / t_vit:12,.0f} fixes/s"
        f"  ratio {t_ref / t_vit:5.1f}x"
    )
    print(
        f"CartMotionHMM().fit():               {t_fit:7.3f} s  {n / t_fit:12,.0f} fixes/s"
        f"  ratio {t_ref / t_fit:5.1f}x"
    )
    print(
        f"fit() then posterior_ (fwd-bwd):     {t_post:7.3f} s  {n / t_post:12,.0f} fixes/s"
        f"  ratio {t_ref / t_post:5.1f}x"
    )
    print(
        f"same decoded states as hmmlearn: {same:.4%}; log-prob hmmlearn {ref_lp:.6f}, "
        f"ours {hmm.viterbi_log_prob_:.6f}"
    )
    print(f"peak traced memory, {n:,} fixes: {peak / 2**20:7.1f} MiB ({peak / n:.0f} B/fix)")
    print(
        f"{N_BIG:,} fixes, fit(): {t_big:.3f} s; peak traced memory {peak_big / 2**20:.1f} MiB "
        f"({peak_big / N_BIG:.0f} B/fix)"
    )
    print(f"process max RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10:.0f} MiB")
    print(f"kinds at 1M: {dict(zip(*np.unique(big.states_, return_counts=True), strict=True))}")
    del full


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else N_FIXES)
