"""The QGIS project inside every GeoPackage: all layers in order, vectors and grids styled.

QGIS reads vector styles from ``layer_styles`` but cannot read a raster style from a
GeoPackage, so its grids open grey. QGIS (3.8 and later) also reads whole projects stored
in a GeoPackage, in the table :data:`QGIS_PROJECTS_TABLE`. The format below is what
Debian's QGIS 3.22 writes there itself (checked by saving a project with it and reading
back the file):

- ``qgis_projects(name TEXT PRIMARY KEY, metadata BLOB, content BLOB)``, neither
  registered in ``gpkg_contents`` nor in ``gpkg_extensions``;
- ``metadata`` the text ``{"last_modified_time": "YYYY-MM-DDTHH:MM:SS",
  "last_modified_user": USER}``;
- ``content`` the hexadecimal text (not a BLOB) of a deflated zip whose one member is the
  ``.qgs`` XML (QGIS names it after a UUID and reads the first ``.qgs`` member);
- each layer's data source relative to the GeoPackage's folder and naming the file:
  ``./NAME.gpkg|layername=TABLE`` for a vector, ``GPKG:./NAME.gpkg:TABLE`` for a raster.
  A project therefore follows its file into any folder, but not a renamed file.

The writer is plain Python (``xml.etree``, ``zipfile``, ``sqlite3``): the users' Python
has no QGIS. Each vector layer's maplayer holds its default style from ``layer_styles``
(as QGIS embeds a QML: the QML root's attributes and children go into the maplayer), each
grid the pseudo-colour renderer of :func:`processing.io.rescaled_grid_qml` stretched over
the grid's 2-98 % range, like its COG's ``.qml``.
"""

from __future__ import annotations

import json
import sqlite3
import xml.etree.ElementTree as ET
import zipfile
from contextlib import closing
from datetime import datetime, timezone
from io import BytesIO
from pathlib import Path

import numpy as np

from ._provenance import write_provenance
from ._rasters import grid_range, grid_table_name
from ._styles import STYLES, rescaled_grid_qml

__all__ = [
    "PROJECT_LAYER_ORDER",
    "QGIS_PROJECTS_TABLE",
    "layer_id",
    "project_layers",
    "read_qgis_project",
    "write_qgis_project",
]

#: The table QGIS stores projects in (QGIS's own schema).
QGIS_PROJECTS_TABLE = "qgis_projects"
#: Vector layers from the top of the layer panel down; other vector layers follow them in
#: the order of ``gpkg_contents``, and the ``grid_*`` rasters come last.
PROJECT_LAYER_ORDER = (
    "targets",
    "coverage_gaps",
    "dipole_fits",
    "anomalies",
    "track_corrected",
    "segments",
    "track_raw",
    "fixes",
)
_DOCTYPE = "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n"
# Margin around the survey's extent in the initial view, as a share of its larger side.
_VIEW_MARGIN = 0.05
# OGC geometry type names of gpkg_geometry_columns -> QGIS's geometry class of a layer.
_GEOMETRY_CLASS = {"POINT": "Point", "LINESTRING": "Line", "POLYGON": "Polygon"}


def project_layers(path):
    """The layers of a GeoPackage in the order of its project, top first.

    Parameters
    ----------
    path : str or Path
        A GeoPackage.

    Returns
    -------
    list of (str, str)
        ``(table, kind)``, kind ``"vector"`` or ``"raster"``.
    """
    with closing(sqlite3.connect(path)) as db:
        rows = db.execute(
            "SELECT table_name, data_type FROM gpkg_contents "
            "WHERE data_type IN ('features', '2d-gridded-coverage') ORDER BY rowid"
        ).fetchall()
    vectors = [t for t, kind in rows if kind == "features"]
    known = [t for t in PROJECT_LAYER_ORDER if t in vectors]
    others = [t for t in vectors if t not in PROJECT_LAYER_ORDER]
    rasters = [t for t, kind in rows if kind == "2d-gridded-coverage"]
    return [(t, "vector") for t in known + others] + [(t, "raster") for t in rasters]


