"""The report runs on any survey: channels guessed from their names, sensor parameters unset.

The papermill runs use only the documented minimum parameters (``survey_path``, ``crs``,
``out_dir``) on surveys that are not the example's: channels renamed as other loggers name
them, and no channel at all.
"""

import json
import os
import subprocess
import sys

import nbformat
import pandas as pd
import pytest
from _helpers import KERNEL, ROOT, ensure_kernel

import processing
from cartgps_widgets.models import DipolesModel, WorkbenchState
from processing.anomalies import guess_channels
from processing.workflow import AUTO, plan_report, run_report

EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"
RENAMED = {"EM61": "EM_ch1 [mV]", "MAG": "TF_nT"}


def _example_copy(tmp_path, name, *, rename=None, drop=()):
    """The example survey with its channels renamed or dropped, every other cell as text."""
    frame = pd.read_csv(EXAMPLE, dtype=str, keep_default_na=False)
    frame = frame.drop(columns=list(drop)).rename(columns=rename or {})
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return path


def _errors(path):
    book = nbformat.read(path, as_version=4)
    return [
        output
        for cell in book.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
        if output.get("output_type") == "error"
    ]


# ---- guessing the channels from their names ---------------------------------------------


@pytest.mark.parametrize(
    ("names", "emi", "mag"),
    [
        (["EM61", "MAG"], "EM61", "MAG"),
        (["EM_ch1 [mV]", "TF_nT"], "EM_ch1 [mV]", "TF_nT"),
        (["Ch1 (mV)", "Mag1", "Mag2"], "Ch1 (mV)", "Mag1"),
        (["TMI"], None, "TMI"),
        (["EMI", "Total_Field"], "EMI", "Total_Field"),
        # the Geonics EM61-MK2 reader's time gates; the logger's bookkeeping is no sensor
        (["gate1", "gate2", "gate3", "gate4", "range_flags", "counter_ms", "hdop"], "gate1", None),
        # a Geometrics G-858 gradiometer export: readings, and a gradient that is no total field
        (["TOP_RDG", "BOTTOM_RDG", "VRT_GRAD"], None, "TOP_RDG"),
        (["Mag_grad", "MAG2"], None, "MAG2"),
        # substrings are not words: Temperature and Item hold no "EM", Count no "nT"
        (["Temperature", "Item", "Count", "EM61", "MAG"], "EM61", "MAG"),
        (["quality", "satellites", "hdop", "geoid_separation"], None, None),
        (["conductivity", "inphase"], None, None),  # an EM31 conductivity meter
        (["EM61 (nT)"], "EM61 (nT)", None),  # one column never fills both
        ([], None, None),
    ],
)
def test_guess_channels(names, emi, mag):
    assert guess_channels(names) == (emi, mag)


def test_panels_guess_as_the_report_does(tmp_path):
    path = tmp_path / "s.csv"
    rows = [f"{i * 0.1},{(i % 7) * 0.1},20.5,{i},{i % 3},{50000 + i}" for i in range(50)]
    path.write_text("easting,northing,Temperature,Count,EM61,MAG\n" + "\n".join(rows) + "\n")
    survey = processing.read_survey(path)
    model = DipolesModel(WorkbenchState(survey=survey))
    assert (model.emi_channel, model.mag_channel) == ("EM61", "MAG")
    plan = plan_report(survey)
    assert (plan.emi_channel, plan.grid_only) == ("EM61", ("MAG",))


# ---- the plan: what the report will process, and the sentences saying so ---------------


@pytest.fixture(scope="module")
def renamed_survey(tmp_path_factory):
    path = _example_copy(tmp_path_factory.mktemp("renamed"), "renamed.csv", rename=RENAMED)
    return processing.read_survey(path, crs="EPSG:32616")


def test_plan_guesses_and_skips_the_magnetic_fit_without_the_field(renamed_survey):
    plan = plan_report(renamed_survey)
    assert plan.emi_channel == "EM_ch1 [mV]" and plan.mag_channel is None
    assert plan.grid_only == ("TF_nT",)
    assert (plan.emi_height, plan.mag_height) == (0.4, 0.3)  # process_survey's defaults
    text = " ".join(plan.notes)
    assert "TF_nT" in text and "field_inclination" in text and "not fitted" in text


def test_plan_with_the_field_fits_both(renamed_survey):
    plan = plan_report(renamed_survey, field_inclination=65.0, field_declination=2.0)
    assert (plan.emi_channel, plan.mag_channel, plan.grid_only) == ("EM_ch1 [mV]", "TF_nT", ())
    kwargs = plan.process_arguments()
    assert kwargs["emi_channel"] == "EM_ch1 [mV]" and kwargs["field_inclination"] == 65.0


