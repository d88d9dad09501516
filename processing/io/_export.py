"""GeoPackage writer and reader: the survey's hand-off to QGIS.

One GeoPackage per survey, with the layers :data:`VECTOR_LAYERS` (``fixes``,
``track_raw``, ``track_corrected``, ``segments``, ``anomalies``, ``dipole_fits``)
and one float32 gridded-coverage raster ``grid_<channel>`` per gridded channel,
all in the survey CRS. Every vector layer gets a default QGIS style in the
``layer_styles`` table (QML templates in ``processing/io/styles``, made by QGIS
itself); rasters get a Cloud-Optimised GeoTIFF beside the GeoPackage with a
same-name ``.qml``, because QGIS styles rasters from sidecars only.

Every write builds the whole file under a temporary name in the output's folder
and moves it into place (:func:`processing.io.writing`), so an interrupted
export leaves any previous file intact and two runs cannot both take one output.
The processing parameters, the software version, the input file's SHA-256 and the
input-to-layer column mapping go in the table :data:`PROVENANCE_TABLE`
(:func:`write_provenance`), not in GDAL metadata, which GDAL would mirror into a
``.aux.xml`` beside the file. The file is GeoPackage 1.2, which GDAL 3.6 (Debian's
QGIS 3.22 LTR) reads fully.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .._validation import check_layer_columns
from .._version import VERSION
from ..errors import OutputError
from ._outputs import check_folder_writable, writing

__all__ = [
    "FIXES_COLUMNS",
    "GPKG_VERSION",
    "check_geopackage_output",
    "check_output",
    "VECTOR_LAYERS",
    "GeoPackageContents",
    "fixes_table",
    "grid_table_name",
    "PROVENANCE_TABLE",
    "read_geopackage",
    "read_provenance",
    "sha256_of",
    "write_geopackage",
    "write_provenance",
]

#: The vector layers of every export, in the order they are written.
VECTOR_LAYERS = (
    "fixes",
    "track_raw",
    "track_corrected",
    "segments",
    "anomalies",
    "dipole_fits",
)
STYLES = Path(__file__).resolve().parent / "styles"
try:
    import pyarrow  # noqa: F401

    _HAS_ARROW = True
except ImportError:  # pragma: no cover - pyarrow is a dependency
    _HAS_ARROW = False

#: The columns every ``fixes`` layer starts with, before the carried input columns.
FIXES_COLUMNS = (
    "fix_id",
    "has_fix",
    "easting_raw",
    "northing_raw",
    "easting",
    "northing",
    "motion_state",
    "segment_id",
)
#: GeoPackage version written: GDAL 3.6 (Debian's QGIS 3.22) reads 1.2 fully, 1.4 only partly.
GPKG_VERSION = "1.2"
# Names GDAL itself uses in a GeoPackage layer, and the name under which pyogrio and
# geopandas hand back its geometry (hiding an attribute of that name): no input column takes them.
_RESERVED = ("fid", "geom", "geometry")


def sha256_of(path, chunk=1 << 20):
    """SHA-256 of a file, as hex.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> _ = p.write_bytes(b"abc")
    >>> sha256_of(p)[:16]
    'ba7816bf8f01cfea'
    """
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(chunk), b""):
            digest.update(block)
    return digest.hexdigest()


def _input_sha256(survey):
    """The input's SHA-256: as the reader hashed it (a pipe is read once), else from its file."""
    known = getattr(survey, "source_sha256", None)
    if known:
        return known
    source = getattr(survey, "source", None)
    return "" if source is None or not Path(source).is_file() else sha256_of(source)


def _carried_names(survey):
    """Map each carried input column to its layer name, case-insensitively unique.

    The columns that supplied easting/northing travel as ``easting_raw`` and
    ``northing_raw``; latitude/longitude travel as ``latitude``/``longitude``.
    Any other name that collides with a layer column gets the suffix ``_input``.
    """
    roles = dict(survey.roles)
    if getattr(survey, "format", None) == "vector":
        # the layer's geometry gave the coordinates (role "geometry"), never an attribute column
        for role in ("easting", "northing", "latitude", "longitude"):
            roles.pop(role, None)
    replaced = {roles[r]: None for r in ("easting", "northing") if r in roles}
    renamed = {roles[r]: r for r in ("latitude", "longitude") if r in roles}
    taken = {c.lower() for c in FIXES_COLUMNS} | set(_RESERVED)
    mapping = {}
    for col in survey.table.columns:
        if col in replaced:
            mapping[col] = "easting_raw" if roles.get("easting") == col else "northing_raw"
            continue
        name = renamed.get(col, str(col))
        base, n = name, 1
        while name.lower() in taken:
            name = f"{base}_input" if n == 1 else f"{base}_input{n}"
            n += 1
        taken.add(name.lower())
        mapping[col] = name
    return mapping


