"""The report takes the QC settings and coverage options of ``cartgps process``.

``qc_settings``, ``footprint``, ``boundary`` and ``min_gap_area`` mean what ``process``'s
``--qc-settings``, ``--footprint``, ``--boundary`` and ``--min-gap-area`` mean: the same
checks and messages before any work, and the QC table and coverage figure made with them.
"""

import json
import os
import subprocess
import sys

import geopandas
import pyogrio
import pytest
import shapely
from _helpers import KERNEL, ROOT, ensure_kernel

import processing
from processing.errors import SurveyError
from processing.workflow import REPORT_PARAMETERS, plan_report, report_parameters, run_report

EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"
CRS = "EPSG:32616"
DELIVERABLES = ("qc_settings", "footprint", "boundary", "min_gap_area")


@pytest.fixture(scope="module", autouse=True)
def kernel():
    ensure_kernel()
    os.environ["TQDM_DISABLE"] = "1"


@pytest.fixture(scope="module")
def survey():
    return processing.read_survey(EXAMPLE, crs=CRS)


def _boundary(survey, path, pad_east=3.0, crs=CRS):
    """The fixes' bounding box, widened east by ``pad_east`` m, written in ``crs``."""
    box = shapely.box(
        survey.easting.min(),
        survey.northing.min(),
        survey.easting.max() + pad_east,
        survey.northing.max(),
    )
    frame = geopandas.GeoDataFrame(geometry=[box], crs=CRS).to_crs(crs)
    frame.to_file(path)
    return box


def test_the_notebook_takes_the_deliverables_options():
    assert set(DELIVERABLES) <= set(report_parameters()) and set(DELIVERABLES) <= set(
        REPORT_PARAMETERS
    )
    assert all(report_parameters()[name] == "None" for name in DELIVERABLES)


def test_plan_reads_the_settings_and_keeps_the_coverage_options(survey, tmp_path):
    settings = tmp_path / "qc.toml"
    settings.write_text("max_speed_m_s = 0.2\n")
    site = tmp_path / "site.geojson"
    _boundary(survey, site, crs="EPSG:4326")
    plan = plan_report(survey, qc_settings=settings, footprint=0.4, boundary=site, min_gap_area=0.1)
    assert plan.qc_settings.max_speed_m_s == 0.2
    args = plan.process_arguments()
    assert (args["footprint"], args["boundary"], args["min_gap_area"]) == (0.4, str(site), 0.1)
    assert args["qc_settings"] is plan.qc_settings
    assert any("qc.toml" in note for note in plan.notes)
    assert any("site.geojson" in note for note in plan.notes)


def _process_message(tmp_path, *options):
    """The message ``cartgps process`` gives for the options (its rule and fix)."""
    run = subprocess.run(
        [sys.executable, "-m", "processing.cli", "process", str(EXAMPLE), "--crs", CRS]
        + ["--emi-channel", "EM61", "--out", str(tmp_path / "p.gpkg"), *options],
        capture_output=True,
        text=True,
        env={**os.environ, "TQDM_DISABLE": "1"},
    )
    assert run.returncode == 2 and not (tmp_path / "p.gpkg").exists()
    return run.stderr.strip().removeprefix("cartgps process: error: ")


BAD = [
    ({"qc_settings": "bad.toml"}, "unknown QC setting"),
    ({"qc_settings": "missing.toml"}, "cannot read the QC settings file"),
    ({"footprint": -0.5}, "footprint"),
    ({"min_gap_area": 0.0}, "min_gap_area"),
    ({"boundary": "missing.geojson"}, "no such boundary file"),
    ({"boundary": "far.geojson"}, "does not overlap"),
]


def _bad(tmp_path, options):
    (tmp_path / "bad.toml").write_text("max_sped = 1\n")
    far = shapely.box(0, 0, 10, 10)
    geopandas.GeoDataFrame(geometry=[far], crs=CRS).to_file(tmp_path / "far.geojson")
    return {k: str(tmp_path / v) if isinstance(v, str) else v for k, v in options.items()}


