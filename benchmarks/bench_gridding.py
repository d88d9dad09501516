"""Gridding a cart survey at 0.1 m: one Delaunay triangulation against tiles with overlap.

Run: ``.venv/bin/python benchmarks/bench_gridding.py [--sizes 100000 1000000] [--tiles 25 50 100]``

A synthetic survey of jittered passes 0.5 m apart sampled every 5 cm (2-3 cm of position
noise, UTM-sized coordinates), gridded linearly with the default masking
(``processing.anomalies.grid``). Each tiled grid is checked against the untiled one
(largest difference and whether the masks are identical) and timed in the same run;
the load average is printed, as the machine may be shared.
"""

import argparse
import os
import time

import numpy as np

from processing.anomalies import grid


def site(n_points, seed=0):
    """Easting, northing (m) and a smooth field of a survey of about ``n_points`` readings."""
    rng = np.random.default_rng(seed)
    length = np.sqrt(n_points * 0.05 * 0.5 * 2.5)  # passes 2.5 times longer than the site is wide
    lines = int(length / 2.5 / 0.5)
    per = n_points // lines
    along = np.linspace(0.0, length, per)
    east = np.concatenate([along + rng.normal(0, 0.02, per) for _ in range(lines)])
    north = np.concatenate([np.full(per, 0.5 * i) + rng.normal(0, 0.03, per) for i in range(lines)])
    east, north = east + 500000.0, north + 4100000.0
    return east, north, np.sin(east / 3.0) * np.cos(north / 2.0)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000])
    parser.add_argument("--tiles", type=float, nargs="+", default=[25.0, 50.0, 100.0])
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for size in args.sizes:
        east, north, values = site(size)
        start = time.perf_counter()
        whole = grid(east, north, values, spacing=0.1, tile=None)
        untiled = time.perf_counter() - start
        print(f"{size:,} readings, {whole.values.size:,} cells of 0.1 m")
        print(f"  one triangulation      {untiled:8.2f} s")
        for side in args.tiles:
            start = time.perf_counter()
            tiled = grid(east, north, values, spacing=0.1, tile=side)
            seconds = time.perf_counter() - start
            same = np.array_equal(np.isnan(tiled.values), np.isnan(whole.values))
            both = np.isfinite(whole.values) & np.isfinite(tiled.values)
            worst = float(np.max(np.abs(tiled.values[both] - whole.values[both])))
            print(
                f"  tiles of {side:5.0f} m       {seconds:8.2f} s  ({untiled / seconds:4.2f}x)"
                f"  masks identical: {same}, largest difference {worst:.1e}"
            )
    print(f"load average {os.getloadavg()[0]:.2f} after")


if __name__ == "__main__":
    main()