def fixes_table(survey, correction):
    """The ``fixes`` layer as a GeoDataFrame, plus the input-to-layer column mapping.

    Parameters
    ----------
    survey : Survey
        The survey as read.
    correction : Correction
        Its correction, row for row.

    Returns
    -------
    geopandas.GeoDataFrame
        One row per input row, points at the corrected position (empty where
        the row has no fix), in the survey CRS.
    dict
        Input column name -> layer column name.
    """
    import geopandas
    import shapely

    frame, mapping = _fixes_frame(survey, correction)
    east, north = frame["easting"].to_numpy(float), frame["northing"].to_numpy(float)
    ok = np.isfinite(east) & np.isfinite(north)
    geometry = np.full(len(frame), None, dtype=object)
    geometry[ok] = shapely.points(east[ok], north[ok])
    return geopandas.GeoDataFrame(frame, geometry=geometry, crs=survey.crs.to_wkt()), mapping


def _raw_coordinate(survey, role):
    """Easting or northing as the input gave it: a flagged dummy (1e300) stays, not NaN."""
    name = survey.roles.get(role)
    if getattr(survey, "format", None) != "vector" and name in survey.table:
        return survey.readings(name)
    return survey.easting if role == "easting" else survey.northing


def _fixes_frame(survey, correction):
    """The ``fixes`` attributes (no geometry) and the input-to-layer column mapping."""
    mapping = _carried_names(survey)
    n = len(survey)
    east = np.asarray(correction.easting, dtype=float)
    north = np.asarray(correction.northing, dtype=float)
    columns = {
        "fix_id": np.arange(n, dtype=np.int64),
        "has_fix": survey.has_fix,
        "easting_raw": _raw_coordinate(survey, "easting"),
        "northing_raw": _raw_coordinate(survey, "northing"),
        "easting": east,
        "northing": north,
        "motion_state": (
            pd.array(correction.motion_state, dtype="string")
            if correction.motion_state is not None
            else pd.array([pd.NA] * n, dtype="string")
        ),
        "segment_id": pd.array(
            correction.segment_id if correction.segment_id is not None else [pd.NA] * n,
            dtype="Int64",
        ),
    }
    frame = pd.DataFrame(columns)
    carried = survey.table.rename(columns=mapping)
    carried = carried.drop(columns=[c for c in ("easting_raw", "northing_raw") if c in carried])
    frame = pd.concat([frame, carried], axis=1)
    return frame, {str(k): v for k, v in mapping.items()}


def _point_wkb(east, north):
    """Little-endian WKB points as an Arrow binary array, null where the position is NaN.

    Built straight from the coordinate buffers: for a million fixes this is ~0.1 s,
    against seconds for shapely geometries converted back to WKB.
    """
    import pyarrow as pa

    ok = np.isfinite(east) & np.isfinite(north)
    rec = np.empty(
        int(ok.sum()), dtype=[("order", "u1"), ("type", "<u4"), ("x", "<f8"), ("y", "<f8")]
    )
    rec["order"], rec["type"], rec["x"], rec["y"] = 1, 1, east[ok], north[ok]
    offsets = np.zeros(east.size + 1, dtype=np.int32)
    offsets[1:] = np.cumsum(np.where(ok, rec.itemsize, 0))
    validity = None if ok.all() else pa.py_buffer(np.packbits(ok, bitorder="little"))
    return pa.BinaryArray.from_buffers(
        pa.binary(),
        east.size,
        [validity, pa.py_buffer(offsets), pa.py_buffer(rec.tobytes())],
        null_count=int((~ok).sum()),
    )


def _write_fixes(path, frame, crs_wkt):
    """The ``fixes`` layer, first in a new file: through Arrow when pyarrow is there."""
    import pyogrio

    options = {"VERSION": GPKG_VERSION}
    if not _HAS_ARROW:
        import geopandas
        import shapely

        east, north = frame["easting"].to_numpy(float), frame["northing"].to_numpy(float)
        ok = np.isfinite(east) & np.isfinite(north)
        geometry = np.full(len(frame), None, dtype=object)
        geometry[ok] = shapely.points(east[ok], north[ok])
        layer = geopandas.GeoDataFrame(frame, geometry=geometry, crs=crs_wkt)
        pyogrio.write_dataframe(
            layer,
            path,
            layer="fixes",
            driver="GPKG",
            geometry_type="Point",
            dataset_options=options,
        )
        return
    import pyarrow as pa

    table = pa.Table.from_pandas(frame, preserve_index=False)
    geometry = _point_wkb(frame["easting"].to_numpy(float), frame["northing"].to_numpy(float))
    table = table.append_column("geom", geometry)
    pyogrio.write_arrow(
        table,
        path,
        layer="fixes",
        driver="GPKG",
        geometry_name="geom",
        geometry_type="Point",
        crs=crs_wkt,
        dataset_options=options,
    )


