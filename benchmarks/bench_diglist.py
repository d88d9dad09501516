"""How often the dig list's ``radius_95`` holds the true target, on fresh held-out-like surveys.

For each set-up and seed a survey is simulated (:func:`held_out.no_imu_survey`'s terrain,
targets and layout, each seed its own), processed as ``cartgps process`` does, and each
true target is matched to its nearest listed target (rows of ``status`` "listed" only:
``low confidence`` rows are not dug). The table gives, per set-up, the share of true
targets within that row's ``radius_95_m`` (the position-error model propagated through
the fit) and within ``radius_95_fit_m`` (the fits' own covariance, no position error
beyond the per-reading data errors), the median ``radius_95_m``, the listed targets per
true one, the low-confidence rows per true one (not counted), and the share of true
targets with a listed row within 0.5 m (none dropped). A well-calibrated radius holds
about 95 %.

Run: ``.venv/bin/python benchmarks/bench_diglist.py [--seeds 1201,1202,1203]`` (minutes).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_targets import FIELD, held_out_targets  # noqa: E402
from held_out import random_terrain  # noqa: E402

from processing.simulation import inject_latency, realistic_survey  # noqa: E402
from processing.workflow import process_survey  # noqa: E402

#: name: (GPS heights noisy, mast height given, seconds between fixes, lag injected (s))
SETUPS = {
    "noisy heights, mast given": (True, True, 0.1, 0.0),
    "exact heights, mast estimated": (False, False, 0.1, 0.0),
    "1 m/s, 0.08 s lag, mast given": (False, True, 0.05, 0.08),
    "noisy heights, mast not given": (True, None, 0.1, 0.0),
}


def survey(seed, noisy, interval, lag, sigma2=1e-4):
    """A fresh survey: its own terrain, azimuth, origin and targets."""
    rng = np.random.default_rng(seed + 9100)
    options = {"elevation_sigma2": 4 * sigma2, "elevation_wander": (0.02, 120.0)} if noisy else {}
    if not noisy:
        options["elevation_sigma2"] = 0.0
    sim = realistic_survey(
        sigma2=sigma2,
        seed=seed,
        targets=held_out_targets(rng),
        n_passes=12,
        pass_length=12.0,
        azimuth=float(rng.uniform(0, 360)),
        origin=(400000.0 + 37 * seed, 5200000.0 + 11 * seed),
        field=FIELD,
        antenna_height=1.2,
        terrain=random_terrain(rng),
        sample_interval=interval,
        **options,
    )
    return inject_latency(sim, lag) if lag else sim


def score(sim, targets):
    """Per true target: distance to the nearest listed target and that row's radii.

    Only rows of ``status`` "listed" count; ``low confidence`` rows are not dug.
    """
    if "status" in targets:
        targets = targets[targets["status"] == "listed"]
    rows = []
    for t in sim.targets.itertuples():
        d = np.hypot(targets.easting_m - t.target_easting, targets.northing_m - t.target_northing)
        i = int(np.argmin(d.to_numpy())) if len(d) else None
        rows.append(
            {
                "distance": float(d.iloc[i]) if i is not None else np.inf,
                "radius_95": float(targets.radius_95_m.iloc[i]) if i is not None else 0.0,
                "radius_fit": float(targets.radius_95_fit_m.iloc[i]) if i is not None else 0.0,
            }
        )
    return pd.DataFrame(rows)


def main(seeds):
    """Run every set-up on every seed and print the table."""
    summary = []
    for name, (noisy, mast, interval, lag) in SETUPS.items():
        scores, radii, listed, low, true = [], [], 0, 0, 0
        for seed in seeds:
            sim = survey(seed, noisy, interval, lag)
            start = time.perf_counter()
            result = process_survey(
                sim.to_survey(),
                emi_channel="EM61",
                mag_channel="MAG",
                field_inclination=FIELD[0],
                field_declination=FIELD[1],
                antenna_height=1.2 if mast else None,
            )
            s = score(sim, result.targets)
            scores.append(s)
            radii.extend(result.targets.radius_95_m[result.targets["status"] == "listed"])
            listed += int((result.targets["status"] == "listed").sum())
            low += int((result.targets["status"] != "listed").sum())
            true += len(sim.targets)
            print(
                f"{name} seed {seed}: {np.mean(s.distance <= s.radius_95):.0%} within radius_95, "
                f"{np.mean(s.distance <= s.radius_fit):.0%} within the fit's radius "
                f"({time.perf_counter() - start:.0f} s)",
                flush=True,
            )
        s = pd.concat(scores)
        summary.append(
            {
                "set-up": name,
                "true targets": len(s),
                "within radius_95": f"{np.mean(s.distance <= s.radius_95):.1%}",
                "within fit-only radius": f"{np.mean(s.distance <= s.radius_fit):.1%}",
                "median radius_95 (m)": f"{np.nanmedian(radii):.3f}",
                "listed per true": f"{listed / true:.2f}",
                "low confidence per true": f"{low / true:.2f}",
                "true with a listed row within 0.5 m": f"{np.mean(s.distance <= 0.5):.1%}",
            }
        )
    table = pd.DataFrame(summary)
    print("| " + " | ".join(table.columns) + " |")
    print("|" + " --- |" * len(table.columns))
    for row in table.itertuples(index=False):
        print("| " + " | ".join(str(v) for v in row) + " |")
    return table


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1201,1202,1203")
    main([int(s) for s in parser.parse_args().seeds.split(",")])
