"""The QGIS project inside every GeoPackage, read back without QGIS.

tests/io/test_qgis.py loads the same project in Debian's QGIS 3.22 and renders it.
"""

import io
import json
import sqlite3
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pyogrio
import pytest

from processing import correct, write_geopackage
from processing.anomalies import Grid
from processing.io import (
    PROJECT_LAYER_ORDER,
    read_provenance,
    read_qgis_project,
    write_qgis_project,
)
from processing.io._styles import STYLES


def make_grid(channel, seed, shape=(12, 20)):
    """A grid over the small survey's ground with a few masked cells."""
    values = np.random.default_rng(seed).normal(size=shape) * 10.0 + 5.0
    values[0, :3] = np.nan
    spacing = 0.1
    east = 500000.0 + spacing * (np.arange(shape[1]) + 0.5)
    north = 4000000.5 - spacing * (np.arange(shape[0]) + 0.5)
    return Grid(values, east, north, spacing, crs="EPSG:32616", channel=channel)


def project_root(out, name):
    qgs = read_qgis_project(out, name)
    assert qgs.startswith("<!DOCTYPE qgis")
    return ET.fromstring(qgs.split("\n", 1)[1])


def layer_tables(out):
    with sqlite3.connect(out) as db:
        return db.execute(
            "SELECT table_name, data_type FROM gpkg_contents "
            "WHERE data_type IN ('features', '2d-gridded-coverage')"
        ).fetchall()


def default_qml(out, table):
    with sqlite3.connect(out) as db:
        (qml,) = db.execute(
            "SELECT styleQML FROM layer_styles WHERE f_table_name = ?", (table,)
        ).fetchone()
    return ET.fromstring(qml.split("\n", 1)[1])


def same_xml(a, b):
    """Whether two elements are the same XML, indentation aside."""

    def canonical(element):
        return ET.canonicalize(ET.tostring(element, encoding="unicode"), strip_text=True)

    return canonical(a) == canonical(b)


def test_project_names_every_layer_in_order_styled_as_the_geopackage(small_survey, tmp_path):
    grids = [make_grid("EM61", 1), make_grid("MAG", 2)]
    out = write_geopackage(
        tmp_path / "site7.gpkg", small_survey, correct(small_survey, "lpf"), grids
    )
    root = project_root(out, "site7")
    tables = layer_tables(out)
    vectors = [t for t, kind in tables if kind == "features"]
    names = [e.text for e in root.iter("layername")]
    assert sorted(names) == sorted(t for t, _ in tables)  # every layer, once
    assert names == [t for t in PROJECT_LAYER_ORDER if t in vectors] + ["grid_em61", "grid_mag"]
    tree = root.find("layer-tree-group").findall("layer-tree-layer")
    assert [n.get("name") for n in tree] == names
    checked = {n.get("name"): n.get("checked") for n in tree}
    assert checked["grid_em61"] == "Qt::Checked" and checked["grid_mag"] == "Qt::Unchecked"
    assert all(checked[t] == "Qt::Checked" for t in vectors)
    # the layers refer to the file by its final name, relative to its folder
    layers = {m.find("layername").text: m for m in root.iter("maplayer")}
    assert layers["fixes"].find("datasource").text == "./site7.gpkg|layername=fixes"
    assert layers["grid_mag"].find("datasource").text == "GPKG:./site7.gpkg:grid_mag"
    assert "partial" not in read_qgis_project(out, "site7")
    assert len({m.find("id").text for m in layers.values()}) == len(layers)
    assert all(len(m.find("id").text) > 10 for m in layers.values())  # QGIS renews shorter ids
    # each vector layer carries its layer_styles default style unchanged
    for table in vectors:
        style = default_qml(out, table)
        layer = layers[table]
        assert layer.get("type") == "vector" and layer.get("labelsEnabled") == style.get(
            "labelsEnabled"
        )
        for tag in ("renderer-v2", "labeling"):
            mine, theirs = layer.find(tag), style.find(tag)
            assert (mine is None) == (theirs is None), (table, tag)
            if theirs is not None:
                assert same_xml(mine, theirs), (table, tag)
    assert layers["dipole_fits"].get("labelsEnabled") == "1"
    # each grid: the pseudo-colour ramp over its own 2-98 % range, masked cells transparent
    for grid in grids:
        layer = layers[f"grid_{grid.channel.lower()}"]
        renderer = layer.find("pipe/rasterrenderer")
        assert renderer.get("type") == "singlebandpseudocolor"
        shader = renderer.find("rastershader/colorrampshader")
        lo, hi = np.nanpercentile(grid.values, [2, 98])
        assert float(shader.get("minimumValue")) == pytest.approx(lo)
        assert float(shader.get("maximumValue")) == pytest.approx(hi)
        stops = [float(i.get("value")) for i in shader.findall("item")]
        assert stops[0] == pytest.approx(lo) and stops[-1] == pytest.approx(hi)
        assert np.all(np.diff(stops) > 0) and len(stops) > 10
        assert layer.find("noData/noDataList").get("useSrcNoData") == "1"
    # the survey CRS, a title naming the survey, a view over the whole survey
    assert root.find("projectCrs/spatialrefsys/authid").text == "EPSG:32616"
    assert root.find("properties/SpatialRefSys/ProjectionsEnabled").text == "1"
    assert root.find("title").text.startswith("site7")
    view = root.find("ProjectViewSettings/DefaultViewExtent")
    ok = small_survey.has_fix
    assert float(view.get("xmin")) < small_survey.easting[ok].min()
    assert float(view.get("xmax")) > small_survey.easting[ok].max()
    assert float(view.get("ymin")) < min(small_survey.northing[ok].min(), grids[0].northing.min())
    assert float(view.get("ymax")) > max(small_survey.northing[ok].max(), grids[0].northing.max())
    assert read_provenance(out)["qgis_project"] == "site7"