def check_output(path, *, overwrite=False, inputs=()):
    """Refuse an output path that must not be written; return it as a Path.

    Never the input itself, never an existing file without ``overwrite``, never
    into a missing folder.

    Parameters
    ----------
    path : str or Path
        The output file.
    overwrite : bool
        Whether an existing output may be replaced.
    inputs : sequence of str or Path
        The inputs of the run.

    Returns
    -------
    Path

    Raises
    ------
    OutputError
    """
    path = Path(path)
    for source in inputs:
        if source is not None and Path(source).exists() and path.exists():
            if os.path.samefile(source, path):
                raise OutputError(
                    "the output is the input file; cartgps never writes over its input",
                    path=path,
                    fix="choose another output name",
                )
    check_folder_writable(path)  # a folder given as the file, a read-only disk
    if path.exists() and not overwrite:
        raise OutputError(
            "the output file exists already", path=path, fix="pass --overwrite to replace it"
        )
    if not path.parent.is_dir():
        raise OutputError(
            f"the output folder {path.parent} does not exist",
            path=path,
            fix="create the folder first or choose another output path",
        )
    return path


def _check_output(path, survey, overwrite):
    path = Path(path)
    if path.suffix.lower() != ".gpkg":
        raise OutputError(
            "the output must be a GeoPackage", path=path, fix="give a file name ending in .gpkg"
        )
    return check_output(path, overwrite=overwrite, inputs=[getattr(survey, "source", None)])


def grid_table_name(channel):
    """The raster table of a channel: ``grid_`` + its name, lower case, safe characters.

    Examples
    --------
    >>> grid_table_name("EM61 ch1 (mV)")
    'grid_em61_ch1_mv'
    """
    import re

    safe = re.sub(r"[^0-9a-z]+", "_", str(channel).lower()).strip("_")
    return f"grid_{safe or 'values'}"


def check_geopackage_output(path, channels=(), *, overwrite=False):
    """Refuse, before the work, an output that :func:`processing.write_geopackage` would refuse.

    The name must end in ``.gpkg``; no two channels may share a raster table name
    (:func:`processing.io.grid_table_name`); and without ``overwrite`` no grid
    GeoTIFF of the given channels (``<stem>_grid_<channel>.tif``) may exist beside it.

    Parameters
    ----------
    path : str or Path
        The output GeoPackage.
    channels : sequence of str
        The channels that will be gridded.
    overwrite : bool
        Whether existing outputs may be replaced.

    Raises
    ------
    processing.errors.OutputError

    Examples
    --------
    >>> check_geopackage_output("survey.csv")
    Traceback (most recent call last):
    ...
    processing.errors.OutputError: survey.csv: the output must be a GeoPackage. Fix: give a \
file name ending in .gpkg.
    """
    path = Path(path)
    if path.suffix.lower() != ".gpkg":
        raise OutputError(
            "the output must be a GeoPackage", path=path, fix="give a file name ending in .gpkg"
        )
    tables = [grid_table_name(channel) for channel in channels]
    for table in set(tables):
        twins = [str(c) for c, t in zip(channels, tables, strict=True) if t == table]
        if len(twins) > 1:
            raise OutputError(
                f"the channels {' and '.join(map(repr, twins))} would share the raster "
                f"table {table} (its name ignores case and punctuation): one grid would be lost",
                path=path,
                fix="rename one of the columns in the input",
            )
    for channel in channels:
        car = path.with_name(f"{path.stem}_{grid_table_name(channel)}.tif")
        if car.exists() and not overwrite:
            raise OutputError(
                "a grid GeoTIFF of this output exists already",
                path=car,
                fix="pass --overwrite to replace it",
            )


