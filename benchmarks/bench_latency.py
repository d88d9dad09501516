"""Receiver latency estimated from the herringbone, against the lag injected.

Run: ``.venv/bin/python benchmarks/bench_latency.py``

A sweep of true lags (0, 0.1, 0.15, 0.2, 0.3 s) injected
(:func:`processing.simulation.inject_latency`) into realistic surveys with the example
targets, on seeds the tests do not use, in three set-ups: the default cart (0.5 m/s,
10 Hz, passes 0.5 m apart), a fast cart (1 m/s, 20 Hz) and passes 0.6 m apart with noisy
GPS heights. :func:`processing.positioning.estimate_lag` sees the EM61 and MAG channels.
Each row prints the true lag, the estimate, its 95 % interval, whether the interval holds
the truth, and the error; the summary gives the error's RMS and the share within 0.03 s.
No timing, no assertion: it measures accuracy.
"""

import numpy as np
import pandas as pd

from processing.positioning import estimate_lag
from processing.simulation import DEFAULT_TARGETS, Terrain, inject_latency, realistic_survey

LAGS = (0.0, 0.1, 0.15, 0.2, 0.3)
SEEDS = (501, 502, 503, 504)
SETUPS = {
    "default cart": {},
    "fast cart": dict(sample_interval=0.05, terrain=Terrain(grade_along=0.02)),
    "passes 0.6 m, noisy heights": dict(pass_spacing=0.6, elevation_sigma2=4e-4),
}


def main():
    rows = []
    for setup, options in SETUPS.items():
        for seed in SEEDS:
            sim = realistic_survey(seed=seed, targets=DEFAULT_TARGETS, **options)
            for lag in LAGS:
                data = inject_latency(sim, lag).data
                est = estimate_lag(
                    data["time"],
                    data["easting"],
                    data["northing"],
                    {"EM61": data["EM61"], "MAG": data["MAG"]},
                )
                low, high = est.interval_s
                rows.append(
                    {
                        "setup": setup,
                        "seed": seed,
                        "true_lag_s": lag,
                        "estimated_s": round(est.lag_s, 3),
                        "interval_s": f"[{low:.3f}, {high:.3f}]",
                        "covers": bool(low <= lag <= high),
                        "error_s": round(est.lag_s - lag, 3),
                        "method": est.method,
                        "anomalies": est.n_anomalies,
                        "reason": est.reason or "",
                    }
                )
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 160, "display.max_rows", 200):
        print(table.drop(columns="reason").to_string(index=False))
        summary = table.groupby("setup").agg(
            rms_error_s=("error_s", lambda e: float(np.sqrt(np.nanmean(np.square(e))))),
            max_abs_error_s=("error_s", lambda e: float(np.nanmax(np.abs(e)))),
            within_0_03_s=("error_s", lambda e: float(np.mean(np.abs(e) <= 0.03))),
            interval_covers=("covers", "mean"),
            not_estimated=("reason", lambda r: int((r != "").sum())),
        )
        print()
        print(summary.round(3).to_string())


if __name__ == "__main__":
    main()
