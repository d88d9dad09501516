"""GeoPackage writer: the survey's hand-off to QGIS.

Layers written so far: ``fixes``, one point per input row at its corrected
position. Every write builds the whole file under a temporary name in the
output's folder and renames it into place, so an interrupted export leaves any
previous file intact. The processing parameters, the software version, the
input file's SHA-256 and the input-to-layer column mapping go in the
GeoPackage metadata (``gpkg_metadata``).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import OutputError

__all__ = [
    "FIXES_COLUMNS",
    "GPKG_VERSION",
    "fixes_table",
    "sha256_of",
    "write_geopackage",
]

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
# Names GDAL itself uses in a GeoPackage layer; an input column may not take them.
_RESERVED = ("fid", "geom")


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


def _carried_names(survey):
    """Map each carried input column to its layer name, case-insensitively unique.

    The columns that supplied easting/northing travel as ``easting_raw`` and
    ``northing_raw``; latitude/longitude travel as ``latitude``/``longitude``.
    Any other name that collides with a layer column gets the suffix ``_input``.
    """
    roles = survey.roles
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

    mapping = _carried_names(survey)
    n = len(survey)
    east = np.asarray(correction.easting, dtype=float)
    north = np.asarray(correction.northing, dtype=float)
    columns = {
        "fix_id": np.arange(n, dtype=np.int64),
        "has_fix": survey.has_fix,
        "easting_raw": survey.easting,
        "northing_raw": survey.northing,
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
    ok = np.isfinite(east) & np.isfinite(north)
    geometry = np.full(n, None, dtype=object)
    geometry[ok] = shapely.points(east[ok], north[ok])
    layer = geopandas.GeoDataFrame(frame, geometry=geometry, crs=survey.crs.to_wkt())
    return layer, {str(k): v for k, v in mapping.items()}


def _check_output(path, survey, overwrite):
    path = Path(path)
    if path.suffix.lower() != ".gpkg":
        raise OutputError(
            "the output must be a GeoPackage", path=path, fix="give a file name ending in .gpkg"
        )
    source = getattr(survey, "source", None)
    if source is not None and Path(source).exists() and path.exists():
        if os.path.samefile(source, path):
            raise OutputError(
                "the output is the input file; cartgps never writes over its input",
                path=path,
                fix="choose another output name",
            )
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


def write_geopackage(
    path, survey, correction, grids=None, fits=None, *, parameters=None, overwrite=False
):
    """Write a survey and its correction to one GeoPackage for QGIS.

    Parameters
    ----------
    path : str or Path
        Output ``.gpkg``. Never the input file; an existing file is replaced
        only with ``overwrite=True``.
    survey : Survey
        The survey as read.
    correction : Correction
        Its correction.
    grids, fits : optional
        Gridded channels and dipole fits (written by later layers; ignored when None).
    parameters : dict, optional
        Processing parameters to record as provenance (the correction's own are
        always recorded).
    overwrite : bool
        Replace an existing output.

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
    """
    import pyogrio

    from . import __version__

    path = _check_output(path, survey, overwrite)
    layer, mapping = fixes_table(survey, correction)
    source = getattr(survey, "source", None)
    provenance = {
        "cartgps_version": __version__,
        "parameters": json.dumps({**correction.parameters, **(parameters or {})}, default=str),
        "input_path": "" if source is None else str(source),
        "input_sha256": "" if source is None or not Path(source).is_file() else sha256_of(source),
        "input_format": getattr(survey, "format", ""),
        "column_mapping": json.dumps(mapping),
    }
    tmp = path.with_name(f".{path.stem}.partial-{os.getpid()}.gpkg")
    try:
        pyogrio.write_dataframe(
            layer,
            tmp,
            layer="fixes",
            driver="GPKG",
            dataset_options={"VERSION": GPKG_VERSION},
            dataset_metadata=provenance,
        )
        os.replace(tmp, path)
    finally:
        for leftover in (tmp, Path(f"{tmp}-wal"), Path(f"{tmp}-shm")):
            if leftover.exists():
                leftover.unlink()
    return path
