"""process_survey's lag refined on the fitted dipoles, checked against the injected truth.

Sign convention: docs/conventions.md ("Time"); a late receiver has lag > 0.
"""

import numpy as np
import pytest

from processing.simulation import DEFAULT_TARGETS, Terrain, inject_latency, realistic_survey
from processing.workflow import process_survey

# The surveys of tests/workflow/test_lag_refine.py (noisy 3 cm fixes, slopes both ways, a
# 1.2 m mast), on which the herringbone of peaks missed a 0.25 s lag by 0.05-0.08 s from
# the logged fixes: 601, 602 and 607.
SEEDS = (601, 602, 607)
LAG = 0.25
TERRAIN = Terrain(grade_across=0.04, grade_along=0.02, undulation=0.03)


def simulated(seed):
    return realistic_survey(
        seed=seed,
        targets=DEFAULT_TARGETS,
        sigma2=1e-3,
        antenna_height=1.2,
        terrain=TERRAIN,
        elevation_sigma2=0.0,
    )


def processed(survey):
    return process_survey(
        survey,
        emi_channel="EM61",
        mag_channel="MAG",
        field_inclination=65.0,
        field_declination=2.0,
        antenna_height=1.2,
    )


@pytest.mark.slow
def test_the_fits_place_the_lag_closer_than_the_peaks():
    fits, peaks = [], []
    for seed in SEEDS:
        p = processed(inject_latency(simulated(seed), LAG).to_survey()).parameters
        assert p["latency_source"] == "estimated", p.get("latency_reason")
        low, high = p["latency_interval_s"]
        assert low <= p["latency_s"] <= high
        fits.append(p["latency_s"] - LAG)
        peaks.append(p["latency_herringbone_s"] - LAG)
        if p["latency_fit_refinements"]:
            assert p["latency_method"] == "dipole fits" and p["latency_fit_reason"] is None
    fits, peaks = np.abs(fits), np.abs(peaks)
    assert fits.max() <= 0.015, (fits, peaks)
    assert np.sqrt(np.mean(fits**2)) < 0.5 * np.sqrt(np.mean(peaks**2)), (fits, peaks)


@pytest.mark.slow
def test_without_latency_the_fits_leave_no_lag_of_note():
    for seed in SEEDS[:2]:
        p = processed(simulated(seed).to_survey()).parameters
        applied = p["latency_s"] or 0.0
        assert abs(applied) <= 0.01, p
        assert p["latency_source"] in ("none", "estimated")
        assert "latency_fit_residual_s" in p and "latency_herringbone_s" in p
