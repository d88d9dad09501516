"""Issue 16's verification-strip acceptance on simulated EM61-MK2 array strips (a script; minutes).

Each seed draws a strip with :func:`processing.simulation.verification_strip`: a
3-sensor towed array driven out and back over 12 small seed items 0.15 m deep, each
sensor's background at a level of its own and drifting several mV along its line,
white and correlated noise, a few centimetres of position error. The export, in
DAT61MK2's layout, is processed as issue 16's acceptance does,
``cartgps process FILE --emi-channel Ch1 --emi-height 0.42``.

Scored: the share of the seeds that the readings pass within 0.15 m of with a fit
within 0.25 m horizontally (the goal is ≥ 90 %), the fits' count and the run's time.
Set-ups: the defaults, and a harder one (drift 10-20 mV, 0.6 mV correlated noise,
4 cm position error).

Run: ``.venv/bin/python benchmarks/bench_ivs_strip.py [N_SEEDS] [FIRST_SEED]``
(default 4 seeds from 501; seeds below 500 were seen in development).
"""

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyogrio

from processing.simulation import STRIP_HEIGHT, verification_strip

SETUPS = {
    "defaults": {},
    "harder": dict(drift_range=(10.0, 20.0), noise_sd=(0.2, 0.6), position_sd=0.04),
}


def score(items, fits):
    """Seeds passed within 0.15 m, those with a fit within 0.25 m, and each one's miss (m)."""
    passed = items.pass_distance.to_numpy() <= 0.15
    if len(fits):
        d = np.hypot(
            items.easting.to_numpy()[:, None] - fits.target_easting.to_numpy()[None],
            items.northing.to_numpy()[:, None] - fits.target_northing.to_numpy()[None],
        ).min(axis=1)
    else:
        d = np.full(len(items), np.inf)
    return int(passed.sum()), int((passed & (d <= 0.25)).sum()), d[passed]


def run(path, out):
    """``cartgps process`` as the acceptance runs it; its time (s) and fits."""
    command = [str(Path(sys.executable).with_name("cartgps")), "process", str(path)]
    command += ["--emi-channel", "Ch1", "--emi-height", str(STRIP_HEIGHT)]
    command += ["--crs", "EPSG:32616", "--out", str(out)]
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, text=True)
    return time.perf_counter() - start, pyogrio.read_dataframe(out, layer="dipole_fits")


def main(n_seeds=4, first=501):
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for name, options in SETUPS.items():
            for seed in range(first, first + n_seeds):
                strip = verification_strip(seed, **options)
                path = Path(folder) / f"strip_{name}_{seed}.csv"
                strip.data.to_csv(path, index=False)
                seconds, fits = run(path, path.with_suffix(".gpkg"))
                passed, hit, misses = score(strip.items, fits)
                rows.append(
                    dict(setup=name, seed=seed, passed=passed, hit=hit, fits=len(fits),
                         seconds=round(seconds))
                )  # fmt: skip
                print(rows[-1], "misses (m):", np.round(misses[misses > 0.25], 2).tolist())
    table = pd.DataFrame(rows)
    print(table.to_string(index=False))
    for name, group in table.groupby("setup", sort=False):
        hit, passed = group.hit.sum(), group.passed.sum()
        print(
            f"{name}: {hit}/{passed} = {hit / max(passed, 1):.2f} of the seeds passed within 0.15 m"
        )


if __name__ == "__main__":
    main(*map(int, sys.argv[1:]))
