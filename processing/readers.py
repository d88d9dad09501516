"""Read survey files into a :class:`~processing.survey.Survey`.

One entry point, :func:`read_survey`, sniffs the format from the file's
content (the extension is only a hint), maps input columns to canonical roles
by case-insensitive aliases, projects geographic coordinates once to a
projected CRS, and checks the input, raising a
:class:`~processing.errors.SurveyError` subclass that names the file, the line
(1-based, as an editor shows it) or the column, the rule and the fix.

Formats (:data:`FORMATS`):

``"delimited"``
    Comma, semicolon, tab or whitespace separated text, with or without a
    UTF-8 byte-order mark, with ``#``, ``//`` or ``%`` comment lines.
``"geosoft-xyz"``
    Geosoft XYZ: ``/`` comment lines (the last one before the data names the
    columns), ``Line N`` / ``Tie N`` block lines, dummies ``*`` and ``-1e32``.
``"nmea"``
    NMEA 0183 logs: one row per GGA sentence, dates from RMC sentences.
``"geonics-r31"``, ``"geonics-r61"``
    Geonics EM31 / EM61-MK2 logger dumps with embedded NMEA GGA sentences.
``"vector"``
    GeoPackage or shapefile point layers (read with :mod:`pyogrio`).

Every input row is kept, in order. A row without a usable fix keeps NaN
easting/northing and ``has_fix`` False; it is never dropped nor interpolated
through.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyproj

from .errors import ColumnError, FormatError, ValueRangeError
from .survey import ROLES, Survey

__all__ = [
    "read_survey",
    "FORMATS",
    "ALIASES",
    "LOCAL_CRS_WKT",
    "MAX_INTERP_GAP_S",
    "MAX_NEAREST_S",
    "project_lonlat",
    "utm_crs_for",
]

#: The formats :func:`read_survey` recognises, the value of ``Survey.format``.
FORMATS = ("delimited", "geosoft-xyz", "nmea", "geonics-r31", "geonics-r61", "vector")

#: Role -> accepted input column names (matched case-insensitively, in order).
ALIASES = {
    "easting": ("Easting", "X", "E"),
    "northing": ("Northing", "Y", "N"),
    "latitude": ("Latitude", "Lat"),
    "longitude": ("Longitude", "Lon", "Long"),
    "elevation": ("Elevation", "Z", "Alt", "Height", "Upward"),
    "time": ("Time", "GPS_Time", "Timestamp"),
    "line": ("Line", "Pass", "Track"),
    "roll": ("Roll",),
    "pitch": ("Pitch",),
    "heading": ("Heading", "Yaw"),
}

#: A local engineering CRS in metres, for projected text input with no CRS known.
LOCAL_CRS_WKT = (
    'ENGCRS["Local survey grid (metres)",EDATUM["Local survey datum"],CS[Cartesian,2],'
    'AXIS["easting (E)",east,ORDER[1],LENGTHUNIT["metre",1]],'
    'AXIS["northing (N)",north,ORDER[2],LENGTHUNIT["metre",1]]]'
)

#: Geonics readers: two valid fixes further apart than this (s) are not interpolated between.
MAX_INTERP_GAP_S = 3.0
#: Geonics readers: a reading outside every bracketing pair takes the nearest valid
#: fix only within this logger time (s).
MAX_NEAREST_S = 1.0

#: Running-median window (fixes) of the logger-counter -> UTC offset.
_OFFSET_WINDOW = 9
_COORD_ROLES = ("easting", "northing", "latitude", "longitude")
_NUMERIC_ROLES = ("easting", "northing", "latitude", "longitude", "elevation") + (
    "roll",
    "pitch",
    "heading",
)
_COMMENT_RE = re.compile(r"^[ \t]*(?:#|//|%)", re.MULTILINE)
_TOD_RE = re.compile(r"^\s*(\d{1,2}):(\d{2})(?::(\d{2}(?:\.\d*)?))?\s*$")
_SNIFF_BYTES = 1 << 16
_WGS84 = "EPSG:4326"


# --------------------------------------------------------------------------- entry point


def read_survey(path, *, crs=None, columns=None, progress=None):
    r"""Read a survey file into a :class:`~processing.survey.Survey`.

    Parameters
    ----------
    path : str or Path
        The survey file; opened for reading only. Its format is sniffed from
        its content (see :data:`FORMATS`).
    crs : str, int or pyproj.CRS, optional
        Anything :meth:`pyproj.CRS.from_user_input` accepts. For geographic
        input (latitude/longitude, NMEA, Geonics) the target projected CRS;
        by default the WGS 84 UTM zone holding the data. For projected input
        (easting/northing), the CRS of those coordinates; by default the
        layer CRS for vector files and a local engineering CRS in metres
        (:data:`LOCAL_CRS_WKT`) for text files.
    columns : dict of str to str, optional
        Canonical role -> input column name, overriding :data:`ALIASES`
        (roles as in :data:`processing.survey.ROLES`).
    progress : callable, optional
        Called as ``progress(fraction)`` with a fraction in [0, 1] as the
        reading advances.

    Returns
    -------
    Survey
        One row per input row, in input order. ``fixes`` holds ``easting``
        and ``northing`` (m), ``has_fix``, and when present ``elevation``
        (m), ``time`` (s; UTC epoch seconds when a date is known, else
        seconds as given or seconds of day), ``line``, ``roll``, ``pitch``,
        ``heading`` (degrees), ``latitude`` and ``longitude`` (degrees, WGS
        84, geographic input only). ``table`` carries every input column.

    Raises
    ------
    FormatError
        Missing, empty, binary or unreadable file.
    ColumnError
        Missing, duplicated or ill-typed columns.
    ValueRangeError
        Infinite coordinates, latitude beyond ±90° or longitude beyond ±180°.
    TooFewFixesError
        Fewer than two rows with a usable fix.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "track.csv").write_text(
    ...     "Latitude;Longitude;EM61\n0.0;-87.0;1.5\n0.0001;-87.0;2.5\n")
    >>> survey = read_survey(folder / "track.csv")
    >>> survey.crs.to_epsg(), survey.format
    (32616, 'delimited')
    >>> survey.easting.round(3).tolist(), survey.northing.round(3).tolist()
    ([500000.0, 500000.0], [0.0, 11.053])
    >>> survey.roles
    {'latitude': 'Latitude', 'longitude': 'Longitude'}
    """
    path = Path(path)
    report = progress if callable(progress) else (lambda fraction: None)
    columns = _check_columns_arg(columns, path)
    target = None if crs is None else _check_crs(crs, path)
    if not path.exists():
        raise FormatError(
            "the file does not exist", path=path, fix="check the path and the file name"
        )
    if path.is_dir():
        raise FormatError("this is a folder, not a survey file", path=path, fix="name a file")
    fmt = _sniff(path)
    report(0.1)
    if fmt == "vector":
        survey = _read_vector(path, target, columns)
    else:
        data = _read_bytes(path)
        report(0.3)
        if fmt == "geonics":
            survey = _read_geonics(path, data, target)
        elif fmt == "nmea":
            survey = _read_nmea(path, _decode(path, data), target)
        elif fmt == "geosoft-xyz":
            survey = _read_geosoft(path, _decode(path, data), target, columns)
        else:
            survey = _read_delimited(path, _decode(path, data), target, columns)
    report(1.0)
    return survey


# --------------------------------------------------------------------------- helpers: CRS


def utm_crs_for(longitude, latitude):
    """The WGS 84 UTM zone CRS holding most of the given points.

    Parameters
    ----------
    longitude, latitude : array_like
        Degrees (WGS 84). NaN entries are ignored.

    Returns
    -------
    pyproj.CRS
        The UTM zone whose area of use holds the centre of the points' bounds
        (found with :func:`pyproj.database.query_utm_crs_info`), northern
        zone on the equator; Universal Polar Stereographic north/south
        (EPSG:32661/32761) beyond the UTM limits (84° N, 80° S).

    Examples
    --------
    >>> utm_crs_for([-87.0], [0.0]).to_epsg()
    32616
    """
    from pyproj.aoi import AreaOfInterest
    from pyproj.database import query_utm_crs_info

    lon = np.asarray(longitude, float)
    lat = np.asarray(latitude, float)
    ok = np.isfinite(lon) & np.isfinite(lat)
    west, east = float(lon[ok].min()), float(lon[ok].max())
    south, north = float(lat[ok].min()), float(lat[ok].max())
    clon, clat = (west + east) / 2, (south + north) / 2
    if clat > 84.0:
        return pyproj.CRS.from_epsg(32661)
    if clat < -80.0:
        return pyproj.CRS.from_epsg(32761)
    infos = query_utm_crs_info(
        datum_name="WGS 84",
        area_of_interest=AreaOfInterest(
            west_lon_degree=west,
            south_lat_degree=max(south, -80.0),
            east_lon_degree=east,
            north_lat_degree=min(north, 84.0),
        ),
    )
    hemisphere = "N" if clat >= 0 else "S"

    def score(info):
        area = info.area_of_use
        inside = area.west <= clon <= area.east and area.south <= clat <= area.north
        return (not inside, not info.name.endswith(hemisphere))

    best = sorted(infos, key=score)[0]
    return pyproj.CRS.from_authority(best.auth_name, best.code)


def project_lonlat(longitude, latitude, crs):
    """Project WGS 84 longitude/latitude to easting/northing in ``crs``.

    Parameters
    ----------
    longitude, latitude : array_like
        Degrees (WGS 84); NaN stays NaN.
    crs : pyproj.CRS
        The projected target CRS.

    Returns
    -------
    easting, northing : numpy.ndarray
        Metres in ``crs``; NaN where the projection cannot handle the point.

    Examples
    --------
    >>> e, n = project_lonlat([-87.0], [0.0], pyproj.CRS("EPSG:32616"))
    >>> round(float(e[0]), 6), round(float(n[0]), 6)
    (500000.0, 0.0)
    """
    lon = np.asarray(longitude, float)
    lat = np.asarray(latitude, float)
    transformer = pyproj.Transformer.from_crs(_WGS84, crs, always_xy=True)
    with np.errstate(invalid="ignore"):
        east, north = transformer.transform(lon, lat, errcheck=False)
    east = np.asarray(east, float).copy()
    north = np.asarray(north, float).copy()
    bad = ~(np.isfinite(east) & np.isfinite(north))
    east[bad] = np.nan
    north[bad] = np.nan
    return east, north


def _check_crs(crs, path):
    try:
        target = pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError as exc:
        raise ValueRangeError(
            f"the CRS {crs!r} is not one pyproj knows ({exc})",
            path=path,
            fix="pass an EPSG code such as 'EPSG:32616' or a WKT string",
        ) from None
    if target.is_geographic:
        raise ValueRangeError(
            f"the target CRS must be projected, got geographic {target.name}",
            path=path,
            fix="pass a projected CRS such as a UTM zone, or omit crs to use the UTM zone",
        )
    return target


def _check_columns_arg(columns, path):
    if columns is None:
        return {}
    if not isinstance(columns, dict):
        raise ColumnError(
            f"columns must map roles to column names, got {type(columns).__name__}",
            path=path,
            fix="pass e.g. columns={'easting': 'X_m', 'northing': 'Y_m'}",
        )
    unknown = [role for role in columns if role not in ROLES]
    if unknown:
        raise ColumnError(
            f"unknown role(s) {', '.join(map(repr, unknown))} in columns=; "
            f"the roles are {', '.join(ROLES)}",
            path=path,
            fix="use one of those role names as the key",
        )
    return {role: str(name) for role, name in columns.items() if name is not None}


# --------------------------------------------------------------------------- sniffing


def _read_bytes(path):
    try:
        with open(path, "rb") as handle:
            return handle.read()
    except OSError as exc:
        raise FormatError(
            f"the file cannot be read ({exc.strerror})", path=path, fix="check its permissions"
        ) from None


def _sniff(path):
    try:
        with open(path, "rb") as handle:
            head = handle.read(_SNIFF_BYTES)
    except OSError as exc:
        raise FormatError(
            f"the file cannot be read ({exc.strerror})", path=path, fix="check its permissions"
        ) from None
    suffix = path.suffix.lower()
    if head.startswith(b"SQLite format 3\x00") or suffix in (".gpkg", ".shp", ".fgb", ".geojson"):
        return "vector"
    if head[:4] == b"\x00\x00\x27\x0a":  # shapefile main-file magic
        return "vector"
    if not head.strip():
        raise FormatError(
            "the file is empty", path=path, fix="export the survey again, with its data rows"
        )
    if b"\x00" in head:
        raise FormatError(
            "the file holds binary data (NUL bytes), not survey text",
            path=path,
            fix="export the survey as CSV, Geosoft XYZ, NMEA, a Geonics dump or a GeoPackage",
        )
    first = head.lstrip(b"\xef\xbb\xbf").lstrip()[:8].upper()
    if re.match(rb"(EM31|EM61|NAV31|EM38|EM34)", first):
        return "geonics"
    text = head.decode("latin-1")
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()][:40]
    if lines and sum(bool(re.search(r"\$[A-Z]{2}[A-Z]{3},", ln)) for ln in lines) >= max(
        1, len(lines) // 2
    ):
        return "nmea"
    if any(re.match(r"^/(?!/)", ln) for ln in lines[:20]) or any(
        re.match(r"^(line|tie)\s+\S+\s*$", ln, re.IGNORECASE) for ln in lines[:5]
    ):
        return "geosoft-xyz"
    return "delimited"


def _decode(path, data):
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        first_error = exc
    try:
        text = data.decode("cp1252")
    except UnicodeDecodeError:
        text = None
    if text is not None:
        control = sum(1 for ch in text[:_SNIFF_BYTES] if ord(ch) < 32 and ch not in "\t\r\n\f")
        if control == 0:
            return text
    line = data[: first_error.start].count(b"\n") + 1
    raise FormatError(
        f"the file is not text: byte 0x{data[first_error.start]:02x} cannot be decoded as "
        "UTF-8 or Windows-1252",
        path=path,
        row=line,
        fix="export the survey as UTF-8 text",
    )


# --------------------------------------------------------------------------- delimited text


def _split_header(line, sep):
    if sep is None:
        fields = line.split()
    else:
        fields = line.split(sep)
    return [f.strip().strip('"').strip("'").strip() for f in fields]


def _choose_separator(sample_lines):
    best = None
    for sep in ("\t", ";", ","):
        counts = [ln.count(sep) for ln in sample_lines]
        if counts and counts[0] > 0 and len(set(counts)) == 1:
            if best is None or counts[0] > best[1]:
                best = (sep, counts[0])
    if best is not None:
        return best[0]
    # header and data disagree (e.g. decimal commas): prefer tab, then semicolon
    for sep in ("\t", ";", ","):
        counts = [ln.count(sep) for ln in sample_lines]
        if counts and min(counts) > 0 and counts[0] == min(counts):
            return sep
    return None  # whitespace


def _read_delimited(path, text, crs, columns):
    lines = text.splitlines()
    content = [i for i, ln in enumerate(lines[:2000]) if ln.strip() and not _COMMENT_RE.match(ln)]
    if not content:
        raise FormatError(
            "the file holds only comments or blank lines, no header nor data",
            path=path,
            fix="export the survey again, with a header line and its data rows",
        )
    header_index = content[0]
    sample = [lines[i] for i in content[:20]]
    sep = _choose_separator(sample)
    names = _split_header(lines[header_index], sep)
    _check_header(path, names, header_index + 1)
    decimal = "."
    if sep == ";" and len(content) > 1:
        data_line = lines[content[1]]
        if re.search(r"(^|;)\s*-?\d+,\d+\s*(;|$)", data_line) and "." not in data_line:
            decimal = ","
    if len(content) == 1:
        raise FormatError(
            f"the file has a header ({', '.join(names)}) but no data rows",
            path=path,
            row=header_index + 1,
            fix="export the survey again with its data rows",
        )
    comment_rows = [
        text.count("\n", 0, m.start()) for m in _COMMENT_RE.finditer(text) if m.start() >= 0
    ]
    skip = sorted({r for r in comment_rows if r > header_index} | set(range(header_index)))
    try:
        table = pd.read_csv(
            io.StringIO(text),
            sep=r"\s+" if sep is None else sep,
            skiprows=skip,
            header=0,
            decimal=decimal,
            skipinitialspace=sep is not None,
            low_memory=False,
            engine="c",
        )
    except (pd.errors.ParserError, ValueError) as exc:
        raise FormatError(
            f"the rows do not split into the header's {len(names)} columns ({exc})",
            path=path,
            fix="check the separator and quoting of that line",
        ) from None
    table.columns = names if len(names) == table.shape[1] else [str(c) for c in table.columns]

    def line_of(rows):
        return _data_line_numbers(lines, header_index, rows)

    return _build_survey(path, table, crs, columns, line_of, fmt="delimited", parse=True)


def _data_line_numbers(lines, header_index, rows):
    """1-based file line numbers of the given 0-based data rows (error path only)."""
    wanted = sorted(set(int(r) for r in rows))
    found = {}
    k = -1
    j = 0
    for i in range(header_index + 1, len(lines)):
        ln = lines[i]
        if not ln.strip() or _COMMENT_RE.match(ln):
            continue
        k += 1
        while j < len(wanted) and wanted[j] == k:
            found[k] = i + 1
            j += 1
        if j == len(wanted):
            break
    return [found.get(int(r)) for r in rows]


def _check_header(path, names, line):
    seen = {}
    for name in names:
        key = name.lower()
        if key in seen:
            raise ColumnError(
                f"the column names '{seen[key]}' and '{name}' repeat (names are compared "
                "ignoring case, as GeoPackage does)",
                path=path,
                row=line,
                column=name,
                fix="rename one of them in the header line",
            )
        seen[key] = name
    empty = [i + 1 for i, n in enumerate(names) if not n]
    if empty and len(names) > 1:
        raise ColumnError(
            f"header field {empty[0]} has no name",
            path=path,
            row=line,
            fix="name every column in the header line",
        )


# --------------------------------------------------------------------------- Geosoft XYZ


def _read_geosoft(path, text, crs, columns):
    lines = text.splitlines()
    header = None
    label = None
    data_lines, data_numbers, labels = [], [], []
    last_comment = None
    for i, raw in enumerate(lines):
        ln = raw.strip()
        if not ln:
            continue
        if ln.startswith("/"):
            last_comment = (i + 1, ln.lstrip("/").split())
            continue
        match = re.match(r"^(line|tie)\s+(\S+)\s*$", ln, re.IGNORECASE)
        if match:
            label = ("L" if match.group(1).lower() == "line" else "T") + match.group(2)
            continue
        if header is None:
            if last_comment is None or not last_comment[1]:
                raise ColumnError(
                    "no '/' comment line names the columns before the first data line",
                    path=path,
                    row=i + 1,
                    fix="add a header comment such as '/ X Y Z EM61' before the data",
                )
            header_line, header = last_comment
            _check_header(path, header, header_line)
        data_lines.append(ln)
        data_numbers.append(i + 1)
        labels.append(label)
    if header is None:
        raise FormatError(
            "the Geosoft XYZ file has no data lines",
            path=path,
            fix="export the survey again with its data rows",
        )
    try:
        table = pd.read_csv(
            io.StringIO("\n".join(data_lines)),
            sep=r"\s+",
            header=None,
            names=header,
            na_values=["*"],
            engine="c",
            low_memory=False,
        )
    except (pd.errors.ParserError, ValueError) as exc:
        raise FormatError(
            f"the data lines do not split into the header's {len(header)} columns ({exc})",
            path=path,
            fix="check the header comment line names every column",
        ) from None
    for name in table.columns:
        col = table[name]
        if pd.api.types.is_float_dtype(col):
            dummy = np.isclose(col.to_numpy(float), -1e32, rtol=1e-6, atol=0.0)
            if dummy.any():
                table[name] = col.mask(dummy)
    if "line" not in {c.lower() for c in table.columns}:
        table.insert(0, "Line", pd.array(labels, dtype=object))

    def line_of(rows):
        return [data_numbers[int(r)] for r in rows]

    return _build_survey(path, table, crs, columns, line_of, fmt="geosoft-xyz", parse=True)


# --------------------------------------------------------------------------- tables -> Survey


def _assign_roles(path, table, columns, *, coords_fixed=False):
    names = [str(c) for c in table.columns]
    lower = {}
    for name in names:
        lower.setdefault(name.lower(), name)
    roles = {}
    for role, name in columns.items():
        if name not in names:
            match = lower.get(name.lower())
            if match is None:
                raise ColumnError(
                    f"columns= names '{name}' for the role '{role}', but the file has no such "
                    f"column; the columns found are {', '.join(names)}",
                    path=path,
                    column=name,
                    fix="name one of the columns found",
                )
            name = match
        roles[role] = name
    used = set(roles.values())
    for role, aliases in ALIASES.items():
        if role in roles or (coords_fixed and role in _COORD_ROLES):
            continue
        for alias in aliases:
            name = lower.get(alias.lower())
            if name is not None and name not in used:
                roles[role] = name
                used.add(name)
                break
    has_en = "easting" in roles and "northing" in roles
    has_ll = "latitude" in roles and "longitude" in roles
    if not (has_en or has_ll):
        accepted = "; ".join(f"{role}: {'/'.join(ALIASES[role])}" for role in _COORD_ROLES)
        raise ColumnError(
            f"no coordinate columns: found {', '.join(names)}; accepted (any case) {accepted}",
            path=path,
            fix="rename the coordinate columns, or name them with columns={'easting': ..., "
            "'northing': ...} (--easting-col/--northing-col on the command line)",
        )
    if not has_en:
        roles.pop("easting", None)
        roles.pop("northing", None)
    return {role: roles[role] for role in ROLES if role in roles}


def _numeric_or_error(path, table, name, line_of, *, strict):
    """A column as float; text cells raise ColumnError (always when ``strict``)."""
    col = table[name]
    if pd.api.types.is_bool_dtype(col):
        return col.to_numpy(float)
    if pd.api.types.is_numeric_dtype(col):
        return col.to_numpy(float)
    values = pd.to_numeric(col, errors="coerce")
    present = col.notna() & (col.astype(str).str.strip() != "")
    bad = present & values.isna()
    n_bad = int(bad.sum())
    if n_bad == 0:
        return values.to_numpy(float)
    if not strict and n_bad > 0.1 * int(present.sum()):
        return None  # a genuine text column
    row = int(np.flatnonzero(bad.to_numpy())[0])
    line = line_of([row])[0]
    value = str(col.iloc[row])
    kind = "a coordinate" if name in table.attrs.get("_coords", ()) else "a numeric"
    raise ColumnError(
        f"text {value!r} in {kind} column ({n_bad} such cell(s) of {int(present.sum())})",
        path=path,
        row=line,
        column=name,
        fix="correct or blank that cell (a blank cell is read as no value)",
    )


def _check_text_columns(path, table, roles, line_of):
    """Mostly numeric columns with a few text cells are errors; text columns stay text."""
    used = set(roles.values())
    for name in table.columns:
        if name in used:
            continue
        col = table[name]
        if pd.api.types.is_numeric_dtype(col) or pd.api.types.is_bool_dtype(col):
            continue
        if pd.api.types.is_datetime64_any_dtype(col):
            continue
        _numeric_or_error(path, table, name, line_of, strict=False)


def _parse_time(path, table, name, line_of):
    """Canonical time (float s) from a time column; datetimes are converted in ``table``."""
    col = table[name]
    if pd.api.types.is_datetime64_any_dtype(col):
        return _epoch_seconds(col)
    if pd.api.types.is_numeric_dtype(col):
        return col.to_numpy(float)
    numeric = pd.to_numeric(col, errors="coerce")
    present = col.notna() & (col.astype(str).str.strip() != "")
    if not (present & numeric.isna()).any():
        return numeric.to_numpy(float)
    text = col.astype(str).str.strip()
    tod = text.str.extract(_TOD_RE)
    is_tod = tod[0].notna()
    if bool(is_tod[present].all()):
        seconds = (
            tod[0].astype(float) * 3600.0
            + tod[1].astype(float) * 60.0
            + tod[2].astype(float).fillna(0.0)
        )
        return seconds.where(present).to_numpy(float)
    try:
        stamps = pd.to_datetime(col.where(present), utc=True, format="ISO8601")
    except (ValueError, TypeError):
        stamps = None
    if stamps is None:
        for row in np.flatnonzero(present.to_numpy()):
            try:
                pd.to_datetime(str(col.iloc[row]), utc=True, format="ISO8601")
            except (ValueError, TypeError):
                break
        else:  # pragma: no cover - mixed success would have parsed
            row = int(np.flatnonzero(present.to_numpy())[0])
        raise ColumnError(
            f"the time {str(col.iloc[row])!r} is neither seconds, an ISO 8601 date-time "
            "nor a time of day HH:MM:SS",
            path=path,
            row=line_of([int(row)])[0],
            column=name,
            fix="write times as seconds or as ISO 8601 (2024-05-01T12:00:00Z)",
        )
    table[name] = stamps
    return _epoch_seconds(stamps)


def _epoch_seconds(stamps):
    stamps = pd.Series(stamps)
    if stamps.dt.tz is None:
        stamps = stamps.dt.tz_localize("UTC")
    delta = stamps - pd.Timestamp("1970-01-01", tz="UTC")
    return (delta / pd.Timedelta(1, "s")).to_numpy(float)


def _build_survey(path, table, crs, columns, line_of, *, fmt, parse, layer_crs=None):
    table = table.reset_index(drop=True)
    if len(table) == 0:
        raise FormatError(
            "the file has a header but no data rows",
            path=path,
            fix="export the survey again with its data rows",
        )
    roles = _assign_roles(path, table, columns, coords_fixed=fmt == "vector")
    table.attrs["_coords"] = tuple(roles[r] for r in _COORD_ROLES if r in roles)
    fixes = {}
    for role in _NUMERIC_ROLES:
        if role in roles:
            fixes[role] = _numeric_or_error(path, table, roles[role], line_of, strict=True)
    if parse:
        _check_text_columns(path, table, roles, line_of)
    if "time" in roles:
        fixes["time"] = _parse_time(path, table, roles["time"], line_of)
    if "line" in roles:
        fixes["line"] = table[roles["line"]].to_numpy()
    table.attrs.pop("_coords", None)
    for role in _COORD_ROLES:
        if role in fixes:
            values = fixes[role]
            inf = np.isinf(values)
            if inf.any():
                row = int(np.flatnonzero(inf)[0])
                raise ValueRangeError(
                    f"infinite value in the {role} column",
                    path=path,
                    row=line_of([row])[0],
                    column=roles[role],
                    fix="correct or blank that cell",
                )
    for role, limit in (("latitude", 90.0), ("longitude", 180.0)):
        if role in fixes:
            with np.errstate(invalid="ignore"):
                out = np.abs(fixes[role]) > limit
            if out.any():
                row = int(np.flatnonzero(out)[0])
                raise ValueRangeError(
                    f"{role} {fixes[role][row]!r} is outside ±{limit:g} degrees",
                    path=path,
                    row=line_of([row])[0],
                    column=roles[role],
                    fix="check the column order (latitude/longitude swapped?) and the units "
                    "(decimal degrees)",
                )
    if "easting" in roles:
        east, north = fixes.pop("easting"), fixes.pop("northing")
        target = crs or layer_crs or pyproj.CRS.from_wkt(LOCAL_CRS_WKT)
        has_fix = np.isfinite(east) & np.isfinite(north)
    else:
        lat, lon = fixes["latitude"], fixes["longitude"]
        valid = np.isfinite(lat) & np.isfinite(lon) & ~((lat == 0.0) & (lon == 0.0))
        lat = np.where(valid, lat, np.nan)
        lon = np.where(valid, lon, np.nan)
        fixes["latitude"], fixes["longitude"] = lat, lon
        if not valid.any():
            east = north = np.full(len(table), np.nan)
            target = crs or pyproj.CRS.from_wkt(LOCAL_CRS_WKT)
        else:
            target = crs or utm_crs_for(lon, lat)
            east, north = project_lonlat(lon, lat, target)
        has_fix = np.isfinite(east) & np.isfinite(north)
    frame = pd.DataFrame({"easting": east, "northing": north, "has_fix": has_fix})
    for role in ROLES:
        if role in fixes:
            frame[role] = fixes[role]
    return Survey(frame, table=table, crs=target, roles=roles, source=path, format=fmt)


# --------------------------------------------------------------------------- NMEA


def _nmea_checksum_ok(sentence):
    """(body, ok) for ``$BODY*HH``; ok is None when no checksum is given."""
    star = sentence.rfind("*")
    if star < 0:
        return sentence[1:], None
    body = sentence[1:star]
    given = sentence[star + 1 : star + 3]
    value = 0
    for ch in body:
        value ^= ord(ch)
    try:
        return body, int(given, 16) == value
    except ValueError:
        return body, False


def _float(text):
    try:
        return float(text)
    except ValueError:
        return np.nan


def _nmea_angle(value, hemisphere, degree_digits):
    if not value:
        return np.nan
    try:
        degrees = float(value[:degree_digits])
        minutes = float(value[degree_digits:])
    except ValueError:
        return np.nan
    angle = degrees + minutes / 60.0
    return -angle if hemisphere in ("S", "W") else angle


def _nmea_tod(value):
    if len(value) < 6:
        return np.nan
    try:
        return int(value[0:2]) * 3600.0 + int(value[2:4]) * 60.0 + float(value[4:])
    except ValueError:
        return np.nan


def _parse_sentence(sentence):
    """A dict for GGA/RMC sentences, None for other or corrupt ones, False for bad checksums."""
    body, ok = _nmea_checksum_ok(sentence)
    if ok is False:
        return False
    fields = body.split(",")
    kind = fields[0][-3:]
    if kind == "GGA" and len(fields) >= 10:
        try:
            quality = int(fields[6]) if fields[6] else 0
        except ValueError:
            return None
        return {
            "kind": "GGA",
            "tod": _nmea_tod(fields[1]),
            "latitude": _nmea_angle(fields[2], fields[3], 2),
            "longitude": _nmea_angle(fields[4], fields[5], 3),
            "quality": quality,
            "satellites": int(fields[7]) if fields[7].isdigit() else -1,
            "hdop": _float(fields[8]) if fields[8] else np.nan,
            "altitude": _float(fields[9]) if fields[9] else np.nan,
            "geoid_separation": _float(fields[11]) if len(fields) > 11 and fields[11] else np.nan,
        }
    if kind == "RMC" and len(fields) >= 10:
        date = fields[9]
        if len(date) != 6 or not date.isdigit():
            return None
        day = pd.Timestamp(
            year=2000 + int(date[4:6]), month=int(date[2:4]), day=int(date[0:2]), tz="UTC"
        )
        return {"kind": "RMC", "tod": _nmea_tod(fields[1]), "date": day}
    return None


def _gga_dates(events):
    """Assign a UTC day to each GGA from the RMC sentences around it (midnight aware).

    ``events`` is the list of parsed GGA/RMC dicts in file order. Returns the
    day (Timestamp or None) of each GGA.
    """
    rmc_positions = [i for i, ev in enumerate(events) if ev["kind"] == "RMC"]
    days = []
    previous = None
    next_index = 0
    for ev in events:
        if ev["kind"] == "RMC":
            previous = ev
            next_index += 1
            continue
        ref = previous
        if ref is None and next_index < len(rmc_positions):
            ref = events[rmc_positions[next_index]]
        if ref is None or not np.isfinite(ev["tod"]) or not np.isfinite(ref["tod"]):
            days.append(None if ref is None else ref["date"])
            continue
        day = ref["date"]
        if ev["tod"] < ref["tod"] - 43200.0:
            day = day + pd.Timedelta(days=1)
        elif ev["tod"] > ref["tod"] + 43200.0:
            day = day - pd.Timedelta(days=1)
        days.append(day)
    return days


def _read_nmea(path, text, crs):
    events = []
    for raw in text.splitlines():
        start = raw.find("$")
        if start < 0:
            continue
        parsed = _parse_sentence(raw[start:].strip())
        if parsed:
            events.append(parsed)
    ggas = [ev for ev in events if ev["kind"] == "GGA"]
    if not ggas:
        raise FormatError(
            "the NMEA log holds no GGA sentence with a valid checksum",
            path=path,
            fix="log GGA sentences (position fixes) from the receiver",
        )
    days = _gga_dates(events)
    table = pd.DataFrame(
        {
            key: [ev[key] for ev in ggas]
            for key in (
                "tod",
                "latitude",
                "longitude",
                "quality",
                "satellites",
                "hdop",
                "altitude",
                "geoid_separation",
            )
        }
    )
    tod = table.pop("tod").to_numpy(float)
    if all(d is not None for d in days):
        stamps = pd.Series(
            pd.to_datetime([d.value for d in days], utc=True)
            + pd.to_timedelta(np.nan_to_num(tod), unit="s")
        ).where(np.isfinite(tod))
        table.insert(0, "time", stamps)
        seconds = _epoch_seconds(stamps)
    else:
        table.insert(0, "time", tod)
        seconds = tod
    return _gps_survey(path, table, seconds, crs, fmt="nmea")


def _gps_survey(path, table, seconds, crs, *, fmt, lat=None, lon=None, east=None, north=None):
    """A Survey from a table of GGA-derived rows (quality-0 and (0, 0) rows have no fix)."""
    if lat is None:
        quality = table["quality"].to_numpy()
        lat = table["latitude"].to_numpy(float)
        lon = table["longitude"].to_numpy(float)
        valid = (quality >= 1) & np.isfinite(lat) & np.isfinite(lon) & ~((lat == 0) & (lon == 0))
        lat = np.where(valid, lat, np.nan)
        lon = np.where(valid, lon, np.nan)
    ok = np.isfinite(lat) & np.isfinite(lon)
    if east is not None:
        target = crs
    elif ok.any():
        target = crs or utm_crs_for(lon, lat)
        east, north = project_lonlat(lon, lat, target)
    else:
        target = crs or pyproj.CRS.from_wkt(LOCAL_CRS_WKT)
        east = north = np.full(len(table), np.nan)
    frame = pd.DataFrame(
        {
            "easting": east,
            "northing": north,
            "has_fix": np.isfinite(east) & np.isfinite(north),
            "elevation": table["altitude"].to_numpy(float),
            "time": np.asarray(seconds, float),
            "latitude": lat,
            "longitude": lon,
        }
    )
    roles = {
        "latitude": "latitude",
        "longitude": "longitude",
        "elevation": "altitude",
        "time": "time",
    }
    if "line" in table and "line" in frame:
        roles["line"] = "line"
    return Survey(frame, table=table, crs=target, roles=roles, source=path, format=fmt)


# --------------------------------------------------------------------------- Geonics


def _read_geonics(path, data, crs):
    """Geonics EM31 (``.R31``) and EM61-MK2 (``.R61``) logger dumps.

    Framing (both instruments; see ``PITFALLS.md`` and pyEM31 by J. King): one
    record per line. ``@`` starts an NMEA sentence, ``#`` continues it (a
    ``T`` reading may sit between its records: it is a reading, not part of
    the sentence), ``!`` closes it with the logger's millisecond counter,
    ``*HH:MM:SS.sss counter`` relates the counter to the logger clock,
    ``Z DDMMYYYY HH:MM:SS`` gives the date, ``X$EVENT counter`` marks events
    (``CONN BREAK``, ``PAUSED``), ``L`` names the line, ``T`` is a reading.

    EM31 ``T`` record (23 characters): ``T``, a flag byte (range2 = bit value
    2, range3 = bit value 4), reading 1 in columns 2:7, reading 2 in columns
    7:12, the logger counter (ms) in columns 13:23. In the "both" component
    mode conductivity (mS/m) = reading 1 x (-0.25 for range2 & range3,
    -0.0025 for range2 only, -0.025 for range3 only, else NaN) and in-phase
    (ppt) = reading 2 x (-0.0025), rounded to 6 decimals, as pyEM31 does.

    EM61-MK2 ``T`` record: the layout follows the Geonics EM61MK2A manual
    (v2.20, Feb. 2005, appendix B.2 "Conversion factors"): four channel
    values DATA1..DATA4 and a RANGE of 1, 10 or 100, converted for the
    standard unit in mode 4 as ``channel (mV) = DATA x 4.8333 x 2 / RANGE``.
    The byte layout of the record (appendix B.1) could not be retrieved, so
    the reader takes: ``T``, a flag byte whose low two bits give the range
    (0 -> 1, 1 -> 10, 2 -> 100), DATA1..DATA4 as signed integers in columns
    2:8, 8:14, 14:20, 20:26, and the counter (ms) in columns 26:36. The
    current normalisation of B.2 is not applied (no current field is read).
    """
    text = data.decode("latin-1").replace("\r", "")
    lines = text.split("\n")
    head = lines[0].strip()
    if head.startswith("EM61"):
        kind = "r61"
    elif head.startswith(("EM31", "NAV31")):
        kind = "r31"
    else:
        raise FormatError(
            f"the Geonics instrument '{head[:8]}' is not supported (only EM31 and EM61-MK2)",
            path=path,
            row=1,
            fix="convert the file to CSV with the vendor's software",
        )
    component = head[18:19] if kind == "r31" else "0"
    readings, fixes, breaks = [], [], []
    date = None
    line_label = None
    sentence, sentence_line = None, None
    for number, raw in enumerate(lines[1:], start=2):
        if not raw:
            continue
        tag = raw[0]
        if tag == "T":
            readings.append((number, raw, line_label))
        elif tag == "@":
            sentence, sentence_line = [raw[1:]], number
        elif tag == "#":
            if sentence is not None:
                sentence.append(raw[1:])
        elif tag == "!":
            if sentence is not None:
                counter = _int(raw[1:])
                parsed = _parse_sentence("".join(sentence).strip())
                if parsed and parsed["kind"] == "GGA" and counter is not None:
                    parsed["counter"] = counter
                    parsed["line_number"] = sentence_line
                    fixes.append(parsed)
            sentence = None
        elif tag == "Z":
            match = re.match(r"Z\s*(\d{2})(\d{2})(\d{4})", raw)
            if match:
                day, month, year = (int(g) for g in match.groups())
                date = pd.Timestamp(year=year, month=month, day=day, tz="UTC")
        elif tag == "X":
            counter = _int(raw[-10:])
            if "CONN BREAK" in raw.upper() and counter is not None:
                breaks.append(counter)
        elif tag == "L":
            line_label = raw[1:].strip() or line_label
    if not readings:
        raise FormatError(
            "the Geonics file holds no reading ('T') records",
            path=path,
            fix="check that the logger recorded readings",
        )
    table = _decode_readings(path, readings, kind, component)
    counter = table["counter_ms"].to_numpy(float)
    fix_table = pd.DataFrame(fixes) if fixes else None
    seconds, stamps = _geonics_time(counter, fix_table, breaks, date)
    placed = _place_readings(counter, fix_table, crs)
    for key in ("latitude", "longitude", "altitude", "quality", "satellites", "hdop"):
        table[key] = placed[key]
    table.insert(table.columns.get_loc("counter_ms") + 1, "time", stamps)
    survey = _gps_survey(
        path,
        table,
        seconds,
        placed["crs"],
        fmt=f"geonics-{kind}",
        lat=placed["latitude"],
        lon=placed["longitude"],
        east=placed["easting"],
        north=placed["northing"],
    )
    if line_label is not None:
        survey.fixes["line"] = table["line"].to_numpy()
        survey.roles["line"] = "line"
    return survey


def _int(text):
    text = text.strip()
    return int(text) if text.isdigit() else None


def _decode_readings(path, readings, kind, component):
    flags, counters, values, labels = [], [], [], []
    for number, raw, label in readings:
        record = raw.ljust(36 if kind == "r61" else 23)
        try:
            if kind == "r31":
                fields = (int(record[2:7]), int(record[7:12]))
                counter = int(record[13:23])
            else:
                fields = tuple(int(record[a : a + 6]) for a in (2, 8, 14, 20))
                counter = int(record[26:36])
        except ValueError:
            raise FormatError(
                f"the reading record {raw.rstrip()!r} does not hold numbers where the "
                f"{'EM31' if kind == 'r31' else 'EM61-MK2'} layout puts them",
                path=path,
                row=number,
                fix="check the instrument in the first line matches the file",
            ) from None
        flags.append(ord(record[1]))
        values.append(fields)
        counters.append(counter)
        labels.append(label)
    flags = np.array(flags, dtype=np.int64)
    values = np.array(values, dtype=float)
    table = pd.DataFrame()
    if kind == "r31":
        range2 = (flags & 2) > 0
        range3 = (flags & 4) > 0
        factor = np.select(
            [range2 & range3, range2 & ~range3, ~range2 & range3],
            [-0.25, -0.0025, -0.025],
            default=np.nan,
        )
        if component != "0":
            factor = np.full(len(flags), np.nan)
        table["conductivity"] = np.round(values[:, 0] * factor, 6)
        table["inphase"] = np.round(values[:, 1] * -0.0025, 6)
    else:
        scale = np.select([(flags & 3) == 0, (flags & 3) == 1, (flags & 3) == 2], [1, 10, 100], 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            mv = values * 4.8333 * 2.0 / np.where(scale > 0, scale, np.nan)[:, None]
        for k in range(4):
            table[f"gate{k + 1}"] = np.round(mv[:, k], 6)
    table["range_flags"] = flags
    table["counter_ms"] = np.array(counters, dtype=np.int64)
    if any(label is not None for label in labels):
        table.insert(0, "line", pd.array(labels, dtype=object))
    return table


def _geonics_time(counter, fixes, breaks, date):
    """UTC seconds and timestamps of each reading, from the GGA times.

    The offset between GGA UTC time of day and logger counter is taken per fix,
    smoothed by a running median over :data:`_OFFSET_WINDOW` fixes within each
    stretch between ``CONN BREAK`` events (robust to single bad GGA times, to
    clock drift, and to steps: in ``041118A.R31`` the receiver steps its UTC by
    2 s at 18:23:51, away from any CONN BREAK), and each reading takes the
    offset of the nearest fix of its stretch (of any stretch if its own has none).
    """
    n = len(counter)
    seconds = np.full(n, np.nan)
    if fixes is None:
        return seconds, seconds.copy()
    order = np.argsort(fixes["counter"].to_numpy(), kind="stable")
    fc = fixes["counter"].to_numpy(float)[order]
    tod = fixes["tod"].to_numpy(float)[order]
    ok = np.isfinite(tod)
    if not ok.any():
        return seconds, seconds.copy()
    fc, tod = fc[ok], tod[ok]
    raw = tod - fc / 1000.0
    raw = raw + 86400.0 * np.round((raw[0] - raw) / 86400.0)  # midnight roll-over
    edges = np.array(sorted(breaks), float)
    fix_seg = np.searchsorted(edges, fc, side="right")
    read_seg = np.searchsorted(edges, counter, side="right")
    smooth = np.empty_like(raw)
    for seg in np.unique(fix_seg):
        mask = fix_seg == seg
        smooth[mask] = (
            pd.Series(raw[mask]).rolling(_OFFSET_WINDOW, center=True, min_periods=1).median()
        ).to_numpy()
    offset = np.empty(n)
    for seg in np.unique(read_seg):
        rows = read_seg == seg
        pool = np.flatnonzero(fix_seg == seg)
        if pool.size == 0:
            pool = np.arange(len(fc))
        k = np.searchsorted(fc[pool], counter[rows])
        lo = pool[np.clip(k - 1, 0, pool.size - 1)]
        hi = pool[np.clip(k, 0, pool.size - 1)]
        pick = np.where(np.abs(fc[hi] - counter[rows]) < np.abs(counter[rows] - fc[lo]), hi, lo)
        offset[rows] = smooth[pick]
    day0 = 0.0 if date is None else date.value / 1e9
    seconds = day0 + offset + counter / 1000.0
    if date is None:
        return seconds, seconds.copy()
    stamps = pd.Series(pd.to_datetime(np.round(seconds * 1000.0).astype(np.int64), unit="ms"))
    return seconds, stamps.dt.tz_localize("UTC")


def _place_readings(counter, fixes, crs):
    """Position readings by interpolation in logger time between valid bracketing fixes.

    Interpolates (in easting/northing of ``crs`` or of the UTM zone) between the
    two valid fixes (quality >= 1, not (0, 0)) bracketing a reading when they are
    at most :data:`MAX_INTERP_GAP_S` apart and no invalid fix lies between them;
    otherwise takes the nearest valid fix within :data:`MAX_NEAREST_S`, else
    leaves the reading without a fix. Attributes (quality, satellites, hdop) are
    those of the fix nearer in time; altitude is interpolated like the position.
    """
    n = len(counter)
    out = {
        key: np.full(n, np.nan)
        for key in ("latitude", "longitude", "altitude", "quality", "satellites", "hdop")
    }
    out["easting"] = out["northing"] = None
    out["crs"] = crs
    if fixes is None or len(fixes) == 0:
        return out
    fixes = fixes.sort_values("counter", kind="stable").reset_index(drop=True)
    fc = fixes["counter"].to_numpy(float) / 1000.0
    lat = fixes["latitude"].to_numpy(float)
    lon = fixes["longitude"].to_numpy(float)
    valid = (
        (fixes["quality"].to_numpy() >= 1)
        & np.isfinite(lat)
        & np.isfinite(lon)
        & ~((lat == 0) & (lon == 0))
    )
    if not valid.any():
        return out
    target = crs or utm_crs_for(lon[valid], lat[valid])
    fe, fn = project_lonlat(np.where(valid, lon, np.nan), np.where(valid, lat, np.nan), target)
    valid &= np.isfinite(fe)
    t = counter / 1000.0
    nxt = np.searchsorted(fc, t, side="left")
    prv = nxt - 1
    inside = (prv >= 0) & (nxt < len(fc))
    p = np.clip(prv, 0, len(fc) - 1)
    q = np.clip(nxt, 0, len(fc) - 1)
    exact = (nxt < len(fc)) & (fc[q] == t) & valid[q]
    pair = inside & valid[p] & valid[q] & (fc[q] - fc[p] <= MAX_INTERP_GAP_S)
    span = np.where(pair, fc[q] - fc[p], 1.0)
    w = np.where(pair & (span > 0), (t - fc[p]) / np.where(span > 0, span, 1.0), 0.0)
    east = np.where(pair, fe[p] + w * (fe[q] - fe[p]), np.nan)
    north = np.where(pair, fn[p] + w * (fn[q] - fn[p]), np.nan)
    alt_f = fixes["altitude"].to_numpy(float)
    alt = np.where(pair, alt_f[p] + w * (alt_f[q] - alt_f[p]), np.nan)
    nearer = np.where(w <= 0.5, p, q)
    source = np.where(pair, nearer, -1)
    east[exact] = fe[q[exact]]
    north[exact] = fn[q[exact]]
    alt[exact] = alt_f[q[exact]]
    source[exact] = q[exact]
    # nearest valid fix for the others
    vidx = np.flatnonzero(valid)
    vt = fc[vidx]
    rest = np.flatnonzero(~(pair | exact))
    if rest.size:
        k = np.searchsorted(vt, t[rest])
        lo = np.clip(k - 1, 0, len(vt) - 1)
        hi = np.clip(k, 0, len(vt) - 1)
        pick = np.where(np.abs(vt[hi] - t[rest]) < np.abs(t[rest] - vt[lo]), hi, lo)
        near = np.abs(vt[pick] - t[rest]) <= MAX_NEAREST_S
        chosen = vidx[pick[near]]
        rows = rest[near]
        east[rows] = fe[chosen]
        north[rows] = fn[chosen]
        alt[rows] = alt_f[chosen]
        source[rows] = chosen
    placed = np.isfinite(east)
    inv = pyproj.Transformer.from_crs(target, _WGS84, always_xy=True)
    lon_r, lat_r = inv.transform(east, north, errcheck=False)
    out["latitude"] = np.where(placed, lat_r, np.nan)
    out["longitude"] = np.where(placed, lon_r, np.nan)
    out["altitude"] = alt
    for key in ("quality", "satellites", "hdop"):
        values = fixes[key].to_numpy(float)
        out[key] = np.where(source >= 0, values[np.clip(source, 0, None)], np.nan)
    out["easting"], out["northing"], out["crs"] = east, north, target
    return out


# --------------------------------------------------------------------------- vector


def _read_vector(path, crs, columns):
    import pyogrio
    import shapely

    try:
        layers = pyogrio.list_layers(path)
    except Exception as exc:  # pyogrio raises its own DataSourceError family
        raise FormatError(
            f"the file cannot be opened as a GeoPackage or shapefile ({exc})",
            path=path,
            fix="check the file is a complete GeoPackage or shapefile",
        ) from None
    if len(layers) == 0:
        raise FormatError("the file holds no layer", path=path, fix="export a point layer")
    point_layers = [name for name, geom in layers if geom and "point" in str(geom).lower()]
    if not point_layers:
        kinds = ", ".join(f"{name} ({geom})" for name, geom in layers)
        raise FormatError(
            f"no point layer: the layers are {kinds}",
            path=path,
            fix="export the fixes as a point layer (one point per fix)",
        )
    layer = point_layers[0]
    meta, _, geometry, field_data = pyogrio.raw.read(path, layer=layer)
    table = pd.DataFrame(
        {name: values for name, values in zip(meta["fields"], field_data, strict=True)}
    )
    geoms = shapely.from_wkb(geometry) if geometry is not None else None
    n = len(table) if geoms is None else len(geoms)
    if geoms is None:
        raise FormatError("the layer has no geometry", path=path, fix="export a point layer")
    types = shapely.get_type_id(geoms)
    non_point = (types != 0) & (types != -1)
    if non_point.any():
        name = shapely.get_type_id(geoms[np.flatnonzero(non_point)[0]])
        kind = {1: "LineString", 2: "LinearRing", 3: "Polygon", 4: "MultiPoint"}.get(
            int(name), f"geometry type {int(name)}"
        )
        raise FormatError(
            f"layer '{layer}' holds {kind} geometries, not points",
            path=path,
            fix="export the fixes as a point layer (one point per fix)",
        )
    empty = shapely.is_missing(geoms) | shapely.is_empty(geoms)
    x = np.where(empty, np.nan, shapely.get_x(np.where(empty, None, geoms)))
    y = np.where(empty, np.nan, shapely.get_y(np.where(empty, None, geoms)))
    z = shapely.get_z(np.where(empty, None, geoms)) if shapely.has_z(geoms).any() else None
    layer_crs = pyproj.CRS.from_user_input(meta["crs"]) if meta.get("crs") else None
    if len(table) != n:
        table = pd.DataFrame(index=range(n))
    roles_in = dict(columns)
    for role in _COORD_ROLES:
        roles_in.pop(role, None)
    geo = layer_crs is not None and layer_crs.is_geographic
    coord = pd.DataFrame({"__lon__": x, "__lat__": y} if geo else {"__east__": x, "__north__": y})
    work = pd.concat([coord, table], axis=1)
    if geo:
        roles_in.update(latitude="__lat__", longitude="__lon__")
        if layer_crs is not None and not layer_crs.equals(pyproj.CRS(_WGS84)):
            to_wgs = pyproj.Transformer.from_crs(layer_crs, _WGS84, always_xy=True)
            lon, lat = to_wgs.transform(x, y)
            work["__lon__"], work["__lat__"] = lon, lat
    else:
        roles_in.update(easting="__east__", northing="__north__")
    if z is not None and "elevation" not in roles_in:
        work["__z__"] = np.where(empty, np.nan, z)
        roles_in["elevation"] = "__z__"
    # the geometry supplies the coordinates: attribute columns named X/Lat/... are carried only
    survey = _build_survey(
        path,
        work,
        crs,
        roles_in,
        lambda rows: [None for _ in rows],
        fmt="vector",
        parse=False,
        layer_crs=None if geo else layer_crs,
    )
    survey.table = survey.table.drop(
        columns=[
            c for c in ("__lon__", "__lat__", "__east__", "__north__", "__z__") if c in survey.table
        ]
    )
    survey.roles = {
        role: ("geometry" if name.startswith("__") else name) for role, name in survey.roles.items()
    }
    return survey
