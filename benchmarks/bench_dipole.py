"""Dipole forward models against harmonica, and the time of one multi-start fit.

Run: ``.venv/bin/python benchmarks/bench_dipole.py``

1. Total-field anomaly of one dipole on 200,000 points: harmonica's
   ``dipole_magnetic(field="b")`` (numba, serial and parallel) projected on the
   main-field direction, which is what a total-field magnetometer needs, against
   ``processing.dipoles.mag_anomaly`` (one fused numba kernel). Same inputs, same
   run; the numbers are checked to agree before timing.
2. One 10-start EMI fit and one 10-start magnetic fit on a typical anomaly patch
   (5 passes 0.5 m apart, 0.05 m samples over 4 m: 400 points, mild noise).

Times are the best and the median of many repeats after a warm-up call (JIT
compilation excluded), the forward models timed in turns; the machine may be shared
(the load average is printed), so the ratios are of the best times.
"""

import os
import statistics
import time

import numpy as np

from processing import dipoles

N_POINTS = 200_000
FIELD = dict(field_inclination=65.0, field_declination=-4.0)


def timed(function, repeats):
    function()  # warm-up: JIT compilation and caches
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def interleaved(functions, rounds, per_round=5):
    """Best and median time of each function, timed in turns so load hits all alike.

    On a loaded machine a parallel region waits for its slowest thread (a time slice
    when another process holds a core), so only the best of many repeats measures
    the code; the median measures the machine.
    """
    for function in functions.values():
        function()  # warm-up: JIT compilation and caches
    times = {name: [] for name in functions}
    for _ in range(rounds):
        for name, function in functions.items():
            for _ in range(per_round):
                start = time.perf_counter()
                function()
                times[name].append(time.perf_counter() - start)
    return {name: (statistics.median(t), min(t)) for name, t in times.items()}


def load():
    """The 1-minute load average and the core count, as ``uptime`` and ``nproc`` give them."""
    return f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"


def forward_benchmark(rounds=40):
    import harmonica as hm
    import numba

    rng = np.random.default_rng(0)
    east = rng.uniform(-10, 10, N_POINTS)
    north = rng.uniform(-10, 10, N_POINTS)
    up = np.full(N_POINTS, 0.3)
    target = dict(target_easting=0.3, target_northing=-0.2, depth=0.8)
    moment = (0.2, 0.5, -0.6)
    inc, dec = np.radians(FIELD["field_inclination"]), np.radians(FIELD["field_declination"])
    direction = (np.cos(inc) * np.sin(dec), np.cos(inc) * np.cos(dec), -np.sin(inc))

    def harmonica_total(parallel):
        b_e, b_n, b_u = hm.dipole_magnetic(
            (east, north, up),
            ([target["target_easting"]], [target["target_northing"]], [-target["depth"]]),
            tuple([m] for m in moment),
            field="b",
            parallel=parallel,
        )
        return direction[0] * b_e + direction[1] * b_n + direction[2] * b_u

    def ours():
        return dipoles.mag_anomaly(east, north, up, moment=moment, **target, **FIELD)

    def ours_one_thread():
        # the same fused kernel on one numba thread: the serial figure, through the public API
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            return ours()
        finally:
            numba.set_num_threads(threads)

    def emi():
        return dipoles.emi_response(
            east, north, up, m1=10.0, m2=30.0, axis_inclination=-30.0, axis_azimuth=70.0, **target
        )

    reference = harmonica_total(True)
    np.testing.assert_allclose(ours(), reference, rtol=1e-7, atol=1e-7 * np.abs(reference).max())
    before = load()
    results = interleaved(
        {
            "harmonica serial (b + projection)": lambda: harmonica_total(False),
            "harmonica parallel (b + projection)": lambda: harmonica_total(True),
            "cartgps mag_anomaly (fused, parallel)": ours,
            "cartgps fused kernel, one thread": ours_one_thread,
            "cartgps emi_response (parallel)": emi,
        },
        rounds,
    )
    repeats = 5 * rounds
    print(f"Forward model, one dipole, {N_POINTS:,} points (median / best of {repeats})")
    print(f"  {before} before, {load()} after; {numba.get_num_threads()} numba threads")
    for name, (median, best) in results.items():
        print(f"  {name:40s} {median * 1e3:8.2f} ms  {best * 1e3:8.2f} ms")
    ours_best = results["cartgps mag_anomaly (fused, parallel)"][1]
    serial = results["harmonica serial (b + projection)"][1]
    parallel = results["harmonica parallel (b + projection)"][1]
    fastest = min(serial, parallel)
    print("  ratios of the best times:")
    print(f"  speed-up vs harmonica serial:   {serial / ours_best:6.1f}x")
    print(f"  speed-up vs harmonica parallel: {parallel / ours_best:6.1f}x")
    print(f"  speed-up vs harmonica's faster mode: {fastest / ours_best:6.1f}x (goal >= 5x)")
    one = results["cartgps fused kernel, one thread"][1]
    print(f"  ours on one thread vs harmonica's faster mode: {fastest / one:6.1f}x")
    print(f"  ours: {N_POINTS / ours_best / 1e6:.0f} million points/s")


def patch():
    """A typical anomaly patch: 5 passes 0.5 m apart, 0.05 m samples over 4 m."""
    east, north = np.meshgrid(np.arange(-1.0, 1.01, 0.5), np.arange(-2.0, 1.96, 0.05))
    return east, north


def fit_benchmark(repeats=10):
    east, north = patch()
    rng = np.random.default_rng(1)
    emi_clean = dipoles.emi_response(
        east,
        north,
        0.4,
        target_easting=0.1,
        target_northing=0.05,
        depth=0.6,
        m1=5.0,
        m2=25.0,
        axis_inclination=-30.0,
        axis_azimuth=330.0,
    )
    emi_data = emi_clean + rng.normal(scale=0.005 * emi_clean.max(), size=emi_clean.shape)
    mag_clean = dipoles.mag_anomaly(
        east,
        north,
        0.3,
        target_easting=0.1,
        target_northing=0.05,
        depth=0.6,
        moment=(0.2, 0.5, -0.6),
        **FIELD,
    )
    mag_data = mag_clean + rng.normal(scale=0.5, size=mag_clean.shape)
    emi = timed(lambda: dipoles.fit_emi(east, north, 0.4, emi_data, n_starts=10), repeats)
    mag = timed(lambda: dipoles.fit_mag(east, north, 0.3, mag_data, n_starts=10, **FIELD), repeats)
    two = emi_clean + dipoles.emi_response(
        east,
        north,
        0.4,
        target_easting=0.4,
        target_northing=0.6,
        depth=0.7,
        m1=20.0,
        m2=80.0,
        axis_inclination=0.0,
        axis_azimuth=90.0,
    )
    two = two + rng.normal(scale=0.005 * two.max(), size=two.shape)
    multi = timed(lambda: dipoles.fit_multi("emi", east, north, 0.4, two, max_dipoles=3), 3)
    fit = dipoles.fit_emi(east, north, 0.4, emi_data, n_starts=10)
    print(f"\nFits on a {east.size}-point patch (median / best; goal well under 100 ms)")
    rows = [
        (f"fit_emi, 10 random starts ({fit.n_starts} in all)", emi),
        ("fit_mag, 10 random starts", mag),
        ("fit_multi emi, 1 to 3 dipoles", multi),
    ]
    for name, (median, best) in rows:
        print(f"  {name:38s} {median * 1e3:8.1f} ms  {best * 1e3:8.1f} ms")


if __name__ == "__main__":
    forward_benchmark()
    fit_benchmark()