def layer_id(table):
    """A layer's id in the project: QGIS replaces ids of 10 characters or fewer by new ones.

    Examples
    --------
    >>> layer_id("fixes")
    'fixes_cartgps'
    """
    return f"{table}_cartgps"


def _crs_element(parent, crs):
    """``<spatialrefsys>`` as QGIS reads it without its own srsid: from the WKT."""
    srs = ET.SubElement(parent, "spatialrefsys")
    ET.SubElement(srs, "wkt").text = crs.to_wkt()
    authority = crs.to_authority()
    ET.SubElement(srs, "authid").text = ":".join(authority) if authority else ""
    ET.SubElement(srs, "description").text = crs.name
    return srs


def _survey_extent(db, tables):
    """The union of the tables' bounds in ``gpkg_contents`` (m), or None when all are empty."""
    rows = [
        db.execute(
            "SELECT min_x, min_y, max_x, max_y FROM gpkg_contents WHERE table_name = ?", (t,)
        ).fetchone()
        for t in tables
    ]
    boxes = np.array([r for r in rows if r and None not in r], dtype=float)
    if not len(boxes):
        return None
    return (*boxes[:, :2].min(axis=0), *boxes[:, 2:].max(axis=0))


def _extent_element(parent, tag, box):
    node = ET.SubElement(parent, tag)
    for key, value in zip(("xmin", "ymin", "xmax", "ymax"), box, strict=True):
        ET.SubElement(node, key).text = repr(float(value))
    return node


def _style_root(qml):
    """The ``<qgis>`` root of a QML document."""
    return ET.fromstring(qml.split("\n", 1)[1] if qml.startswith("<!DOCTYPE") else qml)


def _vector_style(db, table):
    """The QML of a layer's default style in ``layer_styles``, or None."""
    found = db.execute(
        "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'layer_styles'"
    ).fetchone()
    if not found:
        return None
    row = db.execute(
        "SELECT styleQML FROM layer_styles WHERE f_table_name = ? AND useAsDefault "
        "ORDER BY id DESC LIMIT 1",
        (table,),
    ).fetchone()
    return row[0] if row else None


def _tile_range(db, table):
    """A raster table's value range from GDAL's per-tile statistics (when no Grid is given)."""
    lo, hi = db.execute(
        "SELECT min(min), max(max) FROM gpkg_2d_gridded_tile_ancillary WHERE tpudt_name = ?",
        (table,),
    ).fetchone()
    return (0.0, 1.0) if lo is None or hi is None else (float(lo), float(hi))


def _maplayer(parent, db, table, kind, source, crs, ranges):
    """One ``<maplayer>``: identity, data source, CRS, then the style's attributes and nodes."""
    if kind == "vector":
        qml = _vector_style(db, table)
        style = _style_root(qml) if qml else ET.Element("qgis")
        (geom_type,) = db.execute(
            "SELECT geometry_type_name FROM gpkg_geometry_columns WHERE table_name = ?", (table,)
        ).fetchone()
        base = geom_type.upper().removeprefix("MULTI")
        attrib = {"type": "vector", "geometry": _GEOMETRY_CLASS.get(base, "Unknown")}
    else:
        style = _style_root(rescaled_grid_qml(*ranges.get(table) or _tile_range(db, table)))
        attrib = {"type": "raster"}
    attrib.update({k: v for k, v in style.attrib.items() if k != "version"})
    layer = ET.SubElement(parent, "maplayer", attrib)
    box = _survey_extent(db, [table])
    if box is not None:
        _extent_element(layer, "extent", box)
    ET.SubElement(layer, "id").text = layer_id(table)
    ET.SubElement(layer, "datasource").text = source
    ET.SubElement(layer, "layername").text = table
    _crs_element(ET.SubElement(layer, "srs"), crs)
    if kind == "vector":
        ET.SubElement(layer, "provider", {"encoding": "UTF-8"}).text = "ogr"
    else:
        ET.SubElement(layer, "provider").text = "gdal"
        no_data = ET.SubElement(layer, "noData")  # masked cells: the table's own nodata
        ET.SubElement(no_data, "noDataList", {"bandNo": "1", "useSrcNoData": "1"})
    styles = ET.SubElement(layer, "map-layer-style-manager", {"current": "default"})
    ET.SubElement(styles, "map-layer-style", {"name": "default"})
    layer.extend(list(style))
    return layer


