"""Sensor offsets in process_survey and ``cartgps process --sensor-offset CHANNEL=FWD,LEFT``.

The simulator's channels read at sensors placed off the ground point along the true
heading (``realistic_survey(sensor_offsets=...)``); processing is told (or not) where they
are. Sign conventions: docs/conventions.md ("Axes"): forward along the heading, left 90°
anticlockwise of it.
"""

import json
import sqlite3
import subprocess
import sys

import numpy as np
import pytest
from _helpers import FIELD

from processing.io import write_geopackage
from processing.simulation import (
    DEFAULT_TARGETS,
    BuriedTarget,
    Terrain,
    inject_latency,
    realistic_survey,
)
from processing.workflow import process_survey

CARTGPS = [sys.executable, "-m", "processing.cli"]
# Three well-separated targets over eight passes 6 m long: depths 0.45-0.6 m, axes
# horizontal to 60°, strong enough for both channels. (Denser layouts bring the EMI fits'
# own misses into play, which are not this test's subject.)
TARGETS = (
    BuriedTarget(1.6, 0.9, 0.5, 10.0, 40.0, 0.0, 270.0, 0.5),
    BuriedTarget(4.4, 1.1, 0.6, 10.0, 50.0, 30.0, 0.0, 0.8),
    BuriedTarget(2.9, 2.6, 0.45, 6.0, 30.0, 60.0, 90.0, 0.4),
)
FIELD_DIRECTION = (FIELD["field_inclination"], FIELD["field_declination"])
# A walking cart at 1.25 m/s (0.05 m steps at 25 Hz): a 0.5 m forward offset is then what
# a 0.4 s lag would do, inside the lag search (±0.5 s). Level ground (no mast tilt to
# correct), an azimuth the other tests do not use, and a far UTM origin.
LAYOUT = dict(
    n_passes=8,
    pass_length=6.0,
    sample_interval=0.04,
    azimuth=125.0,
    origin=(431000.0, 4412000.0),
    terrain=Terrain(grade_along=0.0, grade_across=0.0, undulation=0.0, bumps=()),
    targets=TARGETS,
    field=FIELD_DIRECTION,
)
HORIZONTAL, VERTICAL = 0.25, 0.15


def simulate(offsets, seed, lag=None):
    sim = realistic_survey(seed=seed, sensor_offsets=offsets, **LAYOUT)
    return sim if lag is None else inject_latency(sim, lag)


def process(sim, offsets=None, **options):
    return process_survey(
        sim.to_survey(),
        emi_channel="EM61",
        mag_channel="MAG",
        **FIELD,
        sensor_offsets=offsets,
        **options,
    )


def misses(result, targets, kind):
    """Per true target: horizontal and depth error (m) of the nearest fit of ``kind``."""
    fits = result.fits[result.fits.kind == kind]
    out = []
    for t in targets.itertuples():
        dh = np.hypot(
            fits.target_easting - t.target_easting, fits.target_northing - t.target_northing
        )
        best = int(np.argmin(dh.to_numpy()))
        out.append((float(dh.iloc[best]), abs(float(fits.depth.iloc[best]) - t.depth)))
    return np.array(out)


def within(miss):
    return (miss[:, 0] <= HORIZONTAL) & (miss[:, 1] <= VERTICAL)


