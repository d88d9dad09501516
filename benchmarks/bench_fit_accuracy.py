"""Accuracy and time of single-dipole fits on random windows, for comparing two versions.

Run (one version at a time; ``PYTHONPATH`` picks the ``processing`` to measure):

    .venv/bin/python benchmarks/bench_fit_accuracy.py run --out new.json
    PYTHONPATH=OLD_CLONE .venv/bin/python benchmarks/bench_fit_accuracy.py run --out old.json
    .venv/bin/python benchmarks/bench_fit_accuracy.py run --starts 100 --out brute.json
    .venv/bin/python benchmarks/bench_fit_accuracy.py compare old.json new.json brute.json

Each window is a cart patch unlike the defaults: passes 0.25-0.75 m apart at a random
azimuth, samples every 3-10 cm, 2 cm of position noise (so no model fits exactly),
1-8 % reading noise, one random EMI target (the report's Table 1 ranges, 0.2-1.2 m
deep, up to 0.4 m off the pick) or magnetic dipole (random moment and field); in one
window of three a neighbour's anomaly 0.6-1.2 m away that no single dipole fits
(other local minima). The score of a fit is its residual sum of squares on the
window's data, computed here from ``fit.predict`` (independent of the fit's
internals). ``compare`` reports the share of windows where a file's fit is worse
than the first file's by more than a relative tolerance, the worst and best ratios,
and the per-fit times (median, best).
"""

import argparse
import json
import sys
import time
from functools import partial

import numpy as np

FIELD_RANGE = ((50.0, 75.0), (-20.0, 20.0))


def window(seed):
    """(kind, easting, northing, upward, data, field or None) of one random window."""
    from processing import dipoles

    rng = np.random.default_rng(seed)
    spacing = rng.uniform(0.25, 0.75)
    step = rng.uniform(0.03, 0.1)
    lines = np.arange(-1.5, 1.5001, spacing)
    along = np.arange(-1.5, 1.5001, step)
    a, c = np.meshgrid(along, lines)
    azimuth = rng.uniform(0.0, np.pi)
    east = a * np.sin(azimuth) + c * np.cos(azimuth)
    north = a * np.cos(azimuth) - c * np.sin(azimuth)
    keep = np.hypot(east, north) <= 1.5
    east, north = east[keep], north[keep]
    target = dict(
        target_easting=rng.uniform(-0.4, 0.4),
        target_northing=rng.uniform(-0.4, 0.4),
        depth=rng.uniform(0.2, 1.2),
    )
    # the data are taken where the cart really was; the fit sees the recorded positions
    true_e = east + rng.normal(scale=0.02, size=east.size)
    true_n = north + rng.normal(scale=0.02, size=east.size)
    if seed % 2 == 0:
        m1 = rng.uniform(3.0, 10.0)
        clean = dipoles.emi_response(
            true_e,
            true_n,
            0.4,
            m1=m1,
            m2=float(np.clip(m1 * rng.uniform(0.2, 10.0), 1.0, 100.0)),
            axis_inclination=rng.uniform(-90.0, 90.0),
            axis_azimuth=rng.uniform(0.0, 360.0),
            **target,
        )
        field, up = None, 0.4
    else:
        field = dict(
            field_inclination=rng.uniform(*FIELD_RANGE[0]),
            field_declination=rng.uniform(*FIELD_RANGE[1]),
        )
        up = 0.3
        clean = dipoles.mag_anomaly(
            true_e, true_n, up, moment=rng.normal(scale=0.5, size=3), **target, **field
        )
    if seed % 3 == 0:  # a neighbour's tail that no single dipole fits: other minima
        angle, distance = rng.uniform(0.0, 2 * np.pi), rng.uniform(0.6, 1.2)
        neighbour = dict(
            target_easting=distance * np.cos(angle),
            target_northing=distance * np.sin(angle),
            depth=rng.uniform(0.3, 1.0),
        )
        if field is None:
            clean = clean + dipoles.emi_response(
                true_e, true_n, up, m1=5.0, m2=20.0, axis_inclination=0.0, axis_azimuth=0.0,
                **neighbour,
            )  # fmt: skip
        else:
            clean = clean + dipoles.mag_anomaly(
                true_e, true_n, up, moment=rng.normal(scale=0.3, size=3), **neighbour, **field
            )
    data = clean + rng.normal(scale=rng.uniform(0.01, 0.08) * np.abs(clean).max(), size=east.size)
    return ("emi" if field is None else "mag"), east, north, np.full(east.size, up), data, field


def run(count, starts, out):
    from processing import dipoles

    rows = []
    for seed in range(count):
        kind, east, north, up, data, field = window(seed)
        if kind == "emi":
            fit = partial(dipoles.fit_emi, east, north, up, data, n_starts=starts)
        else:
            fit = partial(dipoles.fit_mag, east, north, up, data, n_starts=starts, **field)
        result = fit()  # also the warm-up of the first call
        times = []
        for _ in range(3 if starts <= 10 else 1):
            t0 = time.perf_counter()
            fit()
            times.append(time.perf_counter() - t0)
        residual = result.predict(east, north, up) - data
        rows.append(
            {
                "seed": seed,
                "kind": kind,
                "rss": float(residual @ residual),
                "time": min(times),
                "n_starts": result.n_starts,
                "parameters": {k: float(v) for k, v in result.parameters.items()},
            }
        )
    with open(out, "w") as f:
        json.dump(rows, f)


def compare(paths, tolerance):
    tables = [json.load(open(p)) for p in paths]
    names = paths
    for kind in ("emi", "mag"):
        print(f"{kind}:")
        base = [r for r in tables[0] if r["kind"] == kind]
        for name, table in zip(names, tables, strict=True):
            rows = [r for r in table if r["kind"] == kind]
            times = np.array([r["time"] for r in rows]) * 1e3
            ratio = np.array([r["rss"] / b["rss"] for r, b in zip(rows, base, strict=True)])
            worse = np.mean(ratio > 1 + tolerance)
            print(
                f"  {name:28s} {len(rows)} windows, fit {np.median(times):6.1f} ms median "
                f"{times.min():6.1f} ms best; rss / first file: worse by > {tolerance:g} in "
                f"{100 * worse:5.1f} %, worst ratio {ratio.max():.6f}, best {ratio.min():.6f}"
            )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("--windows", type=int, default=60)
    r.add_argument("--starts", type=int, default=10)
    r.add_argument("--out", required=True)
    c = sub.add_parser("compare")
    c.add_argument("files", nargs="+")
    c.add_argument("--tolerance", type=float, default=1e-6)
    args = parser.parse_args(argv)
    if args.command == "run":
        run(args.windows, args.starts, args.out)
    else:
        compare(args.files, args.tolerance)


if __name__ == "__main__":
    sys.exit(main())