def _qgis_version():
    """The QGIS version the style templates were made with: the project format written."""
    return ET.parse(STYLES / "grid.qml").getroot().get("version")


def project_xml(path, file_name, crs, title, ranges=None):
    """The ``.qgs`` text of a GeoPackage's project (see :func:`write_qgis_project`)."""
    import pyproj

    crs = pyproj.CRS.from_user_input(crs)
    ranges = ranges or {}
    layers = project_layers(path)
    root = ET.Element(
        "qgis", {"version": _qgis_version(), "projectname": title, "saveUser": "cartgps"}
    )
    ET.SubElement(root, "homePath", {"path": ""})
    if crs.geodetic_crs is None:
        # a local site grid: QGIS 3.22 would place each layer on the Earth (its WGS 84 extent)
        # as it loads it, fail, and warn "Cannot create transform"; trusted, it reads the
        # extents this project stores (those of gpkg_contents) instead
        ET.SubElement(root, "trust", {"active": "1"})
    ET.SubElement(root, "title").text = title
    _crs_element(ET.SubElement(root, "projectCrs"), crs)
    tree = ET.SubElement(root, "layer-tree-group")
    project = ET.SubElement(root, "projectlayers")
    order = ET.SubElement(root, "layerorder")
    first_grid = next((t for t, kind in layers if kind == "raster"), None)
    with closing(sqlite3.connect(path)) as db:
        for table, kind in layers:
            source = (
                f"./{file_name}|layername={table}"
                if kind == "vector"
                else f"GPKG:./{file_name}:{table}"
            )
            # grids are opaque: only the first is shown, the others are a click away
            shown = kind == "vector" or table == first_grid
            ET.SubElement(
                tree,
                "layer-tree-layer",
                {
                    "id": layer_id(table),
                    "name": table,
                    "providerKey": "ogr" if kind == "vector" else "gdal",
                    "source": source,
                    "checked": "Qt::Checked" if shown else "Qt::Unchecked",
                    "expanded": "0" if kind == "raster" else "1",
                },
            )
            _maplayer(project, db, table, kind, source, crs, ranges)
            ET.SubElement(order, "layer", {"id": layer_id(table)})
        box = _survey_extent(db, [t for t, _ in layers])
    custom = ET.SubElement(tree, "custom-order", {"enabled": "0"})
    for table, _ in layers:
        ET.SubElement(custom, "item").text = layer_id(table)
    properties = ET.SubElement(root, "properties")
    paths = ET.SubElement(properties, "Paths")
    ET.SubElement(paths, "Absolute", {"type": "bool"}).text = "false"
    # without this switch QGIS ignores projectCrs
    srs = ET.SubElement(properties, "SpatialRefSys")
    ET.SubElement(srs, "ProjectionsEnabled", {"type": "int"}).text = "1"
    metadata = ET.SubElement(root, "projectMetadata")
    ET.SubElement(metadata, "title").text = title
    ET.SubElement(metadata, "author").text = "cartgps"
    view = ET.SubElement(root, "ProjectViewSettings", {"UseProjectScales": "0", "rotation": "0"})
    ET.SubElement(view, "Scales")
    if box is not None:
        pad = _VIEW_MARGIN * max(box[2] - box[0], box[3] - box[1], 1.0)
        padded = (box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad)
        keys = ("xmin", "ymin", "xmax", "ymax")
        extent = ET.SubElement(
            view,
            "DefaultViewExtent",
            {k: repr(float(v)) for k, v in zip(keys, padded, strict=True)},
        )
        _crs_element(extent, crs)
    ET.indent(root)
    return _DOCTYPE + ET.tostring(root, encoding="unicode")


