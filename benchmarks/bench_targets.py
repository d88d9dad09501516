"""Issue 5's acceptance measure on held-out-like surveys, as a script (it takes minutes).

Scores the fraction of true targets with an EMI fit and a magnetometer fit within
0.25 m horizontally and 0.15 m in depth (per channel, and both for one target), on
simulated cart surveys with 10 targets (3 close pairs), several seeds and GPS noise
levels, and times each survey.

Run: ``.venv/bin/python benchmarks/bench_targets.py``
"""

import time

import numpy as np
import pandas as pd

from processing.simulation import BuriedTarget, realistic_survey
from processing.workflow import process_survey

FIELD = (65.0, 2.0)


def held_out_targets(rng, *, n_targets=10, n_pairs=3, n_passes=12, pass_length=12.0):
    """Random UXO-like targets: ``n_pairs`` pairs 0.6-1.0 m apart, the rest >= 1.5 m apart.

    Depths 0.3-1.0 m; m1 3-10, m2 = m1 x (2..10) clipped to 10-100 mV·m⁶ (the
    report's Table 1 ranges); any axis; moments 0.05-1 A·m².
    """
    across_max = (n_passes - 1) * 0.5
    pos = []

    def free(a, c, least):
        return all(np.hypot(a - pa, c - pc) >= least for pa, pc in pos)

    def inside(a, c):
        return 1.0 <= a <= pass_length - 1.0 and 0.25 <= c <= across_max - 0.25

    while len(pos) < 2 * n_pairs:
        a, c = rng.uniform(1.0, pass_length - 1.0), rng.uniform(0.25, across_max - 0.25)
        d, ang = rng.uniform(0.6, 1.0), rng.uniform(0, 2 * np.pi)
        a2, c2 = a + d * np.cos(ang), c + d * np.sin(ang)
        if inside(a2, c2) and free(a, c, 1.5) and free(a2, c2, 1.5):
            pos += [(a, c), (a2, c2)]
    while len(pos) < n_targets:
        a, c = rng.uniform(1.0, pass_length - 1.0), rng.uniform(0.25, across_max - 0.25)
        if free(a, c, 1.5):
            pos.append((a, c))
    return [random_item(rng, a, c) for a, c in pos]


def random_item(rng, along, across):
    """A UXO-like item at (``along``, ``across``): the report's Table 1 polarisabilities.

    Depth 0.3-1.0 m; m1 3-10, m2 = m1 x (2..10) clipped to 10-100 mV·m⁶; any axis;
    moment 0.05-1 A·m².
    """
    m1 = rng.uniform(3.0, 10.0)
    m2 = float(np.clip(m1 * rng.uniform(2.0, 10.0), 10.0, 100.0))
    # below the horizontal, uniform over the sphere (θ from the vertical, minus 90°)
    axis_inclination = float(np.degrees(np.arccos(rng.uniform(-1, 1)))) - 90.0
    return BuriedTarget(
        float(along),
        float(across),
        float(rng.uniform(0.3, 1.0)),
        float(m1),
        m2,
        axis_inclination,
        360.0 - float(rng.uniform(0, 360)),  # clockwise from the pass direction
        float(rng.uniform(0.05, 1.0)),
    )


def held_out_survey(seed, sigma2, *, n_passes=12, pass_length=12.0, n_targets=10):
    """A cart survey like the held-out ones: random layout, azimuth and origin."""
    rng = np.random.default_rng(seed + 1000)
    targets = held_out_targets(rng, n_targets=n_targets, n_passes=n_passes, pass_length=pass_length)
    return realistic_survey(
        sigma2=sigma2,
        seed=seed,
        targets=targets,
        n_passes=n_passes,
        pass_length=pass_length,
        azimuth=float(rng.uniform(0, 360)),
        origin=(500000.0 + 100 * seed, 4400000.0 + 50 * seed),
        field=FIELD,
    )


def hits(result, truth, kind, horizontal=0.25, vertical=0.15):
    """Per true target: whether some fit of ``kind`` is within the tolerances."""
    fits = result.fits
    fits = fits[fits.kind == kind] if len(fits) else fits
    out = []
    for t in truth.itertuples():
        if len(fits) == 0:
            out.append(False)
            continue
        dh = np.hypot(
            fits.target_easting - t.target_easting, fits.target_northing - t.target_northing
        )
        dz = np.abs(fits.depth - t.depth)
        out.append(bool(((dh <= horizontal) & (dz <= vertical)).any()))
    return np.array(out)


def run(sim, **options):
    """:func:`process_survey` of a simulated survey (or its Survey) with both channels.

    ``options`` are passed on.
    """
    survey = sim.to_survey() if hasattr(sim, "to_survey") else sim
    return process_survey(
        survey,
        emi_channel="EM61",
        emi_height=0.4,
        mag_channel="MAG",
        mag_height=0.3,
        field_inclination=FIELD[0],
        field_declination=FIELD[1],
        **options,
    )


def main():
    """Score and time every survey, then print the means."""
    rows = []
    # seeds 11-18 were seen while process_survey was developed, so only 19-30 measure how it
    # does on surveys it has never met; both are printed so the gap between them shows
    noise = (1e-6, 1e-4, 1e-3, 1e-5)
    for seed, sigma2 in zip(range(11, 31), noise * 5, strict=True):
        sim = held_out_survey(seed, sigma2)
        t0 = time.perf_counter()
        result = run(sim)
        emi, mag = hits(result, sim.targets, "emi"), hits(result, sim.targets, "mag")
        rows.append(
            {
                "seed": seed,
                "sigma2": sigma2,
                "emi": emi.mean(),
                "mag": mag.mean(),
                "both": (emi & mag).mean(),
                "seconds": time.perf_counter() - t0,
            }
        )
        print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    print(table.to_string(index=False))
    parts = (("seen 11-18", table[:8]), ("held out 19-30", table[8:]))
    for label, part in (*parts, ("all", table)):
        print(
            f"{label}: EMI {part.emi.mean():.2f}, mag {part.mag.mean():.2f}, "
            f"both {part.both.mean():.2f} (goal 0.80)"
        )


if __name__ == "__main__":
    main()
