"""Issue 18's fitting loop at scale: the workers' speed-up; k-d tree look-ups against brute force.

1. ``process_survey`` (EMI and magnetics, mast height and lag given) of one simulated survey
   with many targets (``--targets``, a few hundred anomalies over both channels), with 1
   thread, a thread per core (``os.cpu_count()``) and a Dask ``LocalCluster`` of one-thread
   processes (not with ``--no-dask``); best of ``--repeat``. The fits are compared too
   (:func:`compare_fits`: they must agree to 1e-9; a fits table holds NaN where a column does
   not apply to a row's kind, so the comparison counts NaN equal to NaN, as
   ``numpy.testing.assert_allclose`` does: a bare ``np.allclose`` calls any such table
   unequal, even to itself).
2. The look-ups of the fitting loop at 100k and 1M fixes, one group per 15 m² of survey (as
   the held-out survey of 1,700 targets in 1M fixes): every group's window and the model of
   the fits near it, and the residual picks joining their groups, brute force (the distance
   to every fix, as before issue 18) against one ``cKDTree`` per channel
   (:class:`processing.anomalies.FixTree`). At 1M fixes the brute force is timed on
   ``--sample`` groups and scaled to all of them (it is linear in groups).

Run: ``.venv/bin/python benchmarks/bench_fit_workers.py [--targets 120] [--repeat 2]``.
Quote ``uptime`` with the figures: the machine is shared.
"""

import argparse
import os
import subprocess
import time

import numpy as np
import pandas as pd

from processing.anomalies import FixTree, join_picks, model_near, window
from processing.dipoles import EMI_PARAMETERS, DipoleFit
from processing.simulation import realistic_survey
from processing.workflow import process_survey

FIELD = (65.0, 2.0)
RADIUS, REACH = 1.0, 1.5  # fit window radius and model reach (m), about the defaults


def many_targets(rng, n_targets, n_passes, pass_length):
    """Random targets at least 1.5 m apart over the survey, UXO-like moments."""
    from processing.simulation import BuriedTarget

    across = (n_passes - 1) * 0.5
    pos = []
    while len(pos) < n_targets:
        a, c = rng.uniform(1.0, pass_length - 1.0), rng.uniform(0.25, across - 0.25)
        if all(np.hypot(a - pa, c - pc) >= 1.5 for pa, pc in pos):
            pos.append((a, c))
    return [
        BuriedTarget(
            float(a), float(c), float(rng.uniform(0.3, 1.0)), float(m1),
            float(np.clip(m1 * rng.uniform(2, 10), 10, 100)),
            float(np.degrees(np.arccos(rng.uniform(-1, 1)))) - 90.0,
            float(rng.uniform(0, 360)), float(rng.uniform(0.05, 1.0)),
        )
        for (a, c), m1 in zip(pos, rng.uniform(3, 10, len(pos)), strict=True)
    ]  # fmt: skip


def survey_with_targets(n_targets, seed=5):
    """A cart survey of 0.5 m passes over ``n_targets`` targets (about 8 m² of survey each)."""
    rng = np.random.default_rng(seed)
    side = float(np.sqrt(8.0 * n_targets))
    n_passes = int(side / 0.5) + 1
    targets = many_targets(rng, n_targets, n_passes, side)
    sim = realistic_survey(
        sigma2=1e-4, seed=seed, targets=targets, n_passes=n_passes, pass_length=side,
        azimuth=33.0, origin=(600000.0, 4500000.0), field=FIELD, antenna_height=1.2,
    )  # fmt: skip
    return sim


def compare_fits(a, b):
    """(bitwise equal, equal to 1e-9, largest difference) of two fits tables' numbers.

    NaN counts equal to NaN (a column that does not apply to a row's kind), ±inf to itself.
    """
    a = a.select_dtypes("number").to_numpy(float)
    b = b.select_dtypes("number").to_numpy(float)
    if a.shape != b.shape:
        return False, False, np.inf
    same = np.isclose(a, b, rtol=1e-9, atol=1e-9, equal_nan=True)
    both = np.isfinite(a) & np.isfinite(b)
    gap = float(np.max(np.abs(a[both] - b[both]), initial=0.0)) if same.all() else np.inf
    return bool(np.array_equal(a, b, equal_nan=True)), bool(same.all()), gap


