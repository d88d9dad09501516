"""Provenance of an export: the input's SHA-256, the parameters, and the table that holds them.

The processing parameters, the software version, the input file's SHA-256 and the
input-to-layer column mapping go in the table :data:`PROVENANCE_TABLE`
(:func:`write_provenance`), not in GDAL metadata, which GDAL would mirror into a
``.aux.xml`` beside the file.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = [
    "PROVENANCE_TABLE",
    "input_sha256",
    "parameters_record",
    "read_provenance",
    "sha256_of",
    "write_provenance",
]

#: The GeoPackage table of the provenance (key, value), registered in ``gpkg_extensions``.
PROVENANCE_TABLE = "cartgps_provenance"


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


def input_sha256(survey):
    """The input's SHA-256: as the reader hashed it (a pipe is read once), else from its file."""
    known = getattr(survey, "source_sha256", None)
    if known:
        return known
    source = getattr(survey, "source", None)
    return "" if source is None or not Path(source).is_file() else sha256_of(source)


def parameters_record(survey, correction, parameters):
    """The ``parameters`` provenance: the correction's, the column of each role, the caller's."""
    return {
        **correction.parameters,
        "roles": dict(getattr(survey, "roles", {}) or {}),
        **(parameters or {}),
    }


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
    >>> write_provenance(p, {"qgis_project": "p"})  # adds a key; the extension stays one row
    >>> read_provenance(p)
    {'crs': 'EPSG:32616', 'qgis_project': 'p'}
    >>> sqlite3.connect(p).execute("SELECT count(*) FROM gpkg_extensions").fetchone()
    (1,)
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
        # once: UNIQUE does not hold where column_name is NULL, so OR IGNORE would not do
        db.execute(
            """INSERT INTO gpkg_extensions
               (table_name, column_name, extension_name, definition, scope)
               SELECT ?, NULL, ?, ?, 'write-only' WHERE NOT EXISTS
               (SELECT 1 FROM gpkg_extensions WHERE table_name = ? AND extension_name = ?)""",
            (
                PROVENANCE_TABLE,
                PROVENANCE_TABLE,
                "cartgps: provenance of the export as (key, value) text rows: "
                "cartgps_version, parameters (JSON), input_path, input_sha256, input_format, "
                "column_mapping (JSON), crs, qc (JSON: the field QC figures), qgis_project",
                PROVENANCE_TABLE,
                PROVENANCE_TABLE,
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
