"""The GeoPackage in a real client: Debian's QGIS 3.22 LTR (python3-qgis), offscreen."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pyogrio
import pytest
from _helpers import ROOT

from processing import read_survey, write_geopackage
from processing.anomalies import NODATA
from processing.io import PROJECT_LAYER_ORDER, VECTOR_LAYERS, read_geopackage
from processing.simulation import BuriedTarget, realistic_survey

CHECK = ROOT / "tests" / "qgis" / "check_geopackage.py"
TARGETS = (
    BuriedTarget(2.0, 0.75, 0.6, 10.0, 40.0, 0.0, 270.0, 0.5),
    BuriedTarget(4.5, 1.75, 0.5, 8.0, 30.0, -45.0, 0.0, 0.4),
)


@pytest.fixture(scope="module")
def processed(tmp_path_factory):
    """A simulated survey in EPSG:32616 run through `cartgps process` as a user would."""
    folder = tmp_path_factory.mktemp("qgis")
    sim = realistic_survey(
        sigma2=1e-5, seed=11, azimuth=40.0, origin=(500300.0, 4400800.0), targets=TARGETS
    )
    src = folder / "survey.csv"
    sim.data.to_csv(src, index=False)
    out = folder / "survey.gpkg"
    args = [
        sys.executable,
        "-m",
        "processing.cli",
        "process",
        str(src),
        "--crs",
        "EPSG:32616",
        "--emi-channel",
        "EM61",
        "--emi-height",
        "0.4",
        "--mag-channel",
        "MAG",
        "--mag-height",
        "0.3",
        "--field-inclination",
        "65",
        "--field-declination",
        "2",
        "--spacing",
        "0.1",
        "--out",
        str(out),
    ]
    run = subprocess.run(
        args, capture_output=True, text=True, env={**os.environ, "TQDM_DISABLE": "1"}
    )
    assert run.returncode == 0, run.stderr
    return out, src, sim


def qgis_report(out, artifacts, cogs=()):
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    png = artifacts / "qgis_render.png"
    run = subprocess.run(
        ["/usr/bin/python3", str(CHECK), str(out), str(png), *map(str, cogs)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    # QGIS's stderr may only carry Qt's note about XDG_RUNTIME_DIR, never a warning
    noise = [line for line in run.stderr.splitlines() if line and "XDG_RUNTIME_DIR" not in line]
    return json.loads(run.stdout), noise, png


def test_opens_in_qgis_322_styled_without_warnings(processed, artifacts):
    out, _, sim = processed
    cogs = sorted(out.parent.glob("survey_grid_*.tif"))
    assert [c.name for c in cogs] == ["survey_grid_em61.tif", "survey_grid_mag.tif"]
    report, noise, png = qgis_report(out, artifacts, cogs)
    assert report["qgis"].startswith("3.22")
    assert noise == [] and report["messages"] == []
    layers = report["layers"]
    assert set(VECTOR_LAYERS) <= set(layers)
    counts = {"fixes": len(sim.data), "track_raw": 6, "track_corrected": 6}
    for name in VECTOR_LAYERS:
        info = layers[name]
        assert info["valid"] and info["crs"] == "EPSG:32616", (name, info)
        assert name in info["db_styles"], name  # the default style came from layer_styles
        if name in counts:
            assert info["features"] == counts[name], name
    assert layers["fixes"]["renderer"] == "categorizedSymbol"
    assert layers["fixes"]["renderer_attribute"] == "motion_state"
    assert layers["segments"]["renderer_attribute"] == "kind"
    assert layers["dipole_fits"]["labels"] is True
    # the dig list: one labelled point per target, labelled with its id and rank
    assert layers["targets"]["labels"] is True and layers["targets"]["features"] >= 2
    assert {'"target_id"', '"rank"'} <= set(layers["targets"]["label_expression"].split(" "))
    assert layers["dipole_fits"]["features"] >= 2 and layers["segments"]["features"] > 6
    # the coverage gaps: valid, in the survey CRS, hatched by their default style (the
    # simulated detour around an obstacle leaves one)
    gaps = layers["coverage_gaps"]
    assert gaps["valid"] and gaps["crs"] == "EPSG:32616", gaps
    assert "coverage_gaps" in gaps["db_styles"] and gaps["symbol_style"] == "b_diagonal"
    assert gaps["features"] >= 1
    for table, info in report["rasters"].items():
        assert info["valid"] and info["crs"] == "EPSG:32616", table
        assert info["has_nodata"] and info["nodata"] == NODATA
    assert set(report["rasters"]) == {"grid_em61", "grid_mag"}
    for info in report["cogs"].values():
        assert info["valid"] and info["renderer"] == "singlebandpseudocolor"  # the .qml sidecar
    assert report["rendered"] and png.stat().st_size > 10_000


def test_round_trip_gives_back_every_attribute(processed):
    out, src, _ = processed
    back = read_geopackage(out)
    original = read_survey(src, crs="EPSG:32616")
    pd.testing.assert_frame_equal(back.survey.table, original.table, check_dtype=False)
    np.testing.assert_array_equal(back.survey.has_fix, original.has_fix)
    np.testing.assert_allclose(back.survey.easting, original.easting)
    assert back.survey.crs.to_epsg() == 32616
    fixes = pyogrio.read_dataframe(out, layer="fixes")
    np.testing.assert_allclose(back.correction.easting, fixes["easting"])
    assert list(back.correction.motion_state) == list(fixes["motion_state"])
    assert back.correction.method == back.metadata["parameters"]["method"]
    assert back.metadata["input_sha256"] and back.metadata["cartgps_version"]
    assert set(back.grids) == {"EM61", "MAG"}
    assert back.grids["EM61"].values.shape[0] > 10
    assert np.isnan(back.grids["EM61"].values).any()  # masked cells come back as NaN
    fits = pyogrio.read_dataframe(out, layer="dipole_fits", read_geometry=False)
    pd.testing.assert_frame_equal(back.fits, fits)
    assert {"depth", "depth_sd", "misfit", "coherence", "kind", "channel"} <= set(back.fits)


def test_reexport_of_a_read_geopackage_is_identical(processed, tmp_path):
    out, _, _ = processed
    back = read_geopackage(out)
    again = write_geopackage(
        tmp_path / "again.gpkg",
        back.survey,
        back.correction,
        back.grids,
        back.fits,
        anomalies=back.anomalies,
    )
    a = pyogrio.read_dataframe(out, layer="fixes")
    b = pyogrio.read_dataframe(again, layer="fixes")
    pd.testing.assert_frame_equal(a, b)


def test_grids_in_qgis_match_what_was_gridded(processed):
    import rasterio

    out, _, _ = processed
    back = read_geopackage(out)
    with rasterio.open(out.parent / "survey_grid_em61.tif") as cog:
        values = cog.read(1)
        assert cog.nodata == NODATA and cog.crs.to_epsg() == 32616
    grid = back.grids["EM61"]
    np.testing.assert_allclose(
        np.where(values == NODATA, np.nan, values), grid.values, rtol=1e-6, equal_nan=True
    )


PROJECT_CHECK = ROOT / "tests" / "qgis" / "check_project.py"


def check_project(gpkg, name, png):
    """tests/qgis/check_project.py in the Debian QGIS: open the project ``name`` embedded in
    ``gpkg``, check and render it to ``png``; the finished run (its report on stdout)."""
    run = subprocess.run(
        ["/usr/bin/python3", str(PROJECT_CHECK), str(gpkg), name, str(png)],
        capture_output=True,
        text=True,
        env={**os.environ, "QT_QPA_PLATFORM": "offscreen"},
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    return run


def test_embedded_project_opens_every_layer_styled_and_the_grids_in_colour(
    processed, artifacts, tmp_path
):
    """`Project > Open From > GeoPackage` in QGIS 3.22: the project of a moved copy of the file."""
    import xml.etree.ElementTree as ET

    out, _, sim = processed
    # a copy in another folder: the project's layers must be the copy's own tables
    moved = tmp_path / "elsewhere" / out.name
    moved.parent.mkdir()
    shutil.copy(out, moved)
    png = artifacts / "qgis_project_render.png"
    run = check_project(moved, "survey", png)
    noise = [line for line in run.stderr.splitlines() if line and "XDG_RUNTIME_DIR" not in line]
    report = json.loads(run.stdout)
    assert report["qgis"].startswith("3.22") and report["read"]
    assert noise == [] and report["messages"] == []
    assert read_geopackage(out).metadata["qgis_project"] == "survey"
    grids = ["grid_em61", "grid_mag"]
    vectors = (*VECTOR_LAYERS, "coverage_gaps")  # the gaps layer: process writes it too
    assert report["order"] == [t for t in PROJECT_LAYER_ORDER if t in vectors] + grids
    assert report["visible"] == report["order"][:-1]  # opaque grids: the first one shown
    assert report["crs"] == "EPSG:32616" and report["title"].startswith("survey: ")
    layers = report["layers"]
    for name, info in layers.items():
        assert info["valid"] and info["crs"] == "EPSG:32616", (name, info)
        assert str(moved) in info["source"], info["source"]
    for name in vectors:
        assert layers[name]["same_as_layer_styles"], name  # the layer_styles default, as is
    assert layers["dipole_fits"]["labels"] is True
    assert layers["fixes"]["renderer_attribute"] == "motion_state"
    assert layers["fixes"]["features"] == len(sim.data)
    view = report["view"]
    for table in grids:
        info = layers[table]
        assert info["renderer"] == "singlebandpseudocolor" and info["nodata"] == NODATA
        # the ramp of the COG's .qml sidecar
        qml = ET.parse(out.parent / f"survey_{table}.qml").find(".//colorrampshader")
        lo, hi, stops = info["ramp"]
        assert lo == pytest.approx(float(qml.get("minimumValue")))
        assert hi == pytest.approx(float(qml.get("maximumValue")))
        assert stops == len(qml.findall("item")) and hi > lo
        # in colour; QGIS opens the same table grey without the project
        assert info["hues"] >= 8, info
        assert info["renderer_without_project"] == "singlebandgray"
        assert info["hues_without_project"] == 0
        box = info["extent"]  # the initial view shows the whole survey
        assert view[0] <= box[0] and view[1] <= box[1] and view[2] >= box[2] and view[3] >= box[3]
    assert report["rendered"] and report["hues"] >= 8 and png.stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.rglob("*.aux.xml")) == []


# the QGIS 3.22 message for drawing any layer in a CRS with no geodetic datum (reproduced with
# a memory layer of the engineering CRS, no cartgps file involved): QGIS's, not the file's
RENDER_ENGINEERING = (
    "Cannot create transform between  and : No coordinate operations are available between "
    "these two reference systems"
)


@pytest.fixture(scope="module")
def local_grid(tmp_path_factory):
    """A survey in a local site grid (metres, no CRS named) run through `cartgps process`."""
    folder = tmp_path_factory.mktemp("qgis_local")
    sim = realistic_survey(
        sigma2=1e-5, seed=11, azimuth=40.0, origin=(100.0, 200.0), targets=TARGETS, crs=None
    )
    src = folder / "site.csv"
    sim.data.to_csv(src, index=False)
    out = folder / "site.gpkg"
    run = subprocess.run(
        [sys.executable, "-m", "processing.cli", "process", str(src), "--emi-channel", "EM61"]
        + ["--mag-channel", "MAG", "--field-inclination", "65", "--field-declination", "2"]
        + ["--out", str(out)],
        capture_output=True,
        text=True,
        env={**os.environ, "TQDM_DISABLE": "1"},
    )
    assert run.returncode == 0, run.stderr
    assert read_survey(src).crs.geodetic_crs is None  # the local grid: no Earth datum
    return out


def test_embedded_project_of_a_local_grid_opens_without_warnings(local_grid, artifacts):
    png = artifacts / "qgis_local_project_render.png"
    run = check_project(local_grid, "site", png)
    report = json.loads(run.stdout)
    assert report["qgis"].startswith("3.22") and report["read"]
    # opening it warns of nothing: QGIS trusts the extents the project stores rather than
    # try to place a local grid on the Earth
    assert report["messages_on_read"] == []
    layers = report["layers"]
    assert {"targets", "coverage_gaps", "grid_em61"} <= set(layers)
    for name, info in layers.items():
        assert info["valid"] and info["crs"] == "", (name, info)
    assert layers["coverage_gaps"]["same_as_layer_styles"]
    assert layers["targets"]["labels"] and layers["grid_em61"]["hues"] >= 8
    assert report["rendered"] and png.stat().st_size > 10_000
    # what is left is QGIS 3.22 drawing in an engineering CRS, and opening the tables alone
    # (without the project) to compare styles: QGIS computes their WGS 84 extent then
    left = {m.removeprefix(": ") for m in report["messages"]}
    alone = "Cannot create transform between  and EPSG:4326: No coordinate operations are "
    assert left <= {RENDER_ENGINEERING, alone + "available between these two reference systems"}