@pytest.mark.parametrize(("options", "match"), BAD)
def test_report_refuses_what_process_refuses_before_the_kernel(tmp_path, options, match):
    given = _bad(tmp_path, options)
    with pytest.raises(SurveyError, match=match) as caught:
        run_report(EXAMPLE, tmp_path / "out", kernel_name=KERNEL, crs=CRS, **given)
    assert str(caught.value).count("Fix:") == 1
    assert not (tmp_path / "out").exists()  # nothing written, no kernel started


@pytest.mark.slow
@pytest.mark.parametrize(("options", "match"), BAD)
def test_the_command_says_what_process_says(tmp_path, options, match):
    """`cartgps report`: one message, status 2, nothing written; the rule and fix of process."""
    given = _bad(tmp_path, options)
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in given.items()]
    run = subprocess.run(
        [sys.executable, "-m", "processing.cli", "report", str(EXAMPLE), "--crs", CRS]
        + ["--out", str(tmp_path / "cli"), "--kernel", KERNEL, *flags],
        capture_output=True,
        text=True,
        env={**os.environ, "TQDM_DISABLE": "1"},
    )
    assert run.returncode == 2 and not (tmp_path / "cli").exists()
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    said = lines[0].removeprefix("cartgps report: error: ")
    assert match in said and said == _process_message(tmp_path, *flags)


@pytest.mark.slow
def test_report_runs_with_the_deliverables_options(survey, tmp_path):
    """`cartgps report` with relative paths, as a user types them: QC and coverage follow."""
    (tmp_path / "qc.toml").write_text("max_speed_m_s = 0.2\n[max_noise]\nEM61 = 1000.0\n")
    box = _boundary(survey, tmp_path / "site.geojson", crs="EPSG:4326")
    run = subprocess.run(
        [sys.executable, "-m", "processing.cli", "report", str(EXAMPLE), "--out", "rep"]
        + ["--crs", CRS, "--antenna-height", "1.2", "--emi-channel", "EM61"]
        + ["--spacing", "0.2", "--kernel", KERNEL, "--qc-settings", "qc.toml"]
        + ["--footprint", "0.4", "--boundary", "site.geojson", "--min-gap-area", "0.1"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "TQDM_DISABLE": "1"},
    )
    assert run.returncode == 0, run.stderr
    out = tmp_path / "rep"
    summary = json.loads((out / "summary.json").read_text())
    figures = {f["check"]: f for f in summary["qc"]["figures"]}
    # the thresholds of the file: the speed objective failed, the noise one passed
    assert figures["speed median"]["threshold"] == 0.2
    assert figures["speed median"]["status"] == "fail"
    assert figures["noise EM61"]["threshold"] == 1000.0
    assert figures["noise EM61"]["status"] == "pass"
    # the footprint given is the line-spacing objective too
    assert figures["line spacing median"]["threshold"] == 0.4
    params = summary["parameters"]
    assert params["footprint_m"] == 0.4 and params["footprint_source"] == "given"
    assert params["boundary_source"] == "given" and params["min_gap_area_m2"] == 0.1
    assert params["boundary_file"] == str(tmp_path / "site.geojson")
    assert params["qc_settings"] == str(tmp_path / "qc.toml")
    # the gaps are those of the given boundary: inside it, and the 3 m strip east of the
    # swath (not in any concave hull of the track) among them
    gpkg = out / "realistic_survey.gpkg"
    gaps = pyogrio.read_dataframe(gpkg, layer="coverage_gaps")
    assert len(gaps) == params["coverage_gap_count"] >= 1
    assert all(box.buffer(0.01).contains(g) for g in gaps.geometry)
    assert gaps["area_m2"].min() >= 0.1
    east_strip = shapely.box(survey.easting.max() + 0.5, box.bounds[1], *box.bounds[2:])
    covered = sum(g.intersection(east_strip).area for g in gaps.geometry)
    assert covered >= 0.9 * east_strip.area
    back = processing.io.read_geopackage(gpkg)
    assert {f["check"]: f for f in back.metadata["qc"]["figures"]}["speed median"][
        "threshold"
    ] == 0.2
    html = (out / "survey_report.html").read_text()
    assert (
        "qc.toml" in html
        and "site.geojson" in html
        and "coverage.png" in summary["files"]["figures"]
    )