def _track_layer(survey, east, north, crs):
    """One multi-line per survey line, broken where fixes are missing (vectorised)."""
    import geopandas
    import shapely

    n = len(east)
    ok = np.isfinite(east) & np.isfinite(north)
    line = survey.get("line")
    if line is None:
        codes, labels = np.zeros(n, dtype=np.int64), np.array([""], dtype=object)
    else:
        # lines in order of first appearance, as the survey ran them
        codes, labels = pd.factorize(pd.Series(line).astype(str), sort=False)
        labels = np.asarray(labels, dtype=object)
    # a part is a run of consecutive fixes of one line; a break wherever either changes
    idx = np.flatnonzero(ok)
    cut = np.ones(idx.size, dtype=bool)
    cut[1:] = (np.diff(idx) != 1) | (codes[idx][1:] != codes[idx][:-1])
    part = np.cumsum(cut) - 1
    sizes = np.bincount(part)
    keep_part = sizes >= 2  # a line needs two points
    keep = keep_part[part]
    part_of = part[keep]
    new_id = np.cumsum(keep_part) - 1
    coords = np.column_stack([east[idx[keep]], north[idx[keep]]])
    parts = shapely.linestrings(coords, indices=new_id[part_of])
    part_line = codes[idx[cut]][keep_part]
    # lines whose fixes are all isolated have no part: number the others densely for shapely
    present, dense = np.unique(part_line, return_inverse=True)
    order = np.argsort(dense, kind="stable")
    geoms = shapely.multilinestrings(parts[order], indices=dense[order])
    n_fixes = np.bincount(codes[ok], minlength=len(labels))[present]
    frame = pd.DataFrame(
        {
            "line": [str(v) for v in labels[present]],
            "n_fixes": n_fixes.astype(np.int64),
            "length_m": shapely.length(geoms),
        }
    )
    return geopandas.GeoDataFrame(frame, geometry=geoms, crs=crs)


def _segments_layer(survey, correction, crs):
    import geopandas
    import shapely

    columns = ["segment_id", "kind", "direction", "start_fix", "stop_fix", "n_fixes", "length_m"]
    seg = correction.segment_id
    if seg is None:
        return geopandas.GeoDataFrame(pd.DataFrame(columns=columns), geometry=[], crs=crs)
    east, north = correction.easting, correction.northing
    state = np.asarray(correction.motion_state, dtype=object)
    direction = getattr(correction, "direction", None)
    rows, geoms = [], []
    ok = (seg >= 0) & np.isfinite(east) & np.isfinite(north)
    ids = seg[ok]
    idx = np.flatnonzero(ok)
    if len(ids):
        cuts = np.flatnonzero(np.diff(ids)) + 1
        for piece in np.split(idx, cuts):
            # join each segment to the next fix, so that the lines meet
            stop = piece[-1] + 1 if piece[-1] + 1 < len(east) and ok[piece[-1] + 1] else piece[-1]
            take = np.append(piece, stop) if stop != piece[-1] else piece
            if len(take) < 2:
                continue
            geom = shapely.linestrings(np.column_stack([east[take], north[take]]))
            rows.append(
                {
                    "segment_id": int(seg[piece[0]]),
                    "kind": str(state[piece[0]]),
                    "direction": int(direction[piece[0]]) if direction is not None else 0,
                    "start_fix": int(piece[0]),
                    "stop_fix": int(piece[-1]) + 1,
                    "n_fixes": len(piece),
                    "length_m": float(shapely.length(geom)),
                }
            )
            geoms.append(geom)
    return geopandas.GeoDataFrame(pd.DataFrame(rows, columns=columns), geometry=geoms, crs=crs)


def _points_layer(table, east_col, north_col, crs):
    import geopandas
    import shapely

    table = pd.DataFrame() if table is None else table.reset_index(drop=True)
    if len(table) == 0:
        return geopandas.GeoDataFrame(table, geometry=[], crs=crs)
    geoms = shapely.points(table[east_col].to_numpy(float), table[north_col].to_numpy(float))
    return geopandas.GeoDataFrame(table, geometry=geoms, crs=crs)


def _write_vector(path, name, layer, metadata=None):
    import pyogrio

    geometry_type = {
        "fixes": "Point",
        "anomalies": "Point",
        "dipole_fits": "Point",
        "segments": "LineString",
        "track_raw": "MultiLineString",
        "track_corrected": "MultiLineString",
    }[name]
    if name.startswith("track"):
        import shapely

        layer = layer.set_geometry(
            [
                shapely.multilinestrings([g]) if g.geom_type == "LineString" else g
                for g in layer.geometry
            ],
            crs=layer.crs,
        )
    pyogrio.write_dataframe(
        layer,
        path,
        layer=name,
        driver="GPKG",
        geometry_type=geometry_type,
        append=False,
        # GDAL's Arrow write path: the same file, written twice as fast for big layers
        use_arrow=_HAS_ARROW and len(layer) > 0,
        dataset_options={"VERSION": GPKG_VERSION} if not Path(path).exists() else None,
        dataset_metadata=metadata,
    )


def _rescaled_grid_qml(vmin, vmax):
    """The grid style template with its colour ramp stretched over [vmin, vmax]."""
    import xml.etree.ElementTree as ET

    template_min, template_max = -1234.5, 6789.5  # placeholders of make_styles.py
    tree = ET.parse(STYLES / "grid.qml")
    span = (vmax - vmin) or 1.0

    def rescale(text):
        t = (float(text) - template_min) / (template_max - template_min)
        return repr(vmin + t * span)

    for node in tree.iter():
        for attr in ("classificationMin", "minimumValue"):
            if attr in node.attrib:
                node.attrib[attr] = repr(float(vmin))
        for attr in ("classificationMax", "maximumValue"):
            if attr in node.attrib:
                node.attrib[attr] = repr(float(vmin + span))
        if node.tag == "item" and "value" in node.attrib:
            node.attrib["value"] = rescale(node.attrib["value"])
            node.attrib["label"] = f"{float(node.attrib['value']):.4g}"
    return "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n" + ET.tostring(
        tree.getroot(), encoding="unicode"
    )


