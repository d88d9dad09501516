"""Precision at UTM scale: every correction method against its reference, at full size.

The survey is ``bench_scale.make_survey`` (50 m passes, 5 cm steps) placed at UTM
coordinates (easting about 4e5 m, northing about 4.2e6 m) on rough ground, with
attitude columns and elevation, written to CSV and read back with ``read_survey``.
For every ``--method`` this prints

* ``equiv``: the largest change (mm) of any output fix when the input is moved by
  (+50 km, +100 km) and the output moved back;
* ``vs ref``: the largest difference (mm) from the method's reference: for ``lpf``
  an explicit tap loop and for ``linear-predictive`` per-window polynomial fits
  (``numpy.polynomial``), both on locally centred data (the references of
  ``tests/test_precision.py``); for the motion-guided methods the same method run
  on the survey moved to a local origin near (0, 0), then moved back; and for
  ``hmm`` also a low-pass run on each decoded segment alone;
* the time of the method, of its reference, and the ratios of the method's time to
  the reference's and to the bare I/O of the same data (``pandas.read_csv`` plus a
  pyogrio GeoPackage write of the points), all measured in this run.

``linear-predictive`` (and ``lpf``) also run at 1,000,000 fixes.

Run: ``.venv/bin/python benchmarks/bench_precision.py [--size 300000] [--big 1000000]``
"""

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent / "tests")]

from bench_scale import make_survey  # noqa: E402
from test_precision import (  # noqa: E402
    reference_linear_predictive,
    reference_lowpass,
)

from processing import read_survey  # noqa: E402
from processing.positioning import (  # noqa: E402
    DEFAULT_ORDER,
    HMM_ORDERS,
    WINDOWS,  # noqa: E402
    correct,
)
from processing.simulation import Terrain  # noqa: E402

ORIGIN = (400000.0, 4200000.0)
SHIFT = (50000.0, 100000.0)
HEIGHT = 1.2
CRS = "EPSG:32616"


def bare_io(src, out):
    """The bare I/O of the survey (s): pandas reads it, pyogrio writes its points."""
    import geopandas
    import pandas as pd
    import pyogrio
    import shapely

    t0 = time.perf_counter()
    df = pd.read_csv(src)
    points = shapely.points(df["easting"].to_numpy(), df["northing"].to_numpy())
    gdf = geopandas.GeoDataFrame(df, geometry=points, crs=CRS)
    pyogrio.write_dataframe(gdf, out, layer="fixes", driver="GPKG")
    return time.perf_counter() - t0


def moved(survey, d_east, d_north):
    fixes = survey.fixes.assign(
        easting=survey.fixes["easting"] + d_east, northing=survey.fixes["northing"] + d_north
    )
    return dataclasses.replace(survey, fixes=fixes)


def gap_mm(east, north, ref_east, ref_north, d_east=0.0, d_north=0.0):
    """Largest difference (mm) of (east, north) moved back by (d_east, d_north) from the ref."""
    if not np.array_equal(np.isnan(east), np.isnan(ref_east)):
        return np.inf
    return 1e3 * max(
        float(np.nanmax(np.abs(east - d_east - ref_east))),
        float(np.nanmax(np.abs(north - d_north - ref_north))),
    )


def timed(func):
    t0 = time.perf_counter()
    out = func()
    return out, time.perf_counter() - t0


def on_fixes(survey, func):
    ok = survey.has_fix
    east = np.full(len(survey), np.nan)
    north = np.full(len(survey), np.nan)
    east[ok] = func(survey.easting[ok])
    north[ok] = func(survey.northing[ok])
    return east, north


def segment_reference(survey, c, window):
    """``hmm`` by brute force: each decoded segment low-passed alone, at its own order."""
    east = np.full(len(survey), np.nan)
    north = np.full(len(survey), np.nan)
    ok = np.isfinite(c.easting)
    rows = np.flatnonzero(ok)
    seg = c.segment_id[ok]
    edges = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1], True])
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        member = rows[a:b]
        order = HMM_ORDERS.get(c.motion_state[member[0]], 2)
        east[member] = reference_lowpass(survey.easting[member], order, window)
        north[member] = reference_lowpass(survey.northing[member], order, window)
    return east, north


