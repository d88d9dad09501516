"""``--boundary`` files (any CRS), hostile ones refused, and the ``coverage_gaps`` layer.

Every test here fails on the code before coverage existed (no ``--boundary``, no
``read_boundary``, no ``coverage_gaps`` layer).
"""

import json
import subprocess
import sys

import geopandas
import numpy as np
import pyogrio
import pytest
import shapely

from processing.anomalies import survey_coverage
from processing.io import read_boundary
from processing.simulation import BuriedTarget, realistic_survey

CARTGPS = [sys.executable, "-m", "processing.cli"]
CRS = "EPSG:32616"
ORIGIN = (500000.0, 4400000.0)


def run(*args):
    return subprocess.run([*CARTGPS, *map(str, args)], capture_output=True, text=True)


def _survey(seed=5):
    target = BuriedTarget(3.0, 1.0, 0.5, 6.0, 30.0, 0.0, 0.0, 0.3)
    return realistic_survey(seed=seed, origin=ORIGIN, detours=(), pass_length=8.0, targets=[target])


def _site(sim, pad=1.0):
    """A rectangle around the true track, ``pad`` metres wide of it."""
    e, n = sim.truth["true_easting"], sim.truth["true_northing"]
    return shapely.box(e.min() - pad, n.min() - pad, e.max() + pad, n.max() + pad)


def test_a_boundary_in_wgs84_is_reprojected_to_the_survey_crs(tmp_path):
    sim = _survey()
    site = _site(sim).segmentize(0.2)  # dense, so the reprojected edges stay straight
    geographic = geopandas.GeoDataFrame(geometry=[site], crs=CRS).to_crs("EPSG:4326")
    path = tmp_path / "site.geojson"
    geographic.to_file(path)
    assert json.loads(path.read_text())["features"][0]["geometry"]["type"] == "Polygon"
    back = read_boundary(path, CRS)
    assert back.symmetric_difference(site).area < 1e-3 * site.area
    east, north = sim.truth["true_easting"].to_numpy(), sim.truth["true_northing"].to_numpy()
    line = sim.data["line"].to_numpy()
    given = survey_coverage(east, north, footprint=0.5, labels=[line], boundary=back)
    direct = survey_coverage(east, north, footprint=0.5, labels=[line], boundary=site)
    assert given.fraction == pytest.approx(direct.fraction, abs=1e-3)
    # independently: the swath inside the rectangle over the rectangle's area
    assert given.fraction == pytest.approx(direct.covered.area / site.area, rel=1e-3)
    # the 1 m margin around the track is one gap ringing the site
    assert len(given.gaps) >= 1


@pytest.mark.slow
def test_process_writes_the_gaps_layer_with_a_given_boundary(tmp_path):
    sim = _survey()
    csv = tmp_path / "survey.csv"
    sim.data.to_csv(csv, index=False)
    site = tmp_path / "site.gpkg"
    geopandas.GeoDataFrame(geometry=[_site(sim)], crs=CRS).to_file(site, driver="GPKG")
    out = tmp_path / "out.gpkg"
    result = run("process", csv, "--crs", CRS, "--emi-channel", "EM61", "--boundary", site,
                 "--footprint", "0.5", "--out", out)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "covered with a 0.5 m footprint (given)" in result.stdout
    gaps = pyogrio.read_dataframe(out, layer="coverage_gaps")
    assert gaps.crs.to_epsg() == 32616
    assert {"gap_id", "area_m2", "width_m"} <= set(gaps.columns)
    assert (gaps.geometry.geom_type == "Polygon").all() and len(gaps) >= 1
    assert np.allclose(gaps.geometry.area, gaps["area_m2"], rtol=1e-9)
    import sqlite3

    with sqlite3.connect(out) as db:
        styled = db.execute(
            "SELECT styleQML FROM layer_styles WHERE f_table_name = 'coverage_gaps'"
        ).fetchall()
        (text,) = db.execute(
            "SELECT value FROM cartgps_provenance WHERE key = 'parameters'"
        ).fetchone()
    assert len(styled) == 1 and "b_diagonal" in styled[0][0]
    params = json.loads(text)
    assert params["footprint_source"] == "given" and params["boundary_source"] == "given"
    assert params["coverage_gap_count"] == len(gaps)
    assert 0 < params["coverage_fraction"] < 1


def _points_file(path):
    geopandas.GeoDataFrame(geometry=[shapely.Point(ORIGIN)], crs=CRS).to_file(path)
    return path


def _far_polygon(path):
    far = shapely.box(ORIGIN[0] + 5e3, ORIGIN[1], ORIGIN[0] + 5e3 + 10, ORIGIN[1] + 10)
    geopandas.GeoDataFrame(geometry=[far], crs=CRS).to_file(path)
    return path


def _garbage(path):
    path.write_bytes(b"\x00\x01not a vector file" * 20)
    return path


def _no_crs(path):
    square = shapely.box(*ORIGIN, ORIGIN[0] + 9, ORIGIN[1] + 9)
    # a shapefile without its .prj: written through pyogrio's raw writer, which names no CRS
    pyogrio.write_dataframe(
        geopandas.GeoDataFrame(geometry=[square], crs=CRS), path, driver="ESRI Shapefile"
    )
    path.with_suffix(".prj").unlink()
    return path


@pytest.mark.parametrize(
    "make, name, words",
    [
        (_points_file, "points.geojson", "holds no polygon"),
        (_far_polygon, "far.geojson", "does not overlap"),
        (_garbage, "garbage.gpkg", "not a vector file"),
        (_no_crs, "nocrs.shp", "names no CRS"),
        (lambda p: p, "missing.gpkg", "no such boundary file"),
    ],
)
def test_hostile_boundary_files_exit_2_and_write_nothing(tmp_path, make, name, words):
    csv = tmp_path / "survey.csv"
    _survey().data.to_csv(csv, index=False)
    boundary = make(tmp_path / name)
    out = tmp_path / "out.gpkg"
    result = run("process", csv, "--crs", CRS, "--emi-channel", "EM61", "--boundary", boundary,
                 "--out", out)  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert words in result.stderr and name in result.stderr and "Fix:" in result.stderr
    assert "Traceback" not in result.stderr
    assert not out.exists()