def test_project_is_stored_as_qgis_stores_it(small_survey, tmp_path):
    out = write_geopackage(tmp_path / "s.gpkg", small_survey, correct(small_survey, "raw"))
    with sqlite3.connect(out) as db:
        (schema,) = db.execute(
            "SELECT sql FROM sqlite_master WHERE name = 'qgis_projects'"
        ).fetchone()
        rows = db.execute(
            "SELECT name, typeof(metadata), metadata, typeof(content), content FROM qgis_projects"
        ).fetchall()
        registered = (
            db.execute(
                "SELECT count(*) FROM gpkg_contents WHERE table_name = 'qgis_projects'"
            ).fetchone()[0]
            + db.execute(
                "SELECT count(*) FROM gpkg_extensions WHERE table_name = 'qgis_projects'"
            ).fetchone()[0]
        )
    # what Debian's QGIS 3.22 writes when it saves a project into a GeoPackage
    assert (
        schema == "CREATE TABLE qgis_projects(name TEXT PRIMARY KEY, metadata BLOB, content BLOB)"
    )
    assert registered == 0  # QGIS registers the table nowhere
    [(name, meta_type, meta, content_type, content)] = rows
    assert name == "s" and meta_type == "text" and content_type == "text"
    assert set(json.loads(meta)) == {"last_modified_time", "last_modified_user"}
    with zipfile.ZipFile(io.BytesIO(bytes.fromhex(content))) as archive:
        [member] = archive.infolist()
        assert member.filename.endswith(".qgs") and member.compress_type == zipfile.ZIP_DEFLATED
    # GDAL does not list it as a layer, and reading leaves no sidecar
    layers = [n for n, _ in pyogrio.list_layers(out)]
    assert "qgis_projects" not in layers
    for layer in layers:
        pyogrio.read_dataframe(out, layer=layer)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.gpkg"]


def test_overwrite_rewrites_the_project(small_survey, tmp_path):
    out = tmp_path / "s.gpkg"
    write_geopackage(out, small_survey, correct(small_survey, "raw"))
    before = [e.text for e in project_root(out, "s").iter("layername")]
    assert not any(n.startswith("grid_") for n in before)
    write_geopackage(
        out, small_survey, correct(small_survey, "raw"), [make_grid("EM61", 3)], overwrite=True
    )
    after = [e.text for e in project_root(out, "s").iter("layername")]
    assert after == [*before, "grid_em61"]
    with sqlite3.connect(out) as db:
        assert db.execute("SELECT name FROM qgis_projects").fetchall() == [("s",)]


def test_layers_of_other_writers_are_placed_and_styled_generically(small_survey, tmp_path):
    import geopandas
    import shapely

    out = write_geopackage(tmp_path / "s.gpkg", small_survey, correct(small_survey, "raw"))
    e, n = 500000.5, 4000000.0
    for name, geometry in (
        ("extra_points", shapely.Point(e, n)),
        ("coverage_gaps", shapely.box(e, n, e + 1, n + 1)),
        ("targets", shapely.Point(e, n)),
    ):
        frame = geopandas.GeoDataFrame({"value": [1.0]}, geometry=[geometry], crs="EPSG:32616")
        pyogrio.write_dataframe(frame, out, layer=name, driver="GPKG")
    qml = (STYLES / "dipole_fits.qml").read_text("utf-8")  # a labelled point style for targets
    with sqlite3.connect(out) as db:
        db.execute(
            "INSERT INTO layer_styles (f_table_catalog, f_table_schema, f_table_name, "
            "f_geometry_column, styleName, styleQML, styleSLD, useAsDefault) "
            "VALUES ('', '', 'targets', 'geom', 'targets', ?, '', 1)",
            (qml,),
        )
    write_qgis_project(out, out.name, "EPSG:32616", name="s")
    root = project_root(out, "s")
    names = [e.text for e in root.iter("layername")]
    assert names[:2] == ["targets", "coverage_gaps"]
    assert names[names.index("fixes") + 1] == "extra_points"  # unknown layers after the known
    layers = {m.find("layername").text: m for m in root.iter("maplayer")}
    assert layers["targets"].get("labelsEnabled") == "1"
    assert layers["targets"].find("renderer-v2") is not None
    assert layers["coverage_gaps"].get("geometry") == "Polygon"
    assert layers["coverage_gaps"].find("renderer-v2") is None  # no style: QGIS's default


def test_a_local_grid_project_trusts_its_stored_extents(small_survey, tmp_path):
    """No Earth datum: QGIS 3.22 is told to read the stored extents, not to place them on WGS 84."""
    from processing import Survey
    from processing.crs import LOCAL_CRS_WKT

    local = Survey(
        small_survey.fixes, table=small_survey.table, crs=LOCAL_CRS_WKT, roles=small_survey.roles
    )
    for survey, trusted in ((small_survey, False), (local, True)):
        out = write_geopackage(tmp_path / f"{trusted}.gpkg", survey, correct(survey, "raw"))
        root = project_root(out, str(trusted))
        trust = root.find("trust")
        assert (trust is not None and trust.get("active") == "1") == trusted
