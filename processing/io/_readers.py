"""Read survey files into a :class:`~processing.survey.Survey`.

One entry point, :func:`read_survey`, sniffs the format from the file's
content (the extension is only a hint), maps input columns to canonical roles
by aliases (units, brackets, instrument prefixes, case and punctuation aside;
see :func:`normalise_column_name`), projects geographic coordinates once to a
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

import hashlib
import io
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyproj

from ..crs import (
    LOCAL_CRS_WKT,
    MAX_PROJECTED_M,
    WGS84,
    check_geographic_fit,
    check_projected_fit,
    project_lonlat,
    utm_crs_for,
    utm_outside,
)
from ..errors import ColumnError, FormatError, ValueRangeError
from ..survey import ATTITUDE_ROLES, ROLES, Survey
from ._geonics import MAX_INTERP_GAP_S, MAX_NEAREST_S, read_geonics
from ._nmea import epoch_seconds, read_nmea

__all__ = [
    "read_survey",
    "FORMATS",
    "ALIASES",
    "normalise_column_name",
    "LOCAL_CRS_WKT",
    "MAX_INTERP_GAP_S",
    "MAX_NEAREST_S",
    "project_lonlat",
    "utm_crs_for",
]

#: The formats :func:`read_survey` recognises, the value of ``Survey.format``.
FORMATS = ("delimited", "geosoft-xyz", "nmea", "geonics-r31", "geonics-r61", "vector")

#: Role -> accepted input column names. Both these and the file's names are compared
#: through :func:`normalise_column_name`, so ``Roll_deg``, ``roll (deg)``, ``IMU_Roll``
#: and ``ROLL`` all name the role ``roll``; no two roles share a name.
ALIASES = {
    "easting": ("Easting", "X", "E", "East"),
    "northing": ("Northing", "Y", "N", "North"),
    "latitude": ("Latitude", "Lat"),
    "longitude": ("Longitude", "Lon", "Long", "Lng"),
    "elevation": ("Elevation", "Elev", "Z", "Alt", "Altitude", "Height", "Upward"),
    "time": ("Time", "Timestamp", "DateTime", "UTC"),
    "line": ("Line", "Line_No", "Line_Number", "Line_ID", "Pass", "Track"),
    "roll": ("Roll",),
    "pitch": ("Pitch",),
    "heading": ("Heading", "Yaw", "Hdg", "Azimuth", "Az"),
}


_COORD_ROLES = ("easting", "northing", "latitude", "longitude")
_NUMERIC_ROLES = ("easting", "northing", "latitude", "longitude", "elevation") + (
    "roll",
    "pitch",
    "heading",
)
#: No reading, time or attitude is this large (in magnitude) or larger: such a value is a
#: logger's dummy (1e30, Geosoft's -1e32, a grid blank 1.70141e38) or an overflow, and
#: it would overflow the float32 grids and the squares of the noise and fit statistics.
DUMMY_MAGNITUDE = 1e30
_COMMENT_RE = re.compile(r"^[ \t]*(?:#|//|%)", re.MULTILINE)
_TOD_RE = re.compile(r"^\s*(\d{1,2}):(\d{2})(?::(\d{2}(?:\.\d*)?))?\s*$")
_SNIFF_BYTES = 1 << 16
_COMMA_NUMBER_RE = re.compile(r"\s*[-+]?\d+,\d+\s*")
_POINT_NUMBER_RE = re.compile(r"\s*[-+]?\d*\.\d+(?:[eE][-+]?\d+)?\s*")


# --------------------------------------------------------------------------- entry point


def read_survey(path, *, crs=None, columns=None, progress=None, layer=None):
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
    layer : str, optional
        The point layer to read from a GeoPackage holding several (required
        then: ``--layer`` on the command line).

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
        An infinite value in any numeric column (coordinates, time, attitude,
        channels: blank the cell for no value), latitude beyond ±90° or
        longitude beyond ±180°, or coordinates that cannot be in ``crs``
        (:func:`~processing.crs.check_projected_fit`,
        :func:`~processing.crs.check_geographic_fit`).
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
    # A pipe (/dev/stdin) can be read once only: read it whole, sniff and parse those bytes.
    regular = path.is_file()
    data = raw = None if regular else _read_bytes(path)
    head = _read_head(path) if regular else data[:_SNIFF_BYTES]
    if _utf16_byte_order(head):
        data = _utf16_as_utf8(path, data if data is not None else _read_bytes(path))
        head = data[:_SNIFF_BYTES]
    fmt = _sniff(path, head)
    report(0.1)
    if fmt == "vector":
        survey = _read_vector(path if regular else data, target, columns, layer, source=path)
    else:
        data = data if data is not None else _read_bytes(path)
        report(0.3)
        if fmt == "geonics":
            survey = read_geonics(path, data, target)
        elif fmt == "nmea":
            survey = read_nmea(path, _decode(path, data), target)
        elif fmt == "geosoft-xyz":
            survey = _read_geosoft(path, _decode(path, data), target, columns)
        else:
            survey = _read_delimited(path, _decode(path, data), target, columns)
    if not regular:
        # the path cannot be read again to hash it: record the hash of the bytes read
        survey.source_sha256 = hashlib.sha256(raw if raw is not None else data).hexdigest()
    report(1.0)
    return survey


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


def _read_head(path):
    try:
        with open(path, "rb") as handle:
            return handle.read(_SNIFF_BYTES)
    except OSError as exc:
        raise FormatError(
            f"the file cannot be read ({exc.strerror})", path=path, fix="check its permissions"
        ) from None


def _utf16_byte_order(head):
    """``"utf-16-le"``/``"utf-16-be"`` for UTF-16 text (by its byte-order mark or its NULs)."""
    if head.startswith(b"\xff\xfe"):
        return "utf-16-le"
    if head.startswith(b"\xfe\xff"):
        return "utf-16-be"
    # Without a mark: ASCII text in UTF-16 has a NUL in every other byte.
    if len(head) >= 8 and b"\x00" in head[:64]:
        even, odd = head[0::2], head[1::2]
        if odd.count(0) > 0.95 * len(odd) and even.count(0) < 0.05 * len(even):
            return "utf-16-le"
        if even.count(0) > 0.95 * len(even) and odd.count(0) < 0.05 * len(odd):
            return "utf-16-be"
    return None


def _utf16_as_utf8(path, data):
    """UTF-16 bytes (Windows "Unicode text" exports) re-encoded as UTF-8, the mark dropped."""
    encoding = _utf16_byte_order(data)
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError as exc:
        line = data[: exc.start].decode(encoding, errors="replace").count("\n") + 1
        raise FormatError(
            f"the file starts as {encoding.upper()} text but byte {exc.start} cannot be decoded",
            path=path,
            row=line,
            fix="export the survey again as UTF-8 or UTF-16 text",
        ) from None
    return text.lstrip("\ufeff").encode("utf-8")


def _nmea_despite_nul(head):
    """Whether a head with NUL bytes is an NMEA log with a few damaged lines."""
    lines = [ln for ln in head.split(b"\n") if ln.strip()]
    clean = [ln for ln in lines if b"\x00" not in ln]
    if len(clean) < 0.5 * len(lines):
        return False
    nmea = sum(bool(re.search(rb"\$[A-Z]{2}[A-Z]{3},", ln)) for ln in clean[:40])
    return nmea >= max(1, min(len(clean), 40) // 2)


def _delimited_despite_nul(path, head):
    """Whether a head with NUL bytes is delimited text with a few lines of NULs.

    The other lines must be text (no control bytes) and at least twice as many; a picture,
    an archive or random bytes have control bytes on almost every line.
    """
    if len(head) == _SNIFF_BYTES:  # the last line may be cut anywhere
        head = head[: max(head.rfind(b"\n"), 0)]
    lines = [ln for ln in re.split(rb"\r\n|\r|\n", head) if ln.strip()]
    clean = [ln for ln in lines if b"\x00" not in ln]
    if len(clean) < 2 or len(clean) < 2 * (len(lines) - len(clean)):
        return False
    text = b"\n".join(clean)
    if re.search(rb"[\x01-\x08\x0b\x0e-\x1f\x7f]", text):
        return False
    return _sniff(path, text) == "delimited"


def _sniff(path, head):
    suffix = path.suffix.lower()
    # The content decides; the extension only where the content has no signature of its own.
    if head.startswith(b"SQLite format 3\x00") or head.startswith(b"fgb\x03"):
        return "vector"
    if head[:4] == b"\x00\x00\x27\x0a":  # shapefile main-file magic
        return "vector"
    if suffix in (".geojson", ".json") and head.lstrip().startswith(b"{"):
        return "vector"
    if not head.strip():
        raise FormatError(
            "the file is empty", path=path, fix="export the survey again, with its data rows"
        )
    if b"\x00" in head:
        if _nmea_despite_nul(head):
            return "nmea"  # the damaged lines become flagged rows
        if _delimited_despite_nul(path, head):
            return "delimited"  # so do these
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
    # The header and every sampled row split alike; failing that, three rows in four: a
    # row cut short or run long is that row's problem (read with blanks, or reported with
    # its line by the parser), not a reason to read the whole file as one column.
    for share in (1.0, 0.75):
        best = None
        for sep in ("\t", ";", ","):
            counts = [ln.count(sep) for ln in sample_lines]
            if not counts or counts[0] == 0:
                continue
            if sum(c == counts[0] for c in counts) >= share * len(counts):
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


# A quoted field (opening at the start of a field, "" inside for a quote): its line breaks and
# separators belong to the field, not to the file's layout.
_QUOTED_RE = re.compile(r'(?:^|(?<=[,;\t ]))[ \t]*"(?:[^"]|"")*"', re.MULTILINE)
_BREAK_RE = re.compile(r"\r\n|\r|\n")
_MASK = str.maketrans({"\r": " ", "\n": " ", ",": " ", ";": " ", "\t": " "})


def _split_records(text):
    """Records of delimited text: as written, masked, and the 1-based line each starts on.

    A record is a line, unless a quoted field holds line breaks: then it spans several
    physical lines. In the masked copy, the line breaks and separators inside quoted fields
    are blanked (for counting separators and spotting comments). ``starts`` is None when
    every record is one line (record ``i`` starts on line ``i + 1``).
    """
    if '"' not in text:
        lines = text.splitlines()
        return lines, lines, None
    masked = _QUOTED_RE.sub(lambda m: m.group().translate(_MASK), text)
    records, masked_records, starts = [], [], []
    pos, line, start_line = 0, 1, 1
    for brk in _BREAK_RE.finditer(text):
        line += 1
        if masked[brk.start()] in "\r\n":  # not blanked: a break between records
            records.append(text[pos : brk.start()])
            masked_records.append(masked[pos : brk.start()])
            starts.append(start_line)
            pos, start_line = brk.end(), line
    if pos < len(text):
        records.append(text[pos:])
        masked_records.append(masked[pos:])
        starts.append(start_line)
    return records, masked_records, starts


class _Lines:
    """The file's records, split only when first needed (a big file's head suffices mostly).

    ``head`` and ``all()`` give records as written, ``head_masked`` and ``all_masked()`` with
    quoted fields blanked; :meth:`line` gives the physical line (1-based) of a record.
    """

    def __init__(self, text):
        self.text = text
        head, masked, starts = _split_records(text[: 1 << 20])
        self.head, self.head_masked = head[:2000], masked[:2000]
        self._head_starts = starts
        self._all = None

    def _full(self):
        if self._all is None:
            self._all = _split_records(self.text)
        return self._all

    def all(self):
        return self._full()[0]

    def all_masked(self):
        return self._full()[1]

    def line(self, record):
        """1-based physical line on which record ``record`` (0-based) starts."""
        starts = self._head_starts
        if starts is None:
            return record + 1
        if record >= len(self.head):
            starts = self._full()[2]
        return starts[record]


def _read_delimited(path, text, crs, columns):
    # lines of NUL bytes (blocks a logger never wrote) are blank while the layout is sniffed
    text, nul_lines = _blank_nul_lines(text) if "\x00" in text else (text, [])
    split = _Lines(text)
    lines, masked = split.head, split.head_masked
    content = [i for i, ln in enumerate(masked) if ln.strip() and not _COMMENT_RE.match(ln)]
    if not content:
        raise FormatError(
            "the file holds only comments or blank lines, no header nor data",
            path=path,
            fix="export the survey again, with a header line and its data rows",
        )
    header_index = content[0]
    sample = [masked[i] for i in content[:20]]
    sep = _choose_separator(sample)
    names = _split_header(lines[header_index], sep)
    _check_header(path, names, split.line(header_index))
    decimal = "."
    if sep == ";" and len(content) > 1:
        # Decimal commas: some field is a number written with one, none with a point (a
        # time stamp's "14:02:00.000" is not a number and does not count).
        fields = lines[content[1]].split(";")
        if any(_COMMA_NUMBER_RE.fullmatch(f) for f in fields) and not any(
            _POINT_NUMBER_RE.fullmatch(f) for f in fields
        ):
            decimal = ","
    if len(content) == 1:
        raise FormatError(
            f"the file has a header ({', '.join(names)}) but no data rows",
            path=path,
            row=split.line(header_index),
            fix="export the survey again with its data rows",
        )
    if nul_lines:  # then each becomes a row of empty cells
        text = _nul_lines_as_empty_rows(path, text, nul_lines, sep, names, split.line(header_index))
        split = _Lines(text)
    # Scanning a big file for comment lines is costly: only when a comment mark appears at all.
    # The rows pandas skips are records (a quoted field may span lines), as are these.
    if any(mark in text for mark in ("#", "//", "%")):
        comment_rows = [i for i, ln in enumerate(split.all_masked()) if _COMMENT_RE.match(ln)]
    else:
        comment_rows = []
    skip = sorted({r for r in comment_rows if r > header_index} | set(range(header_index)))
    # bytes, not text: pandas' C parser reads a byte buffer several times faster
    data = text.encode("utf-8")
    options = dict(
        sep=r"\s+" if sep is None else sep,
        skiprows=skip,
        header=0,
        decimal=decimal,
        skipinitialspace=sep is not None,
        low_memory=False,
        engine="c",
        keep_default_na=False,  # only blank cells are missing: a target named "NA" is text
        na_values=[""],
    )

    def read_as_text(positions):
        return pd.read_csv(io.BytesIO(data), usecols=positions, dtype=str, **options)

    try:
        table = _read_table(data, options, [""], decimal)
        table = _keep_leading_zeros(table, data, read_as_text)
    except (pd.errors.ParserError, ValueError) as exc:
        raise FormatError(
            f"the rows do not split into the header's {len(names)} columns "
            f"({' '.join(str(exc).split())})",
            path=path,
            fix="check the separator and quoting of that line",
        ) from None
    table.columns = names if len(names) == table.shape[1] else [str(c) for c in table.columns]
    if nul_lines:
        _flag_nul_rows(table, _data_rows_of_lines(split, header_index, nul_lines))

    def line_of(rows):
        return _data_line_numbers(split, header_index, rows)

    return _build_survey(path, table, crs, columns, line_of, fmt="delimited", parse=True)


#: Cells that mean "no value" in a column of numbers (pandas' default markers), besides blank
#: ones. In a column holding other text they are text: a target "NA", a note "null".
_MISSING_MARKERS = frozenset(
    "#N/A|#N/A N/A|#NA|-1.#IND|-1.#QNAN|-NaN|-nan|1.#IND|1.#QNAN|<NA>|N/A|NA|NULL|NaN|None|"
    "n/a|nan|null".split("|")
)
#: The ``fix_problem`` of a row whose line held NUL bytes, as NMEA logs say it.
_NUL_PROBLEM = "NUL bytes"


def _read_table(data, options, blank, decimal="."):
    """``pandas.read_csv`` of ``data``, with missing markers missing in columns of numbers only.

    Cells in ``blank`` are missing everywhere; the markers of :data:`_MISSING_MARKERS`
    (``NA``, ``nan``, ``null``) only in a column of numbers, so that a target named "NA" or
    a note "null" stays text. Which columns hold numbers is judged on the first 1,000 rows,
    so that the file is read once; columns that turn out otherwise are read again.
    """

    def read(**how):
        return pd.read_csv(io.BytesIO(data), **{**options, **how})

    sample = read(nrows=1000, na_values=blank)
    numeric = {name for name in sample.columns if _holds_numbers(sample[name], decimal)}
    markers = [*blank, *_MISSING_MARKERS]
    table = read(na_values={n: markers if n in numeric else blank for n in sample.columns})
    text_after_all = [i for i, n in enumerate(table.columns) if n in numeric and _is_text(table[n])]
    if text_after_all:  # a marker there was text: read as written
        again = read(usecols=text_after_all, na_values=blank)
        for position, name in zip(text_after_all, again.columns, strict=True):
            table[table.columns[position]] = again[name]
    numbers_after_all = [
        i
        for i, n in enumerate(table.columns)
        if n not in numeric
        and _is_text(table[n])
        and table[n].isin(_MISSING_MARKERS).any()
        and _holds_numbers(table[n], decimal)
    ]
    if numbers_after_all:  # numbers with markers after the first rows
        again = read(usecols=numbers_after_all, na_values=markers)
        for position, name in zip(numbers_after_all, again.columns, strict=True):
            if not _is_text(again[name]):
                table[table.columns[position]] = again[name]
    return table


def _is_text(col):
    return pd.api.types.is_object_dtype(col) or pd.api.types.is_string_dtype(col)


def _holds_numbers(col, decimal="."):
    """Whether a column read with markers as text holds numbers (its first 1,000 others)."""
    if pd.api.types.is_bool_dtype(col):
        return False
    if pd.api.types.is_numeric_dtype(col):
        return bool(col.notna().any())
    if not _is_text(col):
        return False
    others = col[~col.isin(_MISSING_MARKERS)].dropna().iloc[:1000].astype(str)
    if decimal != ".":
        others = others.str.replace(decimal, ".", regex=False)
    return len(others) > 0 and bool(pd.to_numeric(others, errors="coerce").notna().all())


def _blank_nul_lines(text):
    """The text with every line holding NUL bytes emptied, and those lines (1-based)."""
    parts = re.split(r"(\r\n|\r|\n)", text)  # lines at even indices, their breaks between
    nul_lines = []
    for index in range(0, len(parts), 2):
        if "\x00" in parts[index]:
            parts[index] = ""
            nul_lines.append(index // 2 + 1)
    return "".join(parts), nul_lines


def _nul_lines_as_empty_rows(path, text, nul_lines, sep, names, header_line):
    """The blanked NUL lines as rows of empty cells; a FormatError where none can be formed."""
    first = nul_lines[0]
    if first <= header_line:
        raise FormatError(
            "the line holds NUL bytes (data the logger never wrote) at or before the header",
            path=path,
            row=first,
            fix="restore the header line from another export of the survey",
        )
    if sep is None or len(names) < 2:
        raise FormatError(
            "the line holds NUL bytes (data the logger never wrote); in a file separated by "
            "spaces it cannot be kept as a row of empty cells",
            path=path,
            row=first,
            fix="delete the line, or export the survey with a comma or tab separator",
        )
    empty_row = sep * (len(names) - 1)
    parts = re.split(r"(\r\n|\r|\n)", text)
    for line in nul_lines:
        parts[2 * (line - 1)] = empty_row
    return "".join(parts)


def _data_rows_of_lines(split, header_index, wanted_lines):
    """0-based data rows of the records starting on the given 1-based physical lines."""
    wanted = set(wanted_lines)
    rows, row = [], -1
    for index, masked in enumerate(split.all_masked()):
        if index <= header_index or not masked.strip() or _COMMENT_RE.match(masked):
            continue
        row += 1
        if split.line(index) in wanted:
            rows.append(row)
    return rows


def _flag_nul_rows(table, rows):
    """Say which rows were NUL bytes in ``fix_problem`` (the input's own, if it has one).

    Their cells are empty, so they have no fix.
    """
    name = next((c for c in table.columns if str(c).lower() == "fix_problem"), "fix_problem")
    if name in table.columns:
        problems = table[name].to_numpy(dtype=object, copy=True)
    else:
        problems = np.full(len(table), "", dtype=object)
    problems[rows] = _NUL_PROBLEM
    table[name] = problems


# Bytes after which a field's first character may follow (a separator, a line break, a quote, a
# sign): a zero there followed by a digit starts "007", "-01" (not "0", "0.5" nor "10").
_FIELD_START = np.zeros(256, dtype=bool)
_FIELD_START[list(b',;\t \n\r"+-')] = True


def _may_hold_leading_zeros(data):
    """Whether the bytes hold a field like "007" (vectorised: 0.2 s for 50 MB)."""
    arr = np.frombuffer(data, dtype=np.uint8)
    if arr.size < 2:
        return False
    zero = np.flatnonzero(arr[:-1] == 0x30)  # look around the zeros only
    after = arr[zero + 1]
    zero = zero[(after >= 0x30) & (after <= 0x39)]
    if zero.size and zero[0] == 0:
        return True
    return bool(_FIELD_START[arr[zero[zero > 0] - 1]].any())


def _keep_leading_zeros(table, data, read_as_text):
    """Columns of whole numbers written with leading zeros ("007": codes, IDs) stay text.

    pandas would read "007" as the number 7. ``read_as_text(positions)`` reads the given
    columns (by position) again as text; it runs only when some column holds whole numbers
    and the file holds such a field at all.
    """
    numeric = []
    for i, name in enumerate(table.columns):
        col = table[name]
        if pd.api.types.is_integer_dtype(col) and not pd.api.types.is_bool_dtype(col):
            numeric.append(i)
        elif pd.api.types.is_float_dtype(col):
            values = col.to_numpy(float)
            values = values[np.isfinite(values)]
            if values.size and np.all(values == np.round(values)):
                numeric.append(i)
    if not numeric or not _may_hold_leading_zeros(data):
        return table
    raw = read_as_text(numeric)
    raw = raw.astype({name: str for name in raw.columns}).where(raw.notna())
    for position, name in zip(numeric, raw.columns, strict=True):
        values = raw[name]
        if values.str.fullmatch(r"\s*[-+]?0\d+\s*").fillna(False).astype(bool).any():
            table[table.columns[position]] = values.astype(object)
    return table


def _data_line_numbers(split, header_index, rows):
    """1-based physical line numbers of the given 0-based data rows (error path only)."""
    lines = split.all_masked()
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
            found[k] = split.line(i)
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
    data = "\n".join(data_lines).encode("utf-8")
    # "*" is Geosoft's dummy; "NA", "nan"... are missing among numbers, text among text
    options = dict(sep=r"\s+", header=None, names=header, engine="c", low_memory=False)
    options.update(keep_default_na=False, na_values=["*"])

    def read_as_text(positions):
        return pd.read_csv(io.BytesIO(data), usecols=positions, dtype=str, **options)

    try:
        table = _read_table(data, options, ["*"])
        table = _keep_leading_zeros(table, data, read_as_text)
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
    # without Line/Tie blocks the rows are one unnamed line, as a CSV without a line column
    if "line" not in {c.lower() for c in table.columns} and any(labels):
        table.insert(0, "Line", pd.array(labels, dtype=object))
        # the block lines are the survey's lines: a Track or Pass column is carried beside them
        columns = {"line": "Line", **columns}

    def line_of(rows):
        return [data_numbers[int(r)] for r in rows]

    return _build_survey(path, table, crs, columns, line_of, fmt="geosoft-xyz", parse=True)


# --------------------------------------------------------------------------- tables -> Survey


#: Unit words dropped from a column name (bracketed units go whole): ``Roll_deg``, ``Alt_m``.
_UNIT_WORDS = frozenset(
    "deg degs degree degrees rad m mm cm metre metres meter meters ft "
    "s sec secs ms nt mv utc".split()
)
_GNSS_ROLES = ("easting", "northing", "latitude", "longitude", "elevation", "time", "line")
#: Instrument words dropped from a column name, with the roles they may prefix:
#: an ``IMU_X`` is an accelerometer axis, not an easting.
_INSTRUMENT_WORDS = {
    "gps": _GNSS_ROLES,
    "gnss": _GNSS_ROLES,
    "rtk": _GNSS_ROLES,
    "utm": ("easting", "northing"),
    "imu": ATTITUDE_ROLES,
    "ahrs": ATTITUDE_ROLES,
    "ins": ROLES,
}
_BRACKETS_RE = re.compile(r"\([^)]*\)|\[[^\]]*\]|\{[^}]*\}")
_CAMEL_RE = re.compile(r"(?<=[a-z])(?=[A-Z])")


def _name_words(name):
    """Lower-case words of a column name: brackets dropped, split at punctuation and camel case."""
    words = []
    for part in re.split(r"[\W_]+", _BRACKETS_RE.sub(" ", str(name))):
        if part.lower() in _UNIT_WORDS:  # "nT", "mV": units, not camel case
            words.append(part.lower())
        elif part:
            words.extend(word.lower() for word in _CAMEL_RE.split(part))
    return words


def _split_name(name, known=frozenset()):
    """The instrument words and the normalised key of a column name.

    A single word that is an instrument word glued to a ``known`` key
    (``GPStime``, ``IMURoll``) is split too.
    """
    words = _name_words(name)
    instruments = [w for w in words if w in _INSTRUMENT_WORDS]
    core = [w for w in words if w not in _INSTRUMENT_WORDS]
    core = [w for w in core if w not in _UNIT_WORDS] or core
    key = "".join(core)
    if len(core) == 1:
        for word in _INSTRUMENT_WORDS:
            if key.startswith(word) and key[len(word) :] in known:
                instruments.append(word)
                key = key[len(word) :]
                break
    return tuple(instruments), key or "".join(words)


_ALIAS_KEYS = {role: frozenset(_split_name(a)[1] for a in names) for role, names in ALIASES.items()}
_ALL_ALIAS_KEYS = frozenset().union(*_ALIAS_KEYS.values())


def normalise_column_name(name):
    """The key a column name is matched on: what is left of it without the trimmings.

    Bracketed parts (``(deg)``, ``[m]``, ``[°]``) go whole; the name is split at
    punctuation, spaces and camel case into lower-case words; instrument
    prefixes (``GPS``, ``GNSS``, ``RTK``, ``UTM``, ``IMU``, ``AHRS``, ``INS``)
    and unit words (``deg``, ``m``, ``s``, ``nT``, ``mV``, ``utc``, ...) are
    dropped, unless nothing would be left; the rest is joined. A column fills a
    role when its key is that of one of the role's :data:`ALIASES` (and its
    prefix suits the role: ``IMU_`` only prefixes attitude).

    Parameters
    ----------
    name : str
        An input column name.

    Returns
    -------
    str
        The normalised key.

    Examples
    --------
    >>> [normalise_column_name(n) for n in ("Roll_deg", "roll (deg)", "IMU_Roll", "Pitch[°]")]
    ['roll', 'roll', 'roll', 'pitch']
    >>> [normalise_column_name(n) for n in ("time_utc", "UTC", "GPStime", "Line No")]
    ['time', 'utc', 'time', 'lineno']
    """
    return _split_name(name, _ALL_ALIAS_KEYS)[1]


def _alias_role(name):
    """The role whose alias a column name matches, or None."""
    instruments, key = _split_name(name, _ALL_ALIAS_KEYS)
    for role, keys in _ALIAS_KEYS.items():
        if key in keys and all(role in _INSTRUMENT_WORDS[w] for w in instruments):
            return role
    return None


def _check_one_role_per_column(path, roles):
    """One input column may fill one role only (``--easting-col E --northing-col E``)."""
    first_role = {}
    for role, name in roles.items():
        if name in first_role:
            other = first_role[name]
            raise ColumnError(
                f"the column is named for two roles, {other} and {role}; one column cannot "
                "fill both",
                path=path,
                column=name,
                fix=f"name another column for one of them (--{other}-col or --{role}-col; "
                f"columns={{'{role}': ...}} in Python)",
            )
        first_role[name] = role


def _role_candidates(names, used):
    """Role -> the input columns (not in ``used``) whose names match its aliases."""
    candidates = {}
    for name in names:
        role = _alias_role(name)
        if role is not None and name not in used:
            candidates.setdefault(role, []).append(name)
    return candidates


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
    _check_one_role_per_column(path, roles)
    candidates = _role_candidates(names, set(roles.values()))
    for role, found in candidates.items():
        if role in roles or (coords_fixed and role in _COORD_ROLES):
            continue
        if len(found) > 1:
            listed = ", ".join(f"'{n}'" for n in found[:-1]) + f" and '{found[-1]}'"
            raise ColumnError(
                f"{len(found)} columns could fill the role '{role}': {listed}",
                path=path,
                fix=f"name the one to use with --{role}-col "
                f"(columns={{'{role}': '{found[0]}'}} in Python)",
            )
        roles[role] = found[0]
    has_en = "easting" in roles and "northing" in roles
    has_ll = "latitude" in roles and "longitude" in roles
    if not (has_en or has_ll):
        accepted = "; ".join(f"{role}: {'/'.join(ALIASES[role])}" for role in _COORD_ROLES)
        raise ColumnError(
            f"no coordinate columns: found {', '.join(names)}; accepted (any case, units, "
            f"brackets, punctuation and GPS_/GNSS_ prefixes aside) {accepted}",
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
    # Judge the distinct values, not every cell: a million-row text column holds few.
    counts = col.value_counts(dropna=True)
    distinct = pd.Series(counts.index, dtype=object)
    stripped = distinct.astype(str).str.strip()
    filled = ((stripped != "") & ~stripped.isin(_MISSING_MARKERS)).to_numpy()  # "NA": no value
    is_text = filled & pd.to_numeric(distinct, errors="coerce").isna().to_numpy()
    n_present = int(counts.to_numpy()[filled].sum())
    n_bad = int(counts.to_numpy()[is_text].sum())
    if n_bad == 0:
        return pd.to_numeric(col, errors="coerce").to_numpy(float)
    if not strict and n_bad > 0.1 * n_present:
        return None  # a genuine text column
    present = n_present
    bad = col.isin(distinct[is_text])
    row = int(np.flatnonzero(bad.to_numpy())[0])
    line = line_of([row])[0]
    value = str(col.iloc[row])
    kind = "a coordinate" if name in table.attrs.get("_coords", ()) else "a numeric"
    raise ColumnError(
        f"text {value!r} in {kind} column ({n_bad} such cell(s) of {present})",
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
        return epoch_seconds(col)
    if pd.api.types.is_numeric_dtype(col):
        return col.to_numpy(float)
    numeric = pd.to_numeric(col, errors="coerce")
    stripped = col.astype(str).str.strip()
    present = col.notna() & (stripped != "") & ~stripped.isin(_MISSING_MARKERS)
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
    return epoch_seconds(stamps)


def _shown(roles, first):
    """The input columns of a coordinate pair as the user knows them (vector: geometry)."""
    second = {"easting": "northing", "longitude": "latitude"}[first]
    return tuple("geometry" if roles[r].startswith("__") else roles[r] for r in (first, second))


def _refuse_dummy_magnitudes(path, values, name, line_of):
    """Values of :data:`DUMMY_MAGNITUDE` or more (finite) in a column are refused.

    They are dummies or overflows, never readings; a blank cell says "no reading".
    """
    with np.errstate(invalid="ignore"):
        huge = np.abs(values) >= DUMMY_MAGNITUDE
    huge &= np.isfinite(values)
    if huge.any():
        row = int(np.flatnonzero(huge)[0])
        value, limit = (f"{v:g}".replace("e+", "e") for v in (float(values[row]), DUMMY_MAGNITUDE))
        raise ValueRangeError(
            f"the value {value} is beyond ±{limit}, which no reading reaches: a logger's "
            f"dummy or an overflow ({int(huge.sum())} such cell(s))",
            path=path,
            row=line_of([row])[0],
            column=name,
            fix="blank that cell (a blank cell is read as no reading) or correct it",
        )


def _refuse_infinite_readings(path, table, roles, line_of):
    """Infinite values and dummies in numeric columns are refused: they are never readings.

    A channel holding ``inf`` or 1e300 would otherwise reach the grids and fits (and
    overflow them); a blank cell is how a logger says "no reading", and is read as NaN.
    """
    used = set(roles.values())
    for name in table.columns:
        col = table[name]
        if name in used or not pd.api.types.is_float_dtype(col):
            continue
        values = col.to_numpy(float, na_value=np.nan)
        inf = np.isinf(values)
        if inf.any():
            row = int(np.flatnonzero(inf)[0])
            raise ValueRangeError(
                f"infinite value ({float(col.iloc[row])!r}) in a numeric column "
                f"({int(inf.sum())} such cell(s)); readings must be finite numbers",
                path=path,
                row=line_of([row])[0],
                column=name,
                fix="correct or blank that cell (a blank cell is read as no reading)",
            )
        _refuse_dummy_magnitudes(path, values, name, line_of)


#: The ``fix_problem`` of a row at the vendor's no-fix marker (0, 0), as NMEA logs say it.
_ORIGIN_PROBLEM = "position (0, 0)"
#: A projected row at exactly (0, 0) is a real position of a local grid only where the
#: track reaches it: the nearest fix before or after it lies within this many typical
#: steps (median distance between consecutive fixes) per row of the origin.
ORIGIN_REACH_STEPS = 10.0


def _origin_markers(easting, northing):
    """Rows at exactly (0, 0) that are the vendor's no-fix marker, not a local grid's origin.

    A run of (0, 0) rows is a real position when the fix just before or just after the
    run lies within :data:`ORIGIN_REACH_STEPS` typical steps per row of the origin (a
    cart on a local grid driving through, or standing at, its origin); otherwise the
    track jumps there and back, and the rows are markers. With fewer than two other
    fixes there is no step to compare with, and (0, 0) is kept.

    Examples
    --------
    >>> e = np.array([0.0, 0.1, 0.2, 0.0, 0.4, 9.0, 9.1, 0.0, 9.3])
    >>> _origin_markers(e, np.zeros(9)).nonzero()[0].tolist()
    [7]
    """
    east, north = np.asarray(easting, float), np.asarray(northing, float)
    at_origin = (east == 0.0) & (north == 0.0)
    if not at_origin.any():
        return at_origin
    with np.errstate(invalid="ignore"):
        other = ~at_origin & (np.abs(east) <= MAX_PROJECTED_M) & (np.abs(north) <= MAX_PROJECTED_M)
    fixes = np.flatnonzero(other)
    if fixes.size < 2:  # no step of the track to compare with
        return np.zeros(east.size, bool)
    steps = np.hypot(np.diff(east[fixes]), np.diff(north[fixes])) / np.diff(fixes)
    steps = steps[steps > 0]
    reach = ORIGIN_REACH_STEPS * (float(np.median(steps)) if steps.size else 0.0)
    rows = np.flatnonzero(at_origin)
    first = np.r_[True, np.diff(rows) > 1]  # rows that start a run of (0, 0) rows
    run = np.cumsum(first) - 1
    starts, ends = rows[first], rows[np.r_[first[1:], True]]
    after = np.searchsorted(fixes, starts)  # the first fix after each run
    distance = np.hypot(east, north)
    genuine = np.zeros(starts.size, bool)
    has_before, has_after = after > 0, after < fixes.size
    before_row = fixes[np.maximum(after - 1, 0)]
    after_row = fixes[np.minimum(after, fixes.size - 1)]
    genuine |= has_before & (distance[before_row] <= reach * (starts - before_row))
    genuine |= has_after & (distance[after_row] <= reach * (after_row - ends))
    markers = np.zeros(east.size, bool)
    markers[rows] = ~genuine[run]
    return markers


def _flag_fix_problems(table, problems):
    """Say in ``fix_problem`` why rows have no fix (the input's own column, if it has one).

    ``problems`` maps a reason to a boolean mask of rows; the first reason of a row wins,
    and a reason the input already gives is kept. Returns the mask of all flagged rows;
    the table gains the column only when some row is flagged.
    """
    flagged = np.zeros(len(table), bool)
    for mask in problems.values():
        flagged |= mask
    if not flagged.any():
        return flagged
    name = next((c for c in table.columns if str(c).lower() == "fix_problem"), "fix_problem")
    if name in table.columns:
        reasons = table[name].to_numpy(dtype=object, copy=True)
        reasons[pd.isna(reasons)] = ""
    else:
        reasons = np.full(len(table), "", dtype=object)
    for reason, mask in problems.items():
        reasons[mask & (reasons == "")] = reason
    table[name] = reasons
    return flagged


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
    for role in ROLES:
        if role in fixes and role != "line":
            inf = np.isinf(fixes[role])
            if inf.any():
                row = int(np.flatnonzero(inf)[0])
                raise ValueRangeError(
                    f"infinite value in the {role} column (values must be finite numbers)",
                    path=path,
                    row=line_of([row])[0],
                    column=roles[role],
                    fix="correct or blank that cell (a blank cell is read as no value)",
                )
            if role in ("time", *ATTITUDE_ROLES):  # coordinates and elevation: no fix instead
                _refuse_dummy_magnitudes(path, fixes[role], roles[role], line_of)
    _refuse_infinite_readings(path, table, roles, line_of)
    for role, limit in (("latitude", 90.0), ("longitude", 180.0)):
        if role in fixes:
            with np.errstate(invalid="ignore"):
                out = np.abs(fixes[role]) > limit
            if out.any():
                row = int(np.flatnonzero(out)[0])
                raise ValueRangeError(
                    f"{role} {float(fixes[role][row])!r} is outside ±{limit:g} degrees",
                    path=path,
                    row=line_of([row])[0],
                    column=roles[role],
                    fix="check the column order (latitude/longitude swapped?) and the units "
                    "(decimal degrees)",
                )
    if "easting" in roles:
        east, north = fixes.pop("easting"), fixes.pop("northing")
        target = crs or layer_crs or pyproj.CRS.from_wkt(LOCAL_CRS_WKT)
        problems = {_ORIGIN_PROBLEM: _origin_markers(east, north)}
        if crs is not None:  # the user's word: check the coordinates can be in it
            kept = ~problems[_ORIGIN_PROBLEM]
            check_projected_fit(
                np.where(kept, east, np.nan),
                np.where(kept, north, np.nan),
                crs,
                path=path,
                line_of=line_of,
                columns=_shown(roles, "easting"),
            )
            outside = utm_outside(east, north, crs)
            if outside is not None:  # most fixes are in the zone: the few others are no fixes
                with np.errstate(invalid="ignore"):  # beyond 1e8 m: a dummy, the Survey's rule
                    kept &= (np.abs(east) <= MAX_PROJECTED_M) & (np.abs(north) <= MAX_PROJECTED_M)
                problems[f"outside UTM zone {crs.utm_zone}"] = (outside[0] | outside[1]) & kept
        has_fix = np.isfinite(east) & np.isfinite(north)
        has_fix &= ~_flag_fix_problems(table, problems)
    else:
        lat, lon = fixes["latitude"], fixes["longitude"]
        at_origin = (lat == 0.0) & (lon == 0.0)
        _flag_fix_problems(table, {_ORIGIN_PROBLEM: at_origin})
        valid = np.isfinite(lat) & np.isfinite(lon) & ~at_origin
        lat = np.where(valid, lat, np.nan)
        lon = np.where(valid, lon, np.nan)
        fixes["latitude"], fixes["longitude"] = lat, lon
        if not valid.any():
            east = north = np.full(len(table), np.nan)
            target = crs or pyproj.CRS.from_wkt(LOCAL_CRS_WKT)
        else:
            target = crs or utm_crs_for(lon, lat)
            east, north = project_lonlat(lon, lat, target)
            if crs is not None:
                check_geographic_fit(
                    lon,
                    lat,
                    north,
                    crs,
                    path=path,
                    line_of=line_of,
                    columns=_shown(roles, "longitude"),
                )
        has_fix = np.isfinite(east) & np.isfinite(north)
    frame = pd.DataFrame({"easting": east, "northing": north, "has_fix": has_fix})
    for role in ROLES:
        if role in fixes:
            frame[role] = fixes[role]
    return Survey(frame, table=table, crs=target, roles=roles, source=path, format=fmt)


# --------------------------------------------------------------------------- vector


def _read_vector(path, crs, columns, layer=None, *, source=None):
    if isinstance(path, bytes):
        # bytes from a pipe: GDAL reads a GeoPackage from a named file only (without warnings)
        import tempfile

        with tempfile.TemporaryDirectory(prefix="cartgps-") as folder:
            copy = Path(folder) / "input.gpkg"
            copy.write_bytes(path)
            survey = _read_vector(copy, crs, columns, layer, source=source)
        survey.source = source
        return survey
    import pyogrio
    import shapely

    where = source or path
    try:
        layers = pyogrio.list_layers(path)
    except Exception as exc:  # pyogrio raises its own DataSourceError family
        raise FormatError(
            f"the file cannot be opened as a GeoPackage or shapefile ({exc})",
            path=where,
            fix="check the file is a complete GeoPackage or shapefile",
        ) from None
    if len(layers) == 0:
        raise FormatError("the file holds no layer", path=where, fix="export a point layer")
    point_layers = [name for name, geom in layers if geom and "point" in str(geom).lower()]
    if not point_layers:
        kinds = ", ".join(f"{name} ({geom})" for name, geom in layers)
        raise FormatError(
            f"no point layer: the layers are {kinds}",
            path=where,
            fix="export the fixes as a point layer (one point per fix)",
        )
    layer = _choose_layer(where, point_layers, layer)
    meta, _, geometry, field_data = pyogrio.raw.read(path, layer=layer)
    table = pd.DataFrame(
        {name: values for name, values in zip(meta["fields"], field_data, strict=True)}
    )
    geoms = shapely.from_wkb(geometry) if geometry is not None else None
    n = len(table) if geoms is None else len(geoms)
    if geoms is None:
        raise FormatError("the layer has no geometry", path=where, fix="export a point layer")
    types = shapely.get_type_id(geoms)
    non_point = (types != 0) & (types != -1)
    if non_point.any():
        name = shapely.get_type_id(geoms[np.flatnonzero(non_point)[0]])
        kind = {1: "LineString", 2: "LinearRing", 3: "Polygon", 4: "MultiPoint"}.get(
            int(name), f"geometry type {int(name)}"
        )
        raise FormatError(
            f"layer '{layer}' holds {kind} geometries, not points",
            path=where,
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
        if layer_crs is not None and not layer_crs.equals(pyproj.CRS(WGS84)):
            to_wgs = pyproj.Transformer.from_crs(layer_crs, WGS84, always_xy=True)
            lon, lat = to_wgs.transform(x, y)
            work["__lon__"], work["__lat__"] = lon, lat
    else:
        roles_in.update(easting="__east__", northing="__north__")
    if z is not None and "elevation" not in roles_in:
        work["__z__"] = np.where(empty, np.nan, z)
        roles_in["elevation"] = "__z__"
    # the geometry supplies the coordinates: attribute columns named X/Lat/... are carried only
    survey = _build_survey(
        where,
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


def _choose_layer(path, point_layers, layer):
    """The point layer to read: the one named, or the only one."""
    names = ", ".join(f"'{name}'" for name in point_layers)
    if layer is not None:
        if layer not in point_layers:
            raise FormatError(
                f"no point layer '{layer}'; the point layers are {names}",
                path=path,
                fix="name one of those layers with --layer NAME (layer= in Python)",
            )
        return layer
    if len(point_layers) > 1:
        raise FormatError(
            f"the file holds {len(point_layers)} point layers ({names}) and none was named",
            path=path,
            fix="choose one with --layer NAME (layer= in Python)",
        )
    return point_layers[0]