def time_workers(n_targets, repeat, dask=True):
    """Best-of-``repeat`` seconds of process_survey with 1 and all workers, and the fits."""
    survey = survey_with_targets(n_targets).to_survey()
    options = dict(
        emi_channel="EM61", emi_height=0.4, mag_channel="MAG", mag_height=0.3,
        field_inclination=FIELD[0], field_declination=FIELD[1], antenna_height=1.2, lag=0.0,
    )  # fmt: skip
    from contextlib import ExitStack

    from distributed import Client, LocalCluster

    cores = os.cpu_count() or 1
    out = {}
    with ExitStack() as stack:
        ways = {"1 thread": {"workers": 1}, f"{cores} threads": {"workers": cores}}
        if dask:
            cluster = stack.enter_context(
                LocalCluster(n_workers=cores, threads_per_worker=1, processes=True)
            )
            client = stack.enter_context(Client(cluster))
            ways[f"Dask LocalCluster, {cores} processes"] = {"scheduler": client}
        for label, where in ways.items():
            best, result = np.inf, None
            for _ in range(repeat):
                t0 = time.perf_counter()
                result = process_survey(survey, **where, **options)
                best = min(best, time.perf_counter() - t0)
            out[label] = (best, result)
            print(f"{label}: {best:.1f} s", flush=True)
    return len(survey), out


def _fit(e, n):
    values = (e, n, 0.5, 5.0, 10.0, 0.0, 90.0)
    parameters = dict(zip(EMI_PARAMETERS, values, strict=True))
    return DipoleFit(
        "emi", parameters, dict.fromkeys(parameters, 0.01), np.eye(7), tuple(parameters),
        misfit=0.1, coherence=0.95, n_points=100, m2_m1=2.0, converged=True, n_starts=1, cost=1.0,
    )  # fmt: skip


def time_lookups(n_fixes, sample):
    """Seconds of the windows + models near them, and of join_picks: brute force, tree."""
    rng = np.random.default_rng(1)
    side = np.sqrt(n_fixes * 0.05 * 0.5)  # 5 cm along, 0.5 m across
    e = 500000.0 + rng.uniform(0, side, n_fixes)
    n = 4400000.0 + rng.uniform(0, side, n_fixes)
    ok = np.ones(n_fixes, bool)
    n_groups = int(side * side / 15.0)
    picks = np.column_stack([e[:n_groups], n[:n_groups]]) + rng.normal(0, 0.1, (n_groups, 2))
    fits = [_fit(*p) for p in picks]
    fits[0].predict(e[:10], n[:10], 0.4)  # compiled before either is timed
    t0 = time.perf_counter()
    tree = FixTree(e, n, ok)
    positions = np.asarray(picks)
    from scipy.spatial import cKDTree

    near_fits = cKDTree(positions)
    for p in picks:
        index = window(e, n, ok, [p], RADIUS, tree)
        others = [fits[k] for k in sorted(near_fits.query_ball_point(p, RADIUS + REACH))]
        model_near(others, e, n, 0.4, index, REACH, tree)
    fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    for p in picks[:sample]:
        index = window(e, n, ok, [p], RADIUS)
        model_near(fits, e, n, 0.4, index, REACH)
    slow = (time.perf_counter() - t0) * n_groups / min(sample, n_groups)
    found = pd.DataFrame(
        {"easting": picks[:, 0], "northing": picks[:, 1], "group_id": np.arange(n_groups)}
    )
    more = found.sample(frac=0.3, random_state=0)[["easting", "northing"]] + 0.2
    t0 = time.perf_counter()
    join_picks(found, more, 2.0)
    join_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    m = min(sample, len(more))
    for e0, n0 in zip(more.easting[:m], more.northing[:m], strict=True):
        np.argmin(np.hypot(picks[:, 0] - e0, picks[:, 1] - n0))
    join_slow = (time.perf_counter() - t0) * len(more) / m
    return n_groups, slow, fast, join_slow, join_fast


def main():
    """Print both tables and the load."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--targets", type=int, default=120)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--sample", type=int, default=200)
    parser.add_argument("--no-workers", action="store_true", help="only the look-ups")
    parser.add_argument("--no-dask", action="store_true", help="threads only, no LocalCluster")
    args = parser.parse_args()
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip(), flush=True)
    print(
        "| fixes | groups | windows + models, brute force | k-d tree | join picks, brute | tree |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for size in (100_000, 1_000_000):
        g, slow, fast, js, jf = time_lookups(size, args.sample)
        print(f"| {size:,} | {g:,} | {slow:.1f} s | {fast:.2f} s ({slow / fast:.0f}x) | "
              f"{js:.2f} s | {jf:.3f} s |", flush=True)  # fmt: skip
    if args.no_workers:
        return
    n_fixes, runs = time_workers(args.targets, args.repeat, dask=not args.no_dask)
    (label, (t1, r1)), *others = runs.items()
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    print(f"{n_fixes:,} fixes, {len(r1.anomalies)} anomalies, {len(r1.fits)} fits")
    print("| groups fitted by | process_survey | speed-up | fits equal to 1 thread's |")
    print("| --- | --- | --- | --- |")
    print(f"| {label} | {t1:.1f} s | 1.00x | - |")
    for label, (t, r) in others:
        bitwise, close, gap = compare_fits(r1.fits, r.fits)
        same = "bit for bit" if bitwise else f"to {gap:.1e}" if close else "no"
        print(f"| {label} | {t:.1f} s | {t1 / t:.2f}x | {same} |")


if __name__ == "__main__":
    main()
