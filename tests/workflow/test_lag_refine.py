"""The estimated lag refined on the corrected track, checked against the injected truth.

Sign convention: docs/conventions.md ("Time"); a late receiver has lag > 0.
"""

import numpy as np
import pytest

from processing.simulation import DEFAULT_TARGETS, Terrain, inject_latency, realistic_survey
from processing.workflow import correct_with_latency

# Noisy fixes (3 cm per axis), slopes both ways (tilt on a 1.2 m mast), lag 0.25 s.
# Seeds 601-604, 606, 607 were the first tried; on 601, 602 and 607 the estimate from the
# logged fixes misses by 0.05-0.08 s (605 and 608 give no estimate at all, and are left
# out: nothing to refine).
SEEDS = (601, 602, 603, 604, 606, 607)
LAG = 0.25
TERRAIN = Terrain(grade_across=0.04, grade_along=0.02, undulation=0.03)


def late_survey(seed):
    sim = realistic_survey(
        seed=seed,
        targets=DEFAULT_TARGETS,
        sigma2=1e-3,
        antenna_height=1.2,
        terrain=TERRAIN,
        elevation_sigma2=0.0,
    )
    return inject_latency(sim, LAG).to_survey()


@pytest.mark.slow
def test_refined_lag_is_within_0_03_s_of_the_truth_on_noisy_surveys():
    errors, first = [], []
    for seed in SEEDS:
        _, p = correct_with_latency(late_survey(seed), "auto", ("EM61", "MAG"), antenna_height=1.2)
        assert p["latency_source"] == "estimated", p.get("latency_reason")
        assert p["latency_refined"] and p["latency_estimated_on"] == "corrected track"
        assert p["latency_refinements"] == 1
        # the total is the first estimate plus the residual seen on the corrected track
        total = p["latency_first_estimate_s"] + p["latency_residual_s"]
        assert p["latency_s"] == pytest.approx(total)
        low, high = p["latency_interval_s"]
        assert low <= p["latency_s"] <= high
        errors.append(p["latency_s"] - LAG)
        first.append(p["latency_first_estimate_s"] - LAG)
    errors, first = np.abs(errors), np.abs(first)
    assert errors.max() <= 0.03, errors
    assert np.sqrt(np.mean(errors**2)) < 0.6 * np.sqrt(np.mean(first**2))


def test_refine_zero_applies_the_first_estimate():
    survey = late_survey(601)
    _, p = correct_with_latency(survey, "auto", ("EM61", "MAG"), antenna_height=1.2, refine=0)
    assert p["latency_estimated_on"] == "logged track" and p["latency_refinements"] == 0
    assert "latency_residual_s" not in p