def report(name, n, equiv, vs_ref, t_method, t_ref, t_io):
    print(
        f"{name:34s} {n:9,d} {equiv:10.2e} {vs_ref:10.2e} {t_method:8.2f}s {t_ref:8.2f}s "
        f"{t_method / t_ref:7.2f}x {t_method / t_io:7.2f}x",
        flush=True,
    )


def runs(big):
    """(label, method, options, reference kind) for every method, or the 1M subset."""
    if big:
        return [
            ("linear-predictive", "linear-predictive", {}, "lp"),
            *[(f"lpf {w}", "lpf", {"window": w}, "lpf") for w in WINDOWS],
        ]
    return [
        ("raw", "raw", {}, "raw"),
        *[(f"lpf {w}", "lpf", {"window": w}, "lpf") for w in WINDOWS],
        ("linear-predictive", "linear-predictive", {}, "lp"),
        ("hmm (vs local origin)", "hmm", {}, "local"),
        ("hmm (vs per-segment LPF)", "hmm", {}, "segments"),
        ("smoother", "smoother", {}, "local"),
        ("smoother + track tilt", "smoother", {"antenna_height": HEIGHT}, "local"),
        ("imu", "imu", {"antenna_height": HEIGHT}, "local"),
        ("auto", "auto", {"antenna_height": HEIGHT}, "local"),
    ]


def bench(size, tmp, big=False):
    rough = Terrain(grade_along=0.03, grade_across=0.04, undulation=0.04, wavelength=2.5)
    src = tmp / f"survey_{size}.csv"
    # the attitude columns are for imu, which does not run at the big size
    n = make_survey(
        size, src, origin=ORIGIN, terrain=rough, attitude=not big, antenna_height=HEIGHT
    )
    t_io = bare_io(src, tmp / f"bare_{size}.gpkg")
    survey = read_survey(src, crs=CRS)
    far = moved(survey, *SHIFT)
    local = moved(survey, -ORIGIN[0], -ORIGIN[1])
    for label, method, options, kind in runs(big):
        c, t_method = timed(lambda m=method, o=options: correct(survey, m, **o))
        c_far = correct(far, method, **options)
        equiv = gap_mm(c_far.easting, c_far.northing, c.easting, c.northing, *SHIFT)
        window = options.get("window", "rectangular")
        if kind == "raw":
            (ref_e, ref_n), t_ref = timed(lambda: (survey.easting, survey.northing))
            t_ref = max(t_ref, 1e-9)
        elif kind == "lpf":
            (ref_e, ref_n), t_ref = timed(
                lambda w=window: on_fixes(survey, lambda v: reference_lowpass(v, DEFAULT_ORDER, w))
            )
        elif kind == "lp":
            (ref_e, ref_n), t_ref = timed(
                lambda: on_fixes(survey, lambda v: reference_linear_predictive(v, DEFAULT_ORDER))
            )
        elif kind == "segments":
            (ref_e, ref_n), t_ref = timed(lambda w=window, c=c: segment_reference(survey, c, w))
        else:
            c_local, t_ref = timed(lambda m=method, o=options: correct(local, m, **o))
            ref_e = c_local.easting + ORIGIN[0]
            ref_n = c_local.northing + ORIGIN[1]
        vs_ref = gap_mm(c.easting, c.northing, ref_e, ref_n)
        report(label, n, equiv, vs_ref, t_method, t_ref, t_io)
    print(f"{'bare I/O (read_csv + GeoPackage)':34s} {n:9,d} {'':10s} {'':10s} {t_io:8.2f}s")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=300_000)
    parser.add_argument("--big", type=int, default=1_000_000)
    args = parser.parse_args()
    print(
        f"{'method':34s} {'fixes':>9} {'equiv mm':>10} {'vs ref mm':>10} {'method':>9} "
        f"{'ref':>9} {'/ref':>8} {'/bareIO':>8}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # warm numba's caches so no timing pays compilation
        warm = read_survey_small(tmp)
        correct(warm, "imu", antenna_height=HEIGHT)
        bench(args.size, tmp)
        if args.big:
            bench(args.big, tmp, big=True)


def read_survey_small(tmp):
    src = tmp / "warm.csv"
    make_survey(5000, src, origin=ORIGIN, attitude=True, antenna_height=HEIGHT)
    return read_survey(src, crs=CRS)


if __name__ == "__main__":
    main()