def _raster_profile(grid):
    """A grid as float32 with masked cells at NODATA, and the rasterio profile of it."""
    import rasterio

    from ..anomalies._gridding import NODATA

    values = np.where(np.isfinite(grid.values), grid.values, NODATA).astype(np.float32)
    crs = None if grid.crs is None else rasterio.crs.CRS.from_wkt(_wkt(grid.crs))
    profile = dict(
        width=values.shape[1],
        height=values.shape[0],
        count=1,
        dtype="float32",
        crs=crs,
        transform=grid.transform,
        nodata=NODATA,
    )
    return values, profile


def _write_grid(path, grid):
    """Append one float32 gridded-coverage table, then record its nodata value."""
    import sqlite3

    import rasterio

    from ..anomalies._gridding import NODATA

    table = grid_table_name(grid.channel)
    values, profile = _raster_profile(grid)
    with rasterio.open(
        path,
        "w",
        driver="GPKG",
        **profile,
        RASTER_TABLE=table,
        RASTER_IDENTIFIER=table,
        RASTER_DESCRIPTION=f"{grid.channel}: {json.dumps(grid.parameters, default=str)}",
        APPEND_SUBDATASET="YES",
        TILE_FORMAT="TIFF",
    ) as dst:
        dst.write(values, 1)
    # rasterio does not save the nodata of a gridded coverage: record it ourselves
    with sqlite3.connect(path) as db:
        db.execute(
            "UPDATE gpkg_2d_gridded_coverage_ancillary SET data_null = ? "
            "WHERE tile_matrix_set_name = ?",
            (float(NODATA), table),
        )
    return table


def _write_cog(path, grid):
    """A Cloud-Optimised GeoTIFF of the grid with a same-name QML beside it."""
    import rasterio

    values, profile = _raster_profile(grid)
    with rasterio.open(
        path,
        "w",
        driver="COG",
        **profile,
        COMPRESS="DEFLATE",
    ) as dst:
        dst.write(values, 1)
        dst.update_tags(channel=str(grid.channel))
    finite = grid.values[np.isfinite(grid.values)]
    lo, hi = np.percentile(finite, [2, 98]) if finite.size else (0.0, 1.0)
    Path(path).with_suffix(".qml").write_text(_rescaled_grid_qml(float(lo), float(hi)), "utf-8")


def _wkt(crs):
    import pyproj

    return pyproj.CRS.from_user_input(crs).to_wkt()


def _write_styles(path, layers):
    """Default QGIS styles in ``layer_styles``, as QGIS looks them up.

    QGIS finds a layer's default style by ``f_table_schema = ''`` (empty, not NULL),
    ``f_table_name`` and ``f_geometry_column`` (the real geometry column name), the
    QML as text, and the table registered in ``gpkg_contents`` as ``attributes``.
    """
    import sqlite3

    with sqlite3.connect(path) as db:
        db.execute(
            """CREATE TABLE IF NOT EXISTS layer_styles (
                id INTEGER PRIMARY KEY AUTOINCREMENT,
                f_table_catalog TEXT(256), f_table_schema TEXT(256), f_table_name TEXT(256),
                f_geometry_column TEXT(256), styleName TEXT(30), styleQML TEXT, styleSLD TEXT,
                useAsDefault BOOLEAN, description TEXT, owner TEXT(30), ui TEXT(30),
                update_time DATETIME DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')))"""
        )
        db.execute(
            """INSERT INTO gpkg_contents (table_name, data_type, identifier, last_change)
               VALUES ('layer_styles', 'attributes', 'layer_styles',
                       strftime('%Y-%m-%dT%H:%M:%fZ','now'))"""
        )
        for name in layers:
            (geom_col,) = db.execute(
                "SELECT column_name FROM gpkg_geometry_columns WHERE table_name = ?", (name,)
            ).fetchone()
            qml = (STYLES / f"{name}.qml").read_text("utf-8")
            db.execute(
                """INSERT INTO layer_styles (f_table_catalog, f_table_schema, f_table_name,
                       f_geometry_column, styleName, styleQML, styleSLD, useAsDefault,
                       description, owner, ui, update_time)
                   VALUES ('', '', ?, ?, ?, ?, '', 1, ?, '', '',
                           strftime('%Y-%m-%dT%H:%M:%fZ','now'))""",
                (name, geom_col, name, qml, f"cartgps default style for {name}"),
            )