def write_qgis_project(path, file_name, crs, *, name, source=None, grids=()):
    """Store a QGIS project of every layer of a GeoPackage in its ``qgis_projects`` table.

    The project lists the vector layers in :data:`PROJECT_LAYER_ORDER` (others after
    them), then the grids; each vector layer has its default style from ``layer_styles``,
    each grid the pseudo-colour ramp of its COG's ``.qml``. The project CRS is ``crs``;
    it opens on the extent of all layers. The name is also recorded in the provenance as
    ``qgis_project``. A project of the same name is replaced.

    Parameters
    ----------
    path : str or Path
        The GeoPackage to write into (may be a partial file that is renamed afterwards).
    file_name : str
        The name the GeoPackage will have: the project's layers refer to ``./file_name``.
    crs : pyproj.CRS or str
        The survey CRS.
    name : str
        The project's name (``geopackage:PATH?projectName=NAME``), the survey's name.
    source : str or Path, optional
        The survey's input file, named in the project's title.
    grids : sequence of Grid
        The grids of the raster tables: their colour ramps span each grid's 2-98 % range.
        A raster table without a Grid spans the range of GDAL's tile statistics.

    Examples
    --------
    >>> import tempfile, pathlib, pandas as pd
    >>> from processing import Survey, correct, write_geopackage
    >>> fx = pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "has_fix": True})
    >>> s = Survey(fx, table=pd.DataFrame({"E": [0.0, 1.0], "N": [0.0, 0.0]}),
    ...            crs="EPSG:32616", roles={"easting": "E", "northing": "N"})
    >>> out = write_geopackage(pathlib.Path(tempfile.mkdtemp()) / "s.gpkg", s, correct(s, "raw"))
    >>> [table for table, kind in project_layers(out)][:3]
    ['targets', 'dipole_fits', 'anomalies']
    >>> "<layername>fixes</layername>" in read_qgis_project(out, "s")
    True
    """
    title = f"{name}: cartgps survey" + ("" if source is None else f" of {Path(source).name}")
    ranges = {grid_table_name(g.channel): grid_range(g) for g in grids}
    qgs = project_xml(path, file_name, crs, title, ranges)
    buffer = BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(f"{name}.qgs", qgs.encode("utf-8"))
    now = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    metadata = json.dumps({"last_modified_time": now, "last_modified_user": "cartgps"})
    with closing(sqlite3.connect(path)) as db, db:
        db.execute(
            f"CREATE TABLE IF NOT EXISTS {QGIS_PROJECTS_TABLE}"
            "(name TEXT PRIMARY KEY, metadata BLOB, content BLOB)"
        )
        db.execute(
            f"INSERT OR REPLACE INTO {QGIS_PROJECTS_TABLE} (name, metadata, content) "
            "VALUES (?, ?, ?)",
            (name, metadata, buffer.getvalue().hex()),  # QGIS stores the zip as hex text
        )
    write_provenance(path, {"qgis_project": name})


def read_qgis_project(path, name):
    """The ``.qgs`` text of the project ``name`` stored in a GeoPackage.

    Parameters
    ----------
    path : str or Path
        A GeoPackage.
    name : str
        The project's name.

    Returns
    -------
    str

    Raises
    ------
    FormatError
        The GeoPackage holds no project of that name.
    """
    from ..errors import FormatError

    uri = f"{Path(path).resolve().as_uri()}?mode=ro"
    with closing(sqlite3.connect(uri, uri=True)) as db:
        found = db.execute(
            "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?",
            (QGIS_PROJECTS_TABLE,),
        ).fetchone()
        row = (
            db.execute(
                f"SELECT content FROM {QGIS_PROJECTS_TABLE} WHERE name = ?", (name,)
            ).fetchone()
            if found
            else None
        )
    if row is None:
        raise FormatError(
            f"no QGIS project named {name!r} in this GeoPackage",
            path=path,
            fix="give the name recorded as qgis_project in its provenance",
        )
    content = row[0]
    data = bytes.fromhex(content) if isinstance(content, str) else bytes(content)
    with zipfile.ZipFile(BytesIO(data)) as archive:
        member = next(n for n in archive.namelist() if n.endswith(".qgs"))
        return archive.read(member).decode("utf-8")
