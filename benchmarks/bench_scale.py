"""Cost against size: `cartgps correct` and `cartgps process` next to the bare I/O.

For 100k, 300k and 1M fixes this prints the wall time and peak memory (max RSS) of

* the bare I/O of the same data: ``pandas.read_csv`` of the survey, then a pyogrio
  GeoPackage write of the same points and columns (pyogrio's defaults);
* ``cartgps correct`` with the default method on the survey's GPS heights: no mast height
  given (the terrain model, its tilt and the mast estimate), and ``--antenna-height 1.2``
  (the terrain model and its tilt);
* ``cartgps process`` with an EMI channel (left out with ``--no-process``);

each in its own process (start-up included on both sides), and the ratios to the bare I/O.

Run: ``.venv/bin/python benchmarks/bench_scale.py [--sizes 100000,300000,1000000] [--no-process]``
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BARE = """
import sys, time, pandas as pd, pyogrio, geopandas, shapely
src, out = sys.argv[1], sys.argv[2]
df = pd.read_csv(src)
points = shapely.points(df["easting"].to_numpy(), df["northing"].to_numpy())
gdf = geopandas.GeoDataFrame(df, geometry=points, crs="EPSG:32616")
pyogrio.write_dataframe(gdf, out, layer="fixes", driver="GPKG")
"""


def make_survey(n_fixes, path, **options):
    """A boustrophedon survey of about ``n_fixes`` fixes, 50 m passes, with an EMI channel.

    ``options`` go to :func:`processing.simulation.realistic_survey` over the defaults here
    (e.g. ``attitude=True``, ``terrain=...``, ``origin=...``).
    """
    from processing.simulation import BuriedTarget, realistic_survey, sensor_channels, target_table

    per_pass = int(50.0 / 0.05) + 16
    n_passes = max(2, round(n_fixes / per_pass))
    rng = np.random.default_rng(0)
    targets = [
        BuriedTarget(
            float(rng.uniform(2, 48)),
            float(rng.uniform(0, 0.5 * (n_passes - 1))),
            float(rng.uniform(0.3, 0.9)),
            10.0,
            40.0,
            0.0,  # axis_inclination: horizontal
            360.0 - float(rng.uniform(0, 180)),  # axis_azimuth_from_pass, clockwise
            0.5,
        )
        for _ in range(max(1, n_passes // 20))
    ]
    settings = {
        "sigma2": 1e-4,
        "seed": 1,
        "n_passes": n_passes,
        "pass_length": 50.0,
        "azimuth": 30.0,
        "origin": (500000.0, 4400000.0),
        "detours": (),
        **options,
    }
    sim = realistic_survey(**settings)
    world = target_table(targets, azimuth=settings["azimuth"], origin=settings["origin"])
    channels = sensor_channels(sim.truth["true_easting"], sim.truth["true_northing"], world, rng)
    data = sim.data.assign(EM61=channels["EM61"].to_numpy(), operator="crew-a")
    data.to_csv(path, index=False, float_format="%.4f")
    return len(data)


def timed(args):
    """Wall time (s) and peak memory (max RSS, MB) of one child process, its own."""
    import os

    t0 = time.perf_counter()
    child = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(child.pid, 0)  # this child's own resource usage
    wall = time.perf_counter() - t0
    err = child.stderr.read()
    child.stderr.close()
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0:
        sys.exit(f"failed: {' '.join(map(str, args))}\n{err}")
    return wall, usage.ru_maxrss / 1024


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100000,300000,1000000")
    parser.add_argument("--no-process", action="store_true", help="time correct only")
    args = parser.parse_args()
    py = sys.executable
    cartgps = [py, "-m", "processing.cli"]
    print(
        f"{'fixes':>9} {'bare I/O':>9} {'correct':>9} {'ratio':>6} {'--ant 1.2':>9} {'ratio':>6}"
        f" {'process':>9} {'ratio':>6} {'RSS bare':>9} {'RSS correct':>12} {'RSS --ant':>10}"
        f" {'RSS process':>12}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # warm numba's caches so no run pays compilation
        small = tmp / "warm.csv"
        make_survey(5000, small)
        subprocess.run(
            [
                *cartgps,
                "process",
                small,
                "--crs",
                "EPSG:32616",
                "--emi-channel",
                "EM61",
                "--out",
                tmp / "warm.gpkg",
            ],
            capture_output=True,
            check=True,
        )
        for size in (int(s) for s in args.sizes.split(",")):
            src = tmp / f"survey_{size}.csv"
            n = make_survey(size, src)
            bare, rss_bare = timed([py, "-c", BARE, src, tmp / f"bare_{size}.gpkg"])
            t_corr, rss_corr = timed(
                [
                    *cartgps,
                    "correct",
                    src,
                    "--crs",
                    "EPSG:32616",
                    "--out",
                    tmp / f"corr_{size}.gpkg",
                ]
            )
            t_ant, rss_ant = timed(
                [
                    *cartgps,
                    "correct",
                    src,
                    "--crs",
                    "EPSG:32616",
                    "--antenna-height",
                    "1.2",
                    "--out",
                    tmp / f"corr_ant_{size}.gpkg",
                ]
            )
            t_proc, rss_proc = (
                (np.nan, np.nan)
                if args.no_process
                else timed(
                    [
                        *cartgps,
                        "process",
                        src,
                        "--crs",
                        "EPSG:32616",
                        "--emi-channel",
                        "EM61",
                        "--emi-height",
                        "0.4",
                        "--out",
                        tmp / f"proc_{size}.gpkg",
                    ]
                )
            )
            print(
                f"{n:9,d} {bare:8.2f}s {t_corr:8.2f}s {t_corr / bare:5.2f}x {t_ant:8.2f}s "
                f"{t_ant / bare:5.2f}x {t_proc:8.2f}s {t_proc / bare:5.2f}x {rss_bare:7.0f}MB "
                f"{rss_corr:10.0f}MB {rss_ant:8.0f}MB {rss_proc:10.0f}MB",
                flush=True,
            )


if __name__ == "__main__":
    main()