def _parameters_record(survey, correction, parameters):
    """The ``parameters`` provenance: the correction's, the column of each role, the caller's."""
    return {
        **correction.parameters,
        "roles": dict(getattr(survey, "roles", {}) or {}),
        **(parameters or {}),
    }


#: The GeoPackage table of the provenance (key, value), registered in ``gpkg_extensions``.
PROVENANCE_TABLE = "cartgps_provenance"


def write_provenance(path, entries):
    """Record provenance in a GeoPackage as a table of its own, not as GDAL metadata.

    GDAL mirrors dataset metadata (``gpkg_metadata``) into a ``NAME.gpkg.aux.xml``
    sidecar whenever the file is opened, even only to read it. This key/value table
    leaves none. ``gpkg_extensions`` declares it as the extension ``cartgps_provenance``
    with scope ``write-only``: a reader that does not know it loses nothing, so GDAL 3.6
    (QGIS 3.22) and later read the file without a warning. GDAL lists the table as a
    layer only where no attribute table is registered in ``gpkg_contents`` (a cartgps
    survey GeoPackage registers ``layer_styles``, so it stays out of sight there).

    Parameters
    ----------
    path : str or Path
        A GeoPackage (or any SQLite file: the example makes one).
    entries : dict of str to str
        The provenance; an existing key is replaced.

    Examples
    --------
    >>> import tempfile, pathlib, sqlite3
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "p.gpkg"
    >>> write_provenance(p, {"crs": "EPSG:32616"})
    >>> read_provenance(p)
    {'crs': 'EPSG:32616'}
    """
    import sqlite3
    from contextlib import closing

    with closing(sqlite3.connect(path)) as db, db:
        db.execute(
            f"CREATE TABLE IF NOT EXISTS {PROVENANCE_TABLE} "
            "(key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL)"
        )
        db.executemany(
            f"INSERT OR REPLACE INTO {PROVENANCE_TABLE} (key, value) VALUES (?, ?)",
            [(str(k), str(v)) for k, v in entries.items()],
        )
        # the GeoPackage 1.2 schema of gpkg_extensions (GDAL creates it only when needed)
        db.execute(
            """CREATE TABLE IF NOT EXISTS gpkg_extensions (table_name TEXT, column_name TEXT,
               extension_name TEXT NOT NULL, definition TEXT NOT NULL, scope TEXT NOT NULL,
               CONSTRAINT ge_tce UNIQUE (table_name, column_name, extension_name))"""
        )
        db.execute(
            """INSERT OR IGNORE INTO gpkg_extensions
               (table_name, column_name, extension_name, definition, scope)
               VALUES (?, NULL, ?, ?, 'write-only')""",
            (
                PROVENANCE_TABLE,
                PROVENANCE_TABLE,
                "cartgps: provenance of the export as (key, value) text rows: "
                "cartgps_version, parameters (JSON), input_path, input_sha256, input_format, "
                "column_mapping (JSON), crs",
            ),
        )


def read_provenance(path):
    """The provenance :func:`write_provenance` recorded, as a dict of str (empty if none).

    Parameters
    ----------
    path : str or Path
        A GeoPackage.

    Returns
    -------
    dict of str to str
    """
    import sqlite3
    from contextlib import closing

    # read-only: a GeoPackage given as input is never written to
    with closing(sqlite3.connect(f"{Path(path).resolve().as_uri()}?mode=ro", uri=True)) as db:
        found = db.execute(
            "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?", (PROVENANCE_TABLE,)
        ).fetchone()
        if not found:
            return {}
        return dict(db.execute(f"SELECT key, value FROM {PROVENANCE_TABLE}").fetchall())


