"""process_survey's lag refined on the fitted dipoles, checked against the injected truth.

Sign convention: docs/conventions.md ("Time"); a late receiver has lag > 0.
"""

import numpy as np
import pytest

from processing.simulation import BuriedTarget, Terrain, inject_latency, realistic_survey
from processing.workflow import process_survey

# Inclined targets at azimuths oblique to the passes, moments along their axes: their
# peaks drift along track in a curve from pass to pass, which the herringbone of peaks
# reads as lag. Noisy fixes (3 cm), slopes both ways, a 1.2 m mast. Seeds chosen before
# the test was first run.
TARGETS = (
    BuriedTarget(3.0, 1.2, 0.5, 6.0, 30.0, 45.0, 30.0, 0.5),
    BuriedTarget(7.0, 2.9, 0.6, 4.0, 24.0, 60.0, 120.0, 0.8),
    BuriedTarget(10.0, 1.7, 0.4, 8.0, 40.0, -30.0, 75.0, 0.3),
    BuriedTarget(5.0, 4.4, 0.7, 5.0, 35.0, 30.0, 150.0, 1.0),
)
SEEDS = (611, 612, 613)
LAG = 0.2
TERRAIN = Terrain(grade_across=0.04, grade_along=0.02, undulation=0.03)


def simulated(seed):
    return realistic_survey(
        seed=seed,
        targets=TARGETS,
        n_passes=10,
        pass_length=12.0,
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
            # re-timed by the fits' lag: the last fits saw no lag left worth a re-fit
            assert p["latency_method"] == "dipole fits"
            assert "stopped" not in (p["latency_fit_reason"] or "")
    fits, peaks = np.abs(fits), np.abs(peaks)
    # the tolerance; the fits can take up part of a lag (a static field fitted to
    # passes at different places across track), so one left small stays
    assert fits.max() <= 0.03, (fits, peaks)
    assert np.sqrt(np.mean(fits**2)) < np.sqrt(np.mean(peaks**2)), (fits, peaks)


@pytest.mark.slow
def test_without_latency_the_fits_leave_no_lag_of_note():
    for seed in SEEDS[:2]:
        p = processed(simulated(seed).to_survey()).parameters
        applied = p["latency_s"] or 0.0
        assert abs(applied) <= 0.01, p
        assert p["latency_source"] in ("none", "estimated")
        assert "latency_fit_residual_s" in p and "latency_herringbone_s" in p