def test_plan_unset_parameters_take_documented_defaults(renamed_survey):
    plan = plan_report(
        renamed_survey,
        method=None,
        emi_height=None,
        mag_height=None,
        spacing=None,
        field_inclination=65.0,
        field_declination=2.0,
    )
    assert (plan.method, plan.emi_height, plan.mag_height, plan.spacing) == ("auto", 0.4, 0.3, 0.1)
    text = " ".join(plan.notes)
    assert "0.4 m" in text and "0.3 m" in text


def test_plan_none_means_not_processed(renamed_survey):
    plan = plan_report(renamed_survey, emi_channel=None, mag_channel=None)
    assert (plan.emi_channel, plan.mag_channel, plan.grid_only) == (None, None, ())
    assert any("positions and motion only" in note for note in plan.notes)
    named = plan_report(renamed_survey, emi_channel="TF_nT", mag_channel=AUTO)
    assert named.emi_channel == "TF_nT" and named.grid_only == ()  # never one column twice


def test_plan_without_channels(tmp_path):
    path = _example_copy(tmp_path, "bare.csv", drop=("EM61", "MAG"))
    plan = plan_report(processing.read_survey(path))
    assert (plan.emi_channel, plan.mag_channel, plan.grid_only) == (None, None, ())
    assert any("no EMI or magnetic channel" in note for note in plan.notes)


# ---- papermill on the documented minimum --------------------------------------------------


@pytest.mark.slow
def test_report_minimum_parameters_on_renamed_channels(tmp_path):
    ensure_kernel()
    survey = _example_copy(tmp_path, "other_logger.csv", rename=RENAMED)
    out = tmp_path / "report"
    html = run_report(survey, out, kernel_name=KERNEL, crs="EPSG:32616")
    assert html == out / "survey_report.html" and html.stat().st_size > 10_000
    assert not _errors(out / "survey_report.ipynb")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"]["emi_channel"] == "EM_ch1 [mV]"
    assert summary["parameters"]["mag_channel"] is None  # no field direction: not fitted
    assert summary["fits"] and {f["channel"] for f in summary["fits"]} == {"EM_ch1 [mV]"}
    figures = summary["files"]["figures"]
    assert {"tracks.png", "segmentation.png"} <= set(figures)
    assert sum(name.startswith("grid_") for name in figures) == 2  # TF_nT gridded, not fitted
    assert all((out / name).is_file() for name in figures)
    assert (out / "other_logger.gpkg").is_file()
    text = html.read_text()
    assert "data:image/png;base64" in text and "read_survey(" not in text
    assert "TF_nT" in text and "not fitted" in text


def test_report_minimum_parameters_without_channels(tmp_path):
    ensure_kernel()
    survey = _example_copy(tmp_path, "positions_only.csv", drop=("EM61", "MAG"))
    out = tmp_path / "report"
    html = run_report(survey, out, kernel_name=KERNEL, crs="EPSG:32616")
    assert html.is_file() and not _errors(out / "survey_report.ipynb")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fits"] == [] and summary["anomalies"] == 0
    # the positions' field QC is drawn and recorded even without a channel
    # the positions' own figures: no grid, picks or fits; the coverage of the track
    expected = {"tracks.png", "segmentation.png", "qc_spacing.png", "coverage.png"}
    assert set(summary["files"]["figures"]) == expected
    assert summary["segments"]  # the motion is reported
    back = processing.io.read_geopackage(out / "positions_only.gpkg")
    assert back.metadata["qc"] == summary["qc"]
    assert "Field QC" in html.read_text()
    assert len(back.correction.easting) == len(pd.read_csv(survey))
    assert "positions and motion only" in html.read_text()


# ---- bad input: one message, exit 2, nothing left behind ----------------------------------


def test_report_on_an_empty_file(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "processing.cli", "report", str(empty), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("cartgps report: error: ") and str(empty) in lines[0]
    assert "empty" in lines[0] and lines[0].count("Fix:") == 1
    assert done.stdout == ""
    assert not out.exists()  # no notebook, no folder
    assert empty.read_bytes() == b""


def test_cli_report_without_channels(tmp_path):
    ensure_kernel()
    survey = _example_copy(tmp_path, "bare.csv", drop=("EM61", "MAG"))
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "processing.cli", "report", str(survey), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
        env={**os.environ, "TQDM_DISABLE": "1"},
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"report: {out / 'survey_report.html'}"
    assert "positions and motion only" in (out / "survey_report.html").read_text()


def test_report_takes_auto_channels_explicitly(tmp_path):
    ensure_kernel()
    survey = _example_copy(tmp_path, "bare.csv", drop=("EM61", "MAG"))
    out = tmp_path / "report"
    html = run_report(survey, out, kernel_name=KERNEL, emi_channel=AUTO, mag_channel=AUTO)
    assert html.is_file() and "positions and motion only" in html.read_text()