def write_geopackage(
    path,
    survey,
    correction,
    grids=None,
    fits=None,
    *,
    anomalies=None,
    parameters=None,
    overwrite=False,
    cog=True,
):
    """Write a survey, its correction, grids and fits to one GeoPackage for QGIS.

    Parameters
    ----------
    path : str or Path
        Output ``.gpkg``. Never the input file; an existing file is replaced
        only with ``overwrite=True``.
    survey : Survey
        The survey as read.
    correction : Correction
        Its correction.
    grids : dict of str to Grid, or list of Grid, optional
        Gridded channels: one raster table ``grid_<channel>`` each (and a COG beside).
    fits : pandas.DataFrame, optional
        Dipole fits, one row per dipole with ``target_easting``/``target_northing``
        (see :func:`processing.workflow.fits_table`): the ``dipole_fits`` layer.
    anomalies : pandas.DataFrame, optional
        Picked anomalies with ``easting``/``northing``: the ``anomalies`` layer.
    parameters : dict, optional
        Processing parameters to record as provenance (the correction's own, with
        its ``tilt_source``, and the survey's ``roles``, role -> input column, are
        always recorded).
    overwrite : bool
        Replace an existing output (and its grid sidecars).
    cog : bool
        Also write each grid as ``<stem>_<grid table>.tif`` with a ``.qml`` beside.

    Returns
    -------
    Path
        The file written.

    Examples
    --------
    >>> import tempfile, pathlib, pandas as pd, pyogrio
    >>> from processing import Survey, correct
    >>> fx = pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "has_fix": True})
    >>> s = Survey(fx, table=pd.DataFrame({"E": [0.0, 1.0], "N": [0.0, 0.0], "EM": [3, 4]}),
    ...            crs="EPSG:32616", roles={"easting": "E", "northing": "N"})
    >>> out = write_geopackage(pathlib.Path(tempfile.mkdtemp()) / "s.gpkg", s, correct(s, "raw"))
    >>> pyogrio.read_dataframe(out, layer="fixes").columns.tolist()[:7]
    ['fix_id', 'has_fix', 'easting_raw', 'northing_raw', 'easting', 'northing', 'motion_state']
    >>> [name for name, _ in pyogrio.list_layers(out)][:4]
    ['fixes', 'track_raw', 'track_corrected', 'segments']
    """
    check_layer_columns(
        survey, FIXES_COLUMNS
    )  # before any work: SQLite would refuse the layer at the end
    path = _check_output(path, survey, overwrite)
    grid_list = list(grids.values()) if isinstance(grids, dict) else list(grids or [])
    sidecars = [path.with_name(f"{path.stem}_{grid_table_name(g.channel)}.tif") for g in grid_list]
    for car in sidecars:
        if car.exists() and not overwrite:
            raise OutputError(
                "a grid GeoTIFF of this output exists already",
                path=car,
                fix="pass --overwrite to replace it",
            )
    frame, mapping = _fixes_frame(survey, correction)
    crs = survey.crs.to_wkt()
    source = getattr(survey, "source", None)
    provenance = {
        "cartgps_version": VERSION,
        "parameters": json.dumps(_parameters_record(survey, correction, parameters), default=str),
        "input_path": "" if source is None else str(source),
        "input_sha256": _input_sha256(survey),
        "input_format": getattr(survey, "format", ""),
        "column_mapping": json.dumps(mapping),
        "crs": survey.crs.to_string(),
    }
    vectors = {
        "track_raw": _track_layer(survey, survey.easting, survey.northing, crs),
        "track_corrected": _track_layer(survey, correction.easting, correction.northing, crs),
        "segments": _segments_layer(survey, correction, crs),
        "anomalies": _points_layer(anomalies, "easting", "northing", crs),
        "dipole_fits": _points_layer(fits, "target_easting", "target_northing", crs),
    }
    # the GeoPackage first: placing it claims the output against a concurrent run
    outputs = [path, *(p for car in sidecars if cog for p in (car, car.with_suffix(".qml")))]
    with writing(outputs, overwrite=overwrite) as (tmp, *tmp_sidecars):
        _write_fixes(tmp, frame, crs)
        for name in VECTOR_LAYERS[1:]:
            _write_vector(tmp, name, vectors[name])
        for g in grid_list:
            _write_grid(tmp, g)
        _write_styles(tmp, VECTOR_LAYERS)
        write_provenance(tmp, provenance)
        if cog:  # each COG's .qml goes beside it, under the partial name that follows it
            for g, car in zip(grid_list, tmp_sidecars[::2], strict=True):
                _write_cog(car, g)
    return path


@dataclass(eq=False)
class GeoPackageContents:
    """What :func:`read_geopackage` gives back.

    Attributes
    ----------
    survey : Survey
        The survey rebuilt from the ``fixes`` layer (input columns under their
        input names, canonical columns, CRS, source path and format).
    correction : Correction
        Corrected positions, motion states and segments, method and parameters.
    grids : dict of str to Grid
        One per raster table, keyed by channel name.
    fits, anomalies : pandas.DataFrame
        The ``dipole_fits`` and ``anomalies`` layers without geometry.
    metadata : dict
        The provenance written (parameters decoded from JSON).
    """

    survey: object
    correction: object
    grids: dict
    fits: pd.DataFrame
    anomalies: pd.DataFrame
    metadata: dict


