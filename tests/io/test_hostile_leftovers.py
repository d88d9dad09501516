"""Hostile values and options left over from issue 13, section 3.

Absurd channel magnitudes, the vendor's (0, 0) no-fix marker in projected files, fixes
outside a UTM zone, the report's option checks, the GeoPackage column limit from Python,
and a mast height a method ignores. Each case is run as a user meets it: through the
``cartgps`` command (exit status 2, one message with one "Fix:", no traceback, nothing
written), or the correct result.
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pyogrio
import pytest
from _helpers import REAL, ROOT

from processing import correct, read_survey, write_geopackage
from processing.cli import main
from processing.errors import ColumnError, SurveyError
from processing.io import read_geopackage
from processing.workflow import run_report

EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"
G858 = REAL / "g858_gradiometer_grid"
G858 = G858 / "Mag_ex1.dat"


def cart_survey(n_lines=4, per_line=100, step=0.05, spacing=0.5, seed=3):
    """A serpentine cart survey on a UTM 16N site with noisy EM61 and MAG channels."""
    rng = np.random.default_rng(seed)
    along = step * np.arange(per_line)
    east = np.concatenate([along if k % 2 == 0 else along[::-1] for k in range(n_lines)])
    n = east.size
    return pd.DataFrame(
        {
            "Easting": (500000.0 + east + rng.normal(0, 0.01, n)).round(4),
            "Northing": (4100000.0 + np.repeat(spacing * np.arange(n_lines), per_line)).round(4),
            "Time": (1.7e9 + 0.1 * np.arange(n)).round(1),
            "Line": np.repeat(np.arange(n_lines) + 1, per_line),
            "EM61": rng.normal(10, 1, n).round(3),
            "MAG": rng.normal(50000, 1, n).round(2),
        }
    )


def refused(capsys, argv, *words):
    """Run the command: exit 2, one message with one Fix, no traceback, nothing written."""
    out = Path(argv[argv.index("--out") + 1])
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err
    messages = [line for line in err.splitlines() if "error:" in line]
    assert len(messages) == 1, err
    assert err.count("Fix:") == 1 and "Fix:" in messages[0], err
    for word in words:
        assert word in messages[0], messages[0]
    assert not out.exists()
    assert not [p for p in out.parent.iterdir() if p.suffix in (".gpkg", ".tif", ".qml")]
    return messages[0]


def accepted(capsys, argv):
    """Run the command: exit 0, no traceback; return its stdout."""
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert "Traceback" not in captured.err
    return captured.out


EMI = ["--emi-channel", "EM61"]
MAG = ["--mag-channel", "MAG", "--field-inclination", "65", "--field-declination", "2"]


# ------------------------------------------------------------- 1. magnitudes no reading has


@pytest.mark.parametrize("channel,options", [("EM61", EMI), ("MAG", MAG)])
@pytest.mark.parametrize("value", ["1e300", "-1e300", "1.70141e38", "-1e32", "1e30"])
def test_a_channel_value_no_reading_can_have_is_refused(tmp_path, capsys, channel, options, value):
    # 1e300 overflowed the noise and data errors; 1.70141e38 (a grid blank) and -1e32 (a
    # dummy) are what loggers and converters write for "no value"
    frame = cart_survey()
    frame[channel] = frame[channel].astype(object)
    frame.loc[50, channel] = value
    path = tmp_path / "huge.csv"
    frame.to_csv(path, index=False)
    argv = ["process", path, *options, "--spacing", "0.25", "--out", tmp_path / "out.gpkg"]
    message = refused(capsys, argv, "line 52", f"column '{channel}'", "1e30")
    assert "blank" in message


@pytest.mark.parametrize("column", ["Time", "Roll", "Heading"])
def test_a_time_or_attitude_no_instrument_gives_is_refused(tmp_path, capsys, column):
    frame = cart_survey()
    frame["Roll"], frame["Pitch"], frame["Heading"] = 1.0, 0.5, 90.0
    frame[column] = frame[column].astype(object)
    frame.loc[7, column] = "1e300"
    path = tmp_path / "huge.csv"
    frame.to_csv(path, index=False)
    argv = ["correct", path, "--antenna-height", "1.2", "--out", tmp_path / "out.gpkg"]
    refused(capsys, argv, "line 9", f"column '{column}'", "1e30")


def test_a_carried_column_with_a_dummy_is_refused_by_correct_too(tmp_path, capsys):
    frame = cart_survey()
    frame["Conductivity"] = 12.5
    frame.loc[3, "Conductivity"] = -1e32
    path = tmp_path / "dummy.csv"
    frame.to_csv(path, index=False)
    argv = ["correct", path, "--method", "lpf", "--out", tmp_path / "out.gpkg"]
    refused(capsys, argv, "line 5", "column 'Conductivity'")


@pytest.mark.parametrize("value", [1e12, -1e12, 9.9e29])
def test_large_but_legal_channel_values_run_without_overflow(tmp_path, capsys, value):
    # warnings are errors in the tests: no overflow may arise anywhere in the pipeline
    frame = cart_survey()
    frame.loc[50, "EM61"] = value
    frame.loc[250, "MAG"] = value
    path = tmp_path / "large.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    accepted(capsys, ["process", path, *EMI, *MAG, "--spacing", "0.25", "--out", out])
    fixes = pyogrio.read_dataframe(out, layer="fixes")
    assert fixes.loc[50, "EM61"] == value and fixes.loc[250, "MAG"] == value  # carried intact
    assert np.isfinite(fixes["easting"]).all()


# ------------------------------------------------ 2. the (0, 0) marker and fixes off the zone


def with_origin_markers(frame, rows):
    frame = frame.copy()
    frame.loc[rows, ["Easting", "Northing"]] = 0.0
    return frame


@pytest.mark.parametrize("crs", [["--crs", "EPSG:32616"], []])
def test_projected_rows_at_the_origin_are_flagged(tmp_path, capsys, crs):
    rows = [10, 11, 12, 200, 399]  # a run of three, one alone, the last row
    frame = with_origin_markers(cart_survey(), rows)
    path = tmp_path / "zeros.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    accepted(capsys, ["correct", path, *crs, "--method", "lpf", "--out", out])
    fixes = pyogrio.read_dataframe(out, layer="fixes")
    assert len(fixes) == len(frame)  # kept, flagged
    assert np.flatnonzero(~fixes["has_fix"].to_numpy(bool)).tolist() == rows
    assert set(fixes.loc[rows, "fix_problem"]) == {"position (0, 0)"}
    assert (fixes.drop(index=rows)["fix_problem"] == "").all()
    assert (fixes.loc[rows, ["easting_raw", "northing_raw"]] == 0.0).all().all()
    assert fixes.loc[rows, "easting"].isna().all()
    # nothing at the origin pulls the corrected track
    good = fixes["has_fix"].to_numpy(bool)
    assert np.abs(fixes.loc[good, "easting"] - 500000.0).max() < 10.0


def test_a_real_local_grid_through_its_origin_keeps_every_fix(tmp_path):
    # the real G-858 grid, its origin moved onto the first reading of its line X = 0
    real = pd.read_csv(G858, encoding="utf-8-sig")
    line0 = np.flatnonzero(real["X"].to_numpy() == 0.0)
    start = line0[np.argmin(real["Y"].to_numpy()[line0])]
    real["Y"] = (real["Y"] - real["Y"].iloc[start]).round(3)
    assert (real.loc[start, ["X", "Y"]] == 0.0).all()
    path = tmp_path / "grid_at_origin.csv"
    real.to_csv(path, index=False)
    survey = read_survey(path)
    assert survey.has_fix.all()
    assert "fix_problem" not in survey.table
    # the same grid with two readings whose fix was lost, written as (0, 0) mid-survey
    lost = [6000, 6001]
    real.loc[lost, ["X", "Y"]] = 0.0
    real.to_csv(path, index=False)
    survey = read_survey(path)
    assert np.flatnonzero(~survey.has_fix).tolist() == lost
    assert survey.table["fix_problem"].iloc[lost].tolist() == ["position (0, 0)"] * 2
    assert survey.has_fix[start]  # the grid's own origin is still a fix


def test_latitude_longitude_at_the_origin_say_why_too(tmp_path):
    path = tmp_path / "geo.csv"
    path.write_text("Lat,Lon,EM61\n37.0,-87.0,1\n0,0,2\n37.00001,-87.0,3\n37.00002,-87.0,4\n")
    survey = read_survey(path)
    assert survey.has_fix.tolist() == [True, False, True, True]
    assert survey.table["fix_problem"].tolist() == ["", "position (0, 0)", "", ""]


def test_fixes_outside_the_utm_zone_are_flagged_when_most_are_inside(tmp_path, capsys):
    frame = cart_survey()
    frame.loc[20, "Easting"] = 50000.0  # 50 km: west of any zone's data
    frame.loc[80, "Northing"] = 9.9e6  # north of 84 degrees N
    frame.loc[81, "Easting"] = 950000.0
    path = tmp_path / "strays.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    accepted(capsys, ["correct", path, "--crs", "EPSG:32616", "--method", "lpf", "--out", out])
    fixes = pyogrio.read_dataframe(out, layer="fixes")
    assert len(fixes) == len(frame)
    assert np.flatnonzero(~fixes["has_fix"].to_numpy(bool)).tolist() == [20, 80, 81]
    assert set(fixes.loc[[20, 80, 81], "fix_problem"]) == {"outside UTM zone 16N"}
    assert fixes.loc[20, "easting_raw"] == 50000.0 and fixes.loc[80, "northing_raw"] == 9.9e6
    good = fixes["has_fix"].to_numpy(bool)
    assert np.abs(fixes.loc[good, "northing"] - 4100000.75).max() < 5.0


# --------------------------------------------------- 3. the report's checks are _validation's


@pytest.mark.parametrize(
    "params,words",
    [
        ({"emi_height": 2e6}, ("--emi-height", "0 to 3 m")),
        ({"antenna_height": 5e5}, ("--antenna-height", "0 to 5 m")),
        ({"spacing": 2e6}, ("--spacing", "not smaller than the survey")),
    ],
)
def test_the_report_gives_the_commands_message_for_absurd_lengths(tmp_path, params, words):
    # the report had its own rule (any length under 1e6 m), saying "must be >= 0" of 2e6
    with pytest.raises(SurveyError) as caught:
        run_report(EXAMPLE, tmp_path / "out", crs="EPSG:32616", **params)
    message = str(caught.value)
    for word in words:
        assert word in message, message
    assert message.count("Fix:") == 1
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------- 4. the column limit from Python


def test_write_geopackage_refuses_a_too_wide_survey_before_writing(tmp_path):
    path = tmp_path / "cart.csv"
    cart_survey().to_csv(path, index=False)
    survey = read_survey(path)
    correction = correct(survey, "raw")
    wide = pd.DataFrame(np.zeros((len(survey), 2100)), columns=[f"c{i}" for i in range(2100)])
    survey.table = pd.concat([survey.table, wide], axis=1)  # columns added by a Python user
    out = tmp_path / "wide.gpkg"
    with pytest.raises(ColumnError, match="at most 2000") as caught:
        write_geopackage(out, survey, correction)
    assert str(caught.value).count("Fix:") == 1
    assert list(tmp_path.iterdir()) == [path]  # nothing written, no partial left


# --------------------------------------------- 5. a mast height the method does not use


@pytest.mark.parametrize("method", ["raw", "lpf", "linear-predictive", "hmm"])
def test_a_mast_height_the_method_ignores_is_said(tmp_path, capsys, method):
    path = tmp_path / "cart.csv"
    cart_survey().to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    argv = ["correct", path, "--method", method, "--antenna-height", "1.2", "--out", out]
    summary = accepted(capsys, argv)
    said = f"method {method} does not use --antenna-height"
    assert f"tilt not corrected ({said})" in summary, summary
    params = read_geopackage(out).metadata["parameters"]
    assert params["tilt_source"] == "none" and params["tilt_reason"] == said
