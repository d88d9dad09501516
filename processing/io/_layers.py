"""The vector layers of an export: ``fixes`` (every input row), tracks, segments and points.

The ``fixes`` layer starts with :data:`FIXES_COLUMNS` and carries every input column
(:func:`fixes_table`); see DESIGN.md, "The GeoPackage", for the naming of carried
columns. Layers are written as GeoPackage :data:`GPKG_VERSION`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

__all__ = [
    "FIXES_COLUMNS",
    "GPKG_VERSION",
    "VECTOR_LAYERS",
    "fixes_frame",
    "fixes_table",
    "points_layer",
    "polygons_layer",
    "segments_layer",
    "track_layer",
    "write_fixes",
    "write_vector",
]

#: The vector layers of every export, in the order they are written.
VECTOR_LAYERS = (
    "fixes",
    "track_raw",
    "track_corrected",
    "segments",
    "anomalies",
    "dipole_fits",
    "targets",
)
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

    frame, mapping = fixes_frame(survey, correction)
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


def fixes_frame(survey, correction):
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


def write_fixes(path, frame, crs_wkt):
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


def track_layer(survey, east, north, crs):
    """One multi-line per survey line, broken where fixes are missing or the sensor changes."""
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
    step = np.arange(n)  # row number; within its sensor's rows for a towed array
    sensor = survey.get("sensor")
    if sensor is not None:  # a towed array: each sensor's track is a part of its own
        sensor = pd.factorize(pd.Series(sensor).astype(str))[0]
        for code in np.unique(sensor):
            mine = sensor == code
            step[mine] = np.arange(int(mine.sum()))
        idx = idx[np.lexsort((idx, sensor[idx]))]
    cut = np.ones(idx.size, dtype=bool)
    cut[1:] = (np.diff(step[idx]) != 1) | (codes[idx][1:] != codes[idx][:-1])
    if sensor is not None:
        cut[1:] |= sensor[idx][1:] != sensor[idx][:-1]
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


def segments_layer(survey, correction, crs):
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


def points_layer(table, east_col, north_col, crs):
    import geopandas
    import shapely

    table = pd.DataFrame() if table is None else table.reset_index(drop=True)
    if len(table) == 0:
        return geopandas.GeoDataFrame(table, geometry=[], crs=crs)
    geoms = shapely.points(table[east_col].to_numpy(float), table[north_col].to_numpy(float))
    return geopandas.GeoDataFrame(table, geometry=geoms, crs=crs)


def polygons_layer(table, crs):
    """A polygon layer of a table whose ``geometry`` column holds shapely polygons."""
    import geopandas

    table = pd.DataFrame() if table is None else table.reset_index(drop=True)
    geoms = table["geometry"].to_list() if "geometry" in table else []
    attributes = table.drop(columns="geometry", errors="ignore")
    return geopandas.GeoDataFrame(attributes, geometry=geoms, crs=crs)


def write_vector(path, name, layer, metadata=None):
    import pyogrio

    geometry_type = {
        "fixes": "Point",
        "anomalies": "Point",
        "dipole_fits": "Point",
        "coverage_gaps": "Polygon",
        "targets": "Point",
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