def read_geopackage(path):
    """Read back a GeoPackage written by :func:`write_geopackage`.

    Parameters
    ----------
    path : str or Path
        The GeoPackage.

    Returns
    -------
    GeoPackageContents

    Examples
    --------
    >>> import tempfile, pathlib, pandas as pd
    >>> from processing import Survey, correct
    >>> fx = pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "has_fix": True})
    >>> s = Survey(fx, table=pd.DataFrame({"E": [0.0, 1.0], "N": [0.0, 0.0], "EM": [3, 4]}),
    ...            crs="EPSG:32616", roles={"easting": "E", "northing": "N"})
    >>> out = write_geopackage(pathlib.Path(tempfile.mkdtemp()) / "s.gpkg", s, correct(s, "lpf"))
    >>> back = read_geopackage(out)
    >>> back.survey.table.columns.tolist(), back.correction.method
    (['E', 'N', 'EM'], 'lpf')
    """
    import pyogrio
    import rasterio

    from ..anomalies._gridding import Grid
    from ..errors import FormatError
    from ..positioning._correction import Correction
    from ..survey import Survey

    path = Path(path)
    if not path.is_file():
        raise FormatError("no such GeoPackage", path=path, fix="check the path")
    try:
        info = pyogrio.read_info(path, layer="fixes")
    except Exception as exc:  # pyogrio raises its own DataSourceError/DataLayerError
        raise FormatError(
            f"not a cartgps GeoPackage ({exc})", path=path, fix="export it with cartgps first"
        ) from None
    # GeoPackages of earlier cartgps versions kept it as GDAL dataset metadata
    meta = read_provenance(path) or dict(info.get("dataset_metadata") or {})
    mapping = json.loads(meta.get("column_mapping", "{}"))
    params = json.loads(meta.get("parameters", "{}"))
    meta["parameters"] = params
    fixes = pyogrio.read_dataframe(path, layer="fixes", read_geometry=False)
    table = pd.DataFrame(index=fixes.index)
    for source_name, layer_name in mapping.items():
        table[source_name] = fixes[layer_name]
    # a nullable integer comes back as float with NaN: restore it where it was whole
    for col in table.columns:
        s = table[col]
        if pd.api.types.is_float_dtype(s) and s.isna().any():
            whole = s.dropna()
            if len(whole) and np.all(whole == np.round(whole)) and col not in mapping:
                table[col] = s.astype("Int64")
    crs = meta.get("crs") or info["crs"]
    roles = {}
    inverse = {v: k for k, v in mapping.items()}
    for role in ("easting", "northing"):
        if f"{role}_raw" in inverse:
            roles[role] = inverse[f"{role}_raw"]
    for role in ("latitude", "longitude"):
        if role in inverse and inverse[role] != role:
            roles[role] = inverse[role]
    canon = pd.DataFrame(
        {
            "easting": fixes["easting_raw"].to_numpy(float),
            "northing": fixes["northing_raw"].to_numpy(float),
            "has_fix": fixes["has_fix"].astype(bool).to_numpy(),
        }
    )
    survey = Survey(
        canon,
        table=table,
        crs=crs,
        roles=roles,
        source=meta.get("input_path") or None,
        format=meta.get("input_format") or "vector",
    )
    seg = fixes["segment_id"]
    correction = Correction(
        fixes["easting"].to_numpy(float),
        fixes["northing"].to_numpy(float),
        params.get("method", "unknown"),
        params,
        motion_state=None
        if fixes["motion_state"].isna().all()
        else fixes["motion_state"].astype(object).to_numpy(),
        segment_id=None if seg.isna().all() else seg.fillna(-1).astype(np.int64).to_numpy(),
    )
    layers = [name for name, _ in pyogrio.list_layers(path)]
    fits = (
        pyogrio.read_dataframe(path, layer="dipole_fits", read_geometry=False)
        if "dipole_fits" in layers
        else pd.DataFrame()
    )
    anomalies = (
        pyogrio.read_dataframe(path, layer="anomalies", read_geometry=False)
        if "anomalies" in layers
        else pd.DataFrame()
    )
    grids = {}
    import sqlite3

    with sqlite3.connect(path) as db:
        rasters = db.execute(
            "SELECT table_name, description FROM gpkg_contents "
            "WHERE data_type = '2d-gridded-coverage'"
        ).fetchall()
    for table_name, description in rasters:
        channel, _, param_text = (description or "").partition(": ")
        with rasterio.open(f"GPKG:{path}:{table_name}") as src:
            values = src.read(1).astype(float)
            nodata = src.nodata
            t = src.transform
            spacing = float(t.a)
            east = t.c + spacing * (np.arange(src.width) + 0.5)
            north = t.f - spacing * (np.arange(src.height) + 0.5)
        if nodata is not None:
            values[values == np.float32(nodata)] = np.nan
        grids[channel or table_name] = Grid(
            values,
            east,
            north,
            spacing,
            crs=crs,
            channel=channel or table_name,
            parameters=json.loads(param_text) if param_text else {},
        )
    return GeoPackageContents(survey, correction, grids, fits, anomalies, meta)
