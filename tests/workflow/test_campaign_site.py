"""A campaign over one site: one boundary polygon, the QC settings and the footprint of process.

Three simulated surveys driven side by side, a site polygon that reaches 3 m past the last
of them: the strip nobody drove is the site's gap (the index's ``coverage_gaps``), and no
survey counts the others' ground as its own gap.
"""

import json
import os
import subprocess
import sys

import geopandas
import pyogrio
import pytest
import shapely

from processing import SurveyError
from processing.io import read_geopackage, read_provenance
from processing.simulation import realistic_survey
from processing.workflow import INDEX_NAME, process_campaign

CRS = "EPSG:32616"
ORIGINS = (500000.0, 500003.0, 500006.0)  # each survey ~2.75 m wide, west of its origin
NORTH = 4400000.0


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """Three surveys in a folder, and the site polygon (GeoJSON in WGS 84) as a shapely box."""
    folder = tmp_path_factory.mktemp("site")
    east, north = [], []
    for k, origin in enumerate(ORIGINS, start=1):
        sim = realistic_survey(sigma2=1e-6, seed=k, origin=(origin, NORTH), azimuth=0.0)
        sim.data.to_csv(folder / f"day_{k}.csv", index=False)
        east.extend(sim.data.easting)
        north.extend(sim.data.northing)
    box = shapely.box(min(east) + 0.3, min(north) + 0.3, max(east) + 3.0, max(north) - 0.3)
    geopandas.GeoDataFrame(geometry=[box], crs=CRS).to_crs("EPSG:4326").to_file(
        folder / "site.geojson"
    )
    return folder, box, max(east)


def _run(args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "processing.cli", "process", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**os.environ, "TQDM_DISABLE": "1"},
    )


@pytest.mark.slow
def test_a_campaign_takes_the_site_boundary_qc_settings_and_footprint(site, tmp_path):
    folder, box, last_east = site
    (tmp_path / "qc.toml").write_text("max_speed_m_s = 0.3\n")
    run = _run(
        [str(folder), "--crs", CRS, "--out", str(tmp_path / "out"), "--boundary"]
        + [str(folder / "site.geojson"), "--qc-settings", str(tmp_path / "qc.toml")]
        + ["--footprint", "0.5", "--min-gap-area", "0.2"]
    )
    assert run.returncode == 0, run.stderr
    assert "site " in run.stdout and "% covered" in run.stdout
    out = tmp_path / "out"
    for k in (1, 2, 3):
        back = read_geopackage(out / f"day_{k}.gpkg")
        params = back.metadata["parameters"]
        assert params["footprint_m"] == 0.5 and params["footprint_source"] == "given"
        assert params["boundary_source"] == "concave hull of the track within the site boundary"
        assert params["qc_settings"]["max_speed_m_s"] == 0.3
        qc = {f["check"]: f for f in back.metadata["qc"]["figures"]}
        assert qc["speed median"]["threshold"] == 0.3 and qc["speed median"]["status"] == "fail"
        assert qc["line spacing median"]["threshold"] == 0.5  # the footprint given
        # this survey's gaps: inside the site, none in the others' ground or the strip
        gaps = pyogrio.read_dataframe(out / f"day_{k}.gpkg", layer="coverage_gaps")
        own = shapely.box(ORIGINS[k - 1] - 3.0, box.bounds[1], ORIGINS[k - 1] + 0.3, box.bounds[3])
        assert all(box.buffer(1e-6).contains(g) and own.contains(g) for g in gaps.geometry)
    # the site's gaps after every survey: the index's layer, styled, the strip among them
    index = out / INDEX_NAME
    assert dict(pyogrio.list_layers(index))["coverage_gaps"] == "Polygon"
    site_gaps = pyogrio.read_dataframe(index, layer="coverage_gaps")
    assert site_gaps.crs.to_epsg() == 32616 and (site_gaps["area_m2"] > 0.2).all()
    strip = shapely.box(last_east + 0.5, *box.bounds[1:])  # past the last swath's half-width
    assert sum(g.intersection(strip).area for g in site_gaps.geometry) >= 0.95 * strip.area
    assert all(box.buffer(1e-6).contains(g) for g in site_gaps.geometry)
    record = json.loads(read_provenance(index)["site_coverage"])
    assert record["site_gap_count"] == len(site_gaps)
    # independent: the site's area less the gaps' (over the minimum size) bounds the covered
    covered = record["site_covered_area_m2"]
    assert record["site_area_m2"] == pytest.approx(box.area, rel=1e-6)
    assert covered <= box.area - site_gaps["area_m2"].sum() + 1e-6
    assert record["site_coverage_fraction"] == pytest.approx(covered / box.area)
    import sqlite3

    with sqlite3.connect(index) as db:
        styled = db.execute("SELECT f_table_name FROM layer_styles").fetchall()
    assert styled == [("coverage_gaps",)]


def test_a_survey_outside_the_site_fails_alone(site, tmp_path):
    folder, box, _ = site
    far = realistic_survey(sigma2=1e-6, seed=9, origin=(500200.0, NORTH), azimuth=0.0)
    far.data.to_csv(tmp_path / "far.csv", index=False)
    campaign = process_campaign(
        [folder / "day_1.csv", tmp_path / "far.csv"],
        tmp_path / "out",
        crs=CRS,
        boundary=folder / "site.geojson",
        progress=False,
        scheduler="sync",
    )
    errors = campaign.summary.set_index("survey")["error"]
    assert errors[str(folder / "day_1.csv")] == ""
    assert "does not overlap" in errors[str(tmp_path / "far.csv")]
    assert campaign.parameters["site_coverage"]["site_gap_count"] == len(campaign.site_gaps)
    with pytest.raises(SurveyError, match="no such boundary file"):
        process_campaign([folder], tmp_path / "o2", boundary=tmp_path / "none.geojson")
    assert not (tmp_path / "o2").exists()
