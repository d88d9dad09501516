"""The export panel writes what ``cartgps process`` writes: dig list, gaps, QC, QGIS project.

Read back with pyogrio (and the project table with sqlite3), as QGIS and a GIS would.
"""

import sqlite3

import numpy as np
import pandas as pd
import pyogrio
import pytest
import shapely
from _helpers import ROOT

import processing
from cartgps_widgets.models import WorkbenchModel
from processing.errors import SurveyError
from processing.workflow import plan_report

EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"


@pytest.fixture(scope="module")
def survey():
    return processing.read_survey(EXAMPLE, crs="EPSG:32616")


@pytest.fixture(scope="module")
def fitted(survey):
    """A workbench on the example whose dipole step fitted every EMI anomaly."""
    wb = WorkbenchModel(crs="EPSG:32616", antenna_height=1.2, footprint=0.5, min_gap_area=0.2)
    wb.loader.path = str(EXAMPLE)
    wb.shared.survey = survey
    wb.filters.method = "lpf"
    wb.gridding.spacing = 0.2
    wb.dipoles.mag_channel = ""
    wb.dipoles.run()
    return wb


@pytest.mark.slow
def test_export_writes_the_dig_list_gaps_qc_and_project(fitted, tmp_path):
    wb = fitted
    targets = wb.shared.targets
    assert targets is not None and len(targets) >= 3  # the dipole step made the dig list
    e = wb.export
    e.path = str(tmp_path / "s.gpkg")
    out = e.run()  # the QC panel has not run: the export runs it with its settings
    qc, coverage = wb.shared.qc, wb.shared.coverage
    assert qc is wb.qc.qc and coverage is wb.qc.coverage and e.error == ""
    layers = dict(pyogrio.list_layers(out))
    assert {"targets", "coverage_gaps", "dipole_fits", "fixes"} <= set(layers)
    # the dig list, as a layer and as the CSV beside it, each target at its place
    back = pyogrio.read_dataframe(out, layer="targets")
    assert list(back["target_id"]) == list(targets["target_id"])
    np.testing.assert_allclose(back.geometry.x, targets["easting_m"])
    np.testing.assert_allclose(back.geometry.y, targets["northing_m"])
    csv = pd.read_csv(tmp_path / "s_diglist.csv")
    assert e.diglist == str(tmp_path / "s_diglist.csv")
    assert list(csv["target_id"]) == list(targets["target_id"])
    assert list(csv["rank"]) == list(range(1, len(targets) + 1))
    # every number of the dig list, as the dipole step made it
    numeric = [c for c in ("easting_m", "northing_m", "depth_m", "radius_95_m") if c in csv]
    assert len(numeric) == 4
    np.testing.assert_allclose(csv[numeric], targets[numeric].astype(float))
    # the gaps: the QC panel's coverage, each polygon and area as the coverage holds them
    gaps = pyogrio.read_dataframe(out, layer="coverage_gaps")
    assert len(gaps) == len(coverage.gaps)
    np.testing.assert_allclose(sorted(gaps.geometry.area), sorted(coverage.gaps["area_m2"]))
    assert all(shapely.within(g, coverage.boundary.buffer(1e-6)) for g in gaps.geometry)
    assert (gaps["area_m2"] >= 0.2).all()  # the panel's min_gap_area
    # the QC record and the parameters: the footprint the panel was given
    meta = processing.io.read_geopackage(out).metadata
    record = {f["check"]: f for f in meta["qc"]["figures"]}
    assert record["line spacing median"]["threshold"] == 0.5
    assert record == {f["check"]: f for f in qc.record()["figures"]}
    assert meta["parameters"]["footprint_m"] == 0.5
    assert meta["parameters"]["footprint_source"] == "given"
    assert meta["parameters"]["coverage_gap_count"] == len(gaps)
    # the QGIS project embedded in the GeoPackage, naming the new layers
    with sqlite3.connect(out) as db:
        ((name, content),) = db.execute("SELECT name, content FROM qgis_projects").fetchall()
    qgs = processing.io.read_qgis_project(out, name)
    assert "coverage_gaps" in qgs and "layername=targets" in qgs and content
    assert meta["qgis_project"] == name == "s"


@pytest.mark.slow
def test_export_follows_the_correction_and_refuses_a_partial_dig_list(fitted, tmp_path):
    wb = fitted
    wb.export.path = str(tmp_path / "a.gpkg")
    wb.export.run()
    first = wb.shared.qc
    wb.filters.method = "raw"
    wb.filters.apply()  # new positions: the QC and coverage made before are not theirs
    assert wb.shared.qc is None and wb.shared.coverage is None
    wb.export.path = str(tmp_path / "b.gpkg")
    wb.export.layers = ["grids", "coverage_gaps"]  # fits of other positions left out
    wb.export.run()
    assert wb.shared.qc is not None and wb.shared.qc is not first
    assert not (tmp_path / "b_diglist.csv").exists()
    assert len(pyogrio.read_dataframe(tmp_path / "b.gpkg", layer="targets")) == 0
    # fits of one anomaly make no dig list: the export says so rather than write a part
    wb.dipoles.selection = 0
    wb.dipoles.run()
    assert wb.shared.targets is None
    wb.export.layers = ["dipole_fits", "targets"]
    wb.export.path = str(tmp_path / "c.gpkg")
    with pytest.raises(SurveyError, match="one anomaly only"):
        wb.export.run()
    assert not (tmp_path / "c.gpkg").exists()


def test_the_qc_panel_state_is_the_reports(survey, tmp_path):
    settings = tmp_path / "qc.toml"
    settings.write_text("max_speed_m_s = 0.8\n")
    wb = WorkbenchModel(qc_settings=str(settings), footprint=0.4, min_gap_area=0.3)
    wb.export.path = str(tmp_path / "s.gpkg")
    state = wb.get_state()
    assert state["qc_settings"] == str(settings) and state["boundary"] is None
    assert WorkbenchModel().get_state()["footprint"] is None  # the instrument's default
    wanted = {k: state[k] for k in ("qc_settings", "footprint", "boundary", "min_gap_area")}
    plan = plan_report(survey, **wanted)
    assert plan.qc_settings.max_speed_m_s == 0.8
    assert (plan.footprint, plan.boundary, plan.min_gap_area) == (0.4, None, 0.3)
    assert WorkbenchModel(**state).get_state() == state
    with pytest.raises(SurveyError, match="footprint"):
        wb.qc.footprint = -1.0