CASES = {
    "forward": ({"EM61": (0.5, 0.0)}, 31),
    "lateral": ({"EM61": (0.0, 0.4)}, 32),
    "two channels": ({"EM61": (0.45, -0.2), "MAG": (-0.35, 0.25)}, 33),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    offsets, seed = CASES[request.param]
    sim = simulate(offsets, seed)
    return request.param, offsets, sim, process(sim, offsets), process(sim)


@pytest.mark.slow
def test_targets_fitted_where_the_offset_sensors_saw_them(case):
    name, offsets, sim, told, untold = case
    for channel, kind in (("EM61", "emi"), ("MAG", "mag")):
        if channel not in offsets:
            continue
        size = float(np.hypot(*offsets[channel]))
        good, bad = misses(told, sim.targets, kind), misses(untold, sim.targets, kind)
        # told where the sensor was: every target within the acceptance tolerance
        assert within(good).all(), (name, channel, good.round(3))
        # not told: the fits miss (the passes disagree by twice the offset; since the BIC
        # counts the residual's effective size, one dipole between the passes is fitted
        # more often than one per pass, so the miss is a third of the offset or more)
        assert np.median(bad[:, 0]) > 0.3 * size, (name, channel, bad.round(3))
        assert np.median(good[:, 0]) < 0.1 * np.median(bad[:, 0]), (name, good, bad)


@pytest.mark.slow
def test_offsets_are_recorded_per_channel(case, tmp_path):
    name, offsets, sim, told, untold = case
    record = told.parameters["sensor_offsets"]
    for channel in ("EM61", "MAG"):
        forward, left = offsets.get(channel, (0.0, 0.0))
        assert record[channel] == {"forward": forward, "left": left}
    assert told.parameters["sensor_heading_source"] == "travel direction"
    assert untold.parameters["sensor_heading_source"] is None
    assert untold.parameters["sensor_offsets"]["EM61"] == {"forward": 0.0, "left": 0.0}
    survey = sim.to_survey()
    out = write_geopackage(
        tmp_path / "offsets.gpkg",
        survey,
        told.correction,
        told.grids,
        told.fits,
        anomalies=told.anomalies,
        parameters={"command": "process", **told.parameters},
    )
    with sqlite3.connect(out) as db:
        (text,) = db.execute(
            "SELECT value FROM cartgps_provenance WHERE key = 'parameters'"
        ).fetchone()
    assert json.loads(text)["sensor_offsets"] == record


# The lag tests line up the herringbone of the DEFAULT_TARGETS (as tests/workflow/
# test_process_lag.py does), on the layout above's fast cart and on test_process_lag's cross
# slope at the default 0.5 m/s, other seeds.
FAST = {**LAYOUT, "targets": DEFAULT_TARGETS, "n_passes": 6, "pass_length": 5.0}
SLOPE = dict(terrain=Terrain(grade_across=0.015, undulation=0.01), targets=DEFAULT_TARGETS)


@pytest.mark.slow
def test_a_forward_offset_does_not_pass_for_a_lag():
    """No latency: the 0.5 m offset (0.4 s at 1.25 m/s) must not be estimated as a lag."""
    offsets = {"EM61": (0.5, 0.0)}
    survey = realistic_survey(seed=35, sensor_offsets=offsets, **FAST).to_survey()
    told = process_survey(survey, emi_channel="EM61", sensor_offsets=offsets, method="raw")
    p = told.parameters
    assert p["latency_source"] == "none" and p["latency_s"] is None, p
    low, high = p["latency_interval_s"]
    assert low <= 0.0 <= high and abs(p["latency_estimate_s"]) < 0.05, p
    # told nothing, the same channel shows the offset as a lag of about 0.5 / 1.25 s
    blind = process_survey(survey, emi_channel="EM61", method="raw")
    assert blind.parameters["latency_source"] == "estimated"
    assert blind.parameters["latency_s"] == pytest.approx(0.4, abs=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("lag, seed", [(0.2, 304), (0.27, 305)])
def test_with_offsets_the_lag_is_still_estimated(lag, seed):
    """Two channels, two offsets, a late receiver: the lag within 0.03 s of the truth."""
    offsets = {"EM61": (0.5, 0.0), "MAG": (-0.3, 0.1)}
    late = inject_latency(realistic_survey(seed=seed, sensor_offsets=offsets, **SLOPE), lag)
    result = process(late, offsets, method="raw")
    p = result.parameters
    assert p["latency_source"] == "estimated", p
    assert abs(p["latency_s"] - lag) <= 0.03, p


# ---- the command ---------------------------------------------------------------------------


def run(*args):
    return subprocess.run([*CARTGPS, *map(str, args)], capture_output=True, text=True)


@pytest.fixture(scope="module")
def survey_csv(tmp_path_factory):
    folder = tmp_path_factory.mktemp("offset_csv")
    path = folder / "s.csv"
    sim = realistic_survey(seed=37, sensor_offsets={"EM61": (0.4, 0.0)}, **LAYOUT)
    sim.data.to_csv(path, index=False)
    return path


@pytest.mark.parametrize(
    "values, words",
    [
        (["EM99=0.5,0"], ["--sensor-offset", "EM99", "not processed", "Fix:"]),
        (["EM61=0.5"], ["--sensor-offset", "two numbers", "Fix:"]),
        (["EM61=a,b"], ["--sensor-offset", "two numbers", "Fix:"]),
        (["EM61=0.5,0,1"], ["--sensor-offset", "two numbers", "Fix:"]),
        (["EM61=nan,0"], ["--sensor-offset", "not finite", "Fix:"]),
        (["EM61=inf,0"], ["--sensor-offset", "not finite", "Fix:"]),
        (["EM61=50,0"], ["--sensor-offset", "5 m", "Fix:"]),
        (["EM61 0.5,0"], ["--sensor-offset", "CHANNEL=FWD,LEFT", "Fix:"]),
        (["EM61=0.5,0", "EM61=0.2,0"], ["--sensor-offset", "twice", "Fix:"]),
    ],
)
def test_bad_sensor_offset_is_status_2_one_line_and_no_output(survey_csv, tmp_path, values, words):
    out = tmp_path / "bad.gpkg"
    options = [part for value in values for part in ("--sensor-offset", value)]
    result = run("process", survey_csv, "--emi-channel", "EM61", *options, "--out", out)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert all(w in lines[0] for w in words), lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_bad_sensor_offset_in_python_names_the_option():
    from processing.errors import SurveyError

    sim = realistic_survey(seed=38, **LAYOUT)
    with pytest.raises(SurveyError, match=r"--sensor-offset \(sensor_offsets\).*'MAG'.*Fix:"):
        process_survey(sim.to_survey(), emi_channel="EM61", sensor_offsets={"MAG": (0.1, 0.0)})


@pytest.mark.slow
def test_process_command_applies_and_records_the_offset(survey_csv, tmp_path):
    out = tmp_path / "ok.gpkg"
    result = run(
        "process",
        survey_csv,
        "--emi-channel",
        "EM61",
        "--sensor-offset",
        "EM61=0.4,0",
        "--method",
        "raw",
        "--out",
        out,
    )
    assert result.returncode == 0, result.stderr
    with sqlite3.connect(out) as db:
        (text,) = db.execute(
            "SELECT value FROM cartgps_provenance WHERE key = 'parameters'"
        ).fetchone()
    params = json.loads(text)
    assert params["sensor_offsets"] == {"EM61": {"forward": 0.4, "left": 0.0}}
    assert params["sensor_heading_source"] == "travel direction"


def test_process_help_documents_the_sensor_offset():
    result = run("process", "--help")
    assert result.returncode == 0
    text = " ".join(result.stdout.split())
    assert "--sensor-offset CHANNEL=FWD,LEFT" in text and "forward" in text and "left" in text
