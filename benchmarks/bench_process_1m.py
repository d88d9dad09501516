"""Issue 18's acceptance: ``cartgps process`` on a million fixes against the bare I/O (a script).

A boustrophedon cart survey of about ``N_FIXES`` fixes (50 m passes 0.5 m apart, 5 cm
along track, GPS σ² = 1e-4 m², a 1.2 m mast) over one buried item per 14.5 m² (about
1,700 at 1M fixes, the held-out survey's density): UXO-like EMI polarisabilities and
magnetic moments (``bench_targets.held_out_targets``' ranges), at least 1.5 m apart (one
per 3.5 m cell, placed at random inside it). Both channels are read.

Timed, each in its own process (start-up included on both sides):

* the bare I/O of the same data: ``pandas.read_csv`` of the survey, then a pyogrio
  GeoPackage write of the same points and columns (``bench_scale.BARE``);
* ``cartgps process`` with EMI and magnetics and ``--antenna-height 1.2`` (the mast height
  given), every core, and again with ``--workers 1`` unless ``--no-serial``.

Printed: wall times, the ratio to the bare I/O (goal ≤ 4), peak memory (max RSS; goal
≤ 3 GB), and the share of the true items with an EMI fit within 0.25 m horizontally and
0.15 m in depth (goal ≥ 75 %), and the same for the magnetic fits.

Run: ``.venv/bin/python benchmarks/bench_process_1m.py [--fixes 1000000] [--seed 7]``
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyogrio
from bench_scale import BARE, timed
from bench_targets import FIELD, random_item

from processing.simulation import realistic_survey

#: Side (m) of the cells that hold one item each: 1.5 m apart at least, one per 14.5 m².
CELL = 3.5


def items(rng, pass_length, across_max, density=1 / 14.5):
    """Buried items, one in a share of the ``CELL`` cells, ``density`` per m² overall."""
    n_along, n_across = int(pass_length // CELL), int(across_max // CELL)
    count = min(n_along * n_across, round(density * pass_length * across_max))
    cells = rng.choice(n_along * n_across, size=count, replace=False)
    out = []
    for cell in cells:
        i, j = divmod(int(cell), n_across)
        a = i * CELL + rng.uniform(1.0, CELL - 1.0)
        c = j * CELL + rng.uniform(1.0, CELL - 1.0)
        out.append(random_item(rng, a, c))
    return out


def make_survey(n_fixes, path, seed):
    """Write the survey's CSV; return the true items (world coordinates) and the fix count."""
    per_pass = int(50.0 / 0.05) + 16
    n_passes = max(2, round(n_fixes / per_pass))
    rng = np.random.default_rng(seed)
    targets = items(rng, 50.0, 0.5 * (n_passes - 1))
    sim = realistic_survey(
        sigma2=1e-4,
        seed=seed,
        n_passes=n_passes,
        pass_length=50.0,
        azimuth=float(rng.uniform(0, 360)),
        origin=(500000.0, 4400000.0),
        detours=(),
        antenna_height=1.2,
        targets=targets,
        field=FIELD,
    )
    sim.data.to_csv(path, index=False, float_format="%.4f")
    return sim.targets, len(sim.data)


def share_found(fits, truth, kind):
    """Share of true items with a fit of ``kind`` within 0.25 m and 0.15 m in depth."""
    from scipy.spatial import cKDTree

    fits = fits[fits.kind == kind]
    if not len(fits):
        return 0.0
    tree = cKDTree(np.column_stack([fits.target_easting, fits.target_northing]))
    where = np.column_stack([truth.target_easting, truth.target_northing])
    near = tree.query_ball_point(where, 0.25)
    depth = fits.depth.to_numpy()
    found = [
        any(abs(depth[k] - d) <= 0.15 for k in ks) for ks, d in zip(near, truth.depth, strict=True)
    ]
    return float(np.mean(found))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fixes", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--no-serial", action="store_true", help="skip the --workers 1 run")
    args = parser.parse_args()
    py = sys.executable
    print(f"cores: {os.cpu_count()}, load before: {os.getloadavg()[0]:.1f}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = tmp / "survey.csv"
        t0 = time.perf_counter()
        truth, n = make_survey(args.fixes, src, args.seed)
        print(f"{n:,d} fixes, {len(truth):,d} items, simulated in {time.perf_counter() - t0:.0f} s")
        bare, rss_bare = timed([py, "-c", BARE, src, tmp / "bare.gpkg"])
        print(f"bare I/O: {bare:.1f} s, {rss_bare:.0f} MB", flush=True)
        command = [py, "-m", "processing.cli", "process", src, "--crs", "EPSG:32616"]
        command += ["--emi-channel", "EM61", "--emi-height", "0.4", "--mag-channel", "MAG"]
        command += ["--mag-height", "0.3", "--field-inclination", str(FIELD[0])]
        command += ["--field-declination", str(FIELD[1]), "--antenna-height", "1.2"]
        runs = [("every core", [])]
        if not args.no_serial:
            runs.append(("--workers 1", ["--workers", "1"]))
        for name, extra in runs:
            out = tmp / f"process_{len(extra)}.gpkg"
            wall, rss = timed([*command, *extra, "--out", out])
            fits = pyogrio.read_dataframe(out, layer="dipole_fits")
            print(
                f"process ({name}): {wall:.0f} s = {wall / bare:.1f}x the bare I/O, "
                f"peak {rss / 1024:.2f} GB; {len(fits):,d} fits; EMI found "
                f"{share_found(fits, truth, 'emi'):.1%}, magnetic found "
                f"{share_found(fits, truth, 'mag'):.1%}; load {os.getloadavg()[0]:.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
