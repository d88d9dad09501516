"""Coordinate reference systems: the UTM zone of a survey, and lon/lat projection.

Geographic input is projected once, in the readers, with :mod:`pyproj`.
"""

from __future__ import annotations

import numpy as np
import pyproj

from .errors import ValueRangeError

__all__ = [
    "LOCAL_CRS_WKT",
    "MAX_ELEVATION_M",
    "MAX_PROJECTED_M",
    "UTM_EASTING_M",
    "UTM_MAX_OFFSET_DEG",
    "UTM_NORTHING_M",
    "WGS84",
    "check_geographic_fit",
    "check_projected_fit",
    "project_lonlat",
    "utm_crs_for",
    "utm_outside",
]

#: A local engineering CRS in metres, for projected text input with no CRS known.
LOCAL_CRS_WKT = (
    'ENGCRS["Local survey grid (metres)",EDATUM["Local survey datum"],CS[Cartesian,2],'
    'AXIS["easting (E)",east,ORDER[1],LENGTHUNIT["metre",1]],'
    'AXIS["northing (N)",north,ORDER[2],LENGTHUNIT["metre",1]]]'
)
#: Geographic CRS of GNSS latitude/longitude.
WGS84 = "EPSG:4326"
#: No projected coordinate on Earth lies farther from its CRS's origin (m): the
#: equator is 4e7 m long, and false eastings with a zone prefix stay below 1e8.
#: Larger values (a logger's 1e30 dummy, an overflow) are not fixes.
MAX_PROJECTED_M = 1e8
#: No elevation of a surveyed point is farther from its datum (m): 100 km is above
#: any aircraft and far below any mine. Larger values (dummies) are no elevation.
MAX_ELEVATION_M = 1e5
#: UTM eastings (m) of data inside a zone or just across its edge: within 400 km
#: of the central meridian (false easting 500 km); zone edges are at 166-834 km
#: on the equator.
UTM_EASTING_M = (100e3, 900e3)
#: Longitude (degrees) from a UTM zone's central meridian up to which geographic data
#: may be projected into it: the far edge of a neighbouring zone (zones are 6° wide).
UTM_MAX_OFFSET_DEG = 9.0
#: UTM northings (m) by hemisphere: northern zones from 1000 km south of the
#: equator to past 84° N (9330 km); southern zones (false northing 10 000 km)
#: from past 80° S (1117 km) to 1000 km north of the equator.
UTM_NORTHING_M = {"N": (-1000e3, 9400e3), "S": (1000e3, 11000e3)}
#: Fixes sampled (evenly) where checking a CRS's area of use needs a transform.
_AREA_SAMPLE = 10_001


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
        (EPSG:32661/32761) beyond the UTM limits (84° N, 80° S). Data across
        the antimeridian get the zone of their centre (60 or 1), not that of
        the mean of +180° and -180°.

    Examples
    --------
    >>> utm_crs_for([-87.0], [0.0]).to_epsg()
    32616
    >>> utm_crs_for([179.9, -179.8], [-17.0, -17.0]).to_epsg()
    32701
    """
    from pyproj.aoi import AreaOfInterest
    from pyproj.database import query_utm_crs_info

    lon = np.asarray(longitude, float)
    lat = np.asarray(latitude, float)
    ok = np.isfinite(lon) & np.isfinite(lat)
    west, east = _longitude_span(lon[ok])
    south, north = float(lat[ok].min()), float(lat[ok].max())
    clon, clat = _wrap((west + east) / 2), (south + north) / 2
    if east > 180.0:  # across the antimeridian: the area of interest runs west > east
        west, east = _wrap(west), _wrap(east)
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
    transformer = pyproj.Transformer.from_crs(WGS84, crs, always_xy=True)
    with np.errstate(invalid="ignore"):
        east, north = transformer.transform(lon, lat, errcheck=False)
    east = np.asarray(east, float).copy()
    north = np.asarray(north, float).copy()
    bad = ~(np.isfinite(east) & np.isfinite(north))
    east[bad] = np.nan
    north[bad] = np.nan
    return east, north


def check_projected_fit(easting, northing, crs, *, path=None, line_of=None, columns=None):
    """Refuse projected coordinates that cannot be in ``crs``.

    For a UTM zone most fixes must lie in :data:`UTM_EASTING_M` and the
    hemisphere's :data:`UTM_NORTHING_M`; for another CRS with a known area of
    use, most fixes must fall in that area (widened by 1° or a quarter of its
    size, whichever is more). A few stray fixes do not decide it: the filters
    handle outliers. Degrees (within ±180/±90, spanning under one unit) and
    local site grids told they are UTM are the usual causes.

    Parameters
    ----------
    easting, northing : array_like
        Coordinates as given (units of ``crs``); non-finite entries and
        entries beyond :data:`MAX_PROJECTED_M` are not fixes and are ignored.
    crs : pyproj.CRS
        The CRS the user said the coordinates are in.
    path : str or Path, optional
        The file, for the message.
    line_of : callable, optional
        Maps a list of 0-based rows to the file's line numbers.
    columns : tuple of str, optional
        The input columns of easting and northing, for the message.

    Raises
    ------
    ValueRangeError
        Most fixes are outside the CRS's valid range.

    Examples
    --------
    >>> utm = pyproj.CRS("EPSG:32616")
    >>> check_projected_fit([500000.0, 500001.0], [4.1e6, 4.1e6], utm)  # fits: no error
    >>> check_projected_fit([10.0, 11.0], [20.0, 20.0], utm, columns=("E", "N"))
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: column 'E': 2 of 2 fixes have eastings outside \
100-900 km (10 m, ...), so they cannot be in UTM zone 16N (WGS 84 / UTM zone 16N). Fix: \
omit --crs to read them as a local grid in metres, or name the CRS they were recorded in.
    """
    east = np.asarray(easting, float)
    north = np.asarray(northing, float)
    columns = columns or ("easting", "northing")
    with np.errstate(invalid="ignore"):
        ok = (np.abs(east) <= MAX_PROJECTED_M) & (np.abs(north) <= MAX_PROJECTED_M)
    rows = np.flatnonzero(ok)
    utm = _utm_ranges(crs)
    if rows.size == 0 or (utm is None and crs.area_of_use is None):
        return
    if utm is not None:
        zone, (e_lo, e_hi), (n_lo, n_hi) = utm
        out_east, out_north = utm_outside(east[rows], north[rows], crs)
    else:  # a sample of the fixes, to the CRS's geographic coordinates
        if rows.size > _AREA_SAMPLE:
            rows = rows[np.linspace(0, rows.size - 1, _AREA_SAMPLE).astype(int)]
        to_geo = pyproj.Transformer.from_crs(crs, crs.geodetic_crs, always_xy=True)
        with np.errstate(invalid="ignore", over="ignore"):
            lon, lat = to_geo.transform(east[rows], north[rows], errcheck=False)
        out_east, out_north = _outside_bounds(np.asarray(lon, float), np.asarray(lat, float), crs)
    outside = out_east | out_north
    if 2 * outside.sum() <= rows.size:
        return  # a few stray fixes do not decide it
    axis = 0 if out_east.any() else 1
    row = int(rows[np.flatnonzero(out_east if axis == 0 else out_north)[0]])
    line = None if line_of is None else line_of([row])[0]
    share = f"{int(outside.sum())} of {rows.size} fixes"
    degrees = (np.abs(east[rows]) <= 180.0) & (np.abs(north[rows]) <= 90.0)
    # degrees of a cart survey span a small fraction of a degree; a local grid spans metres
    span = max(np.ptp(east[rows][degrees]), np.ptp(north[rows][degrees])) if degrees.any() else 0
    if 2 * degrees.sum() > rows.size and span < 1.0:
        raise ValueRangeError(
            f"{int(degrees.sum())} of {rows.size} fixes have easting/northing within ±180/±90, "
            f"such as ({east[row]:g}, {north[row]:g}): these look like longitude/latitude "
            f"degrees, not {_unit(crs)} of {crs.name}",
            path=path,
            row=line,
            column=columns[0],
            fix="name those columns as longitude and latitude (--longitude-col/--latitude-col, "
            "or columns={'longitude': ..., 'latitude': ...}) and give --crs the projected CRS "
            "wanted, or omit it for the UTM zone",
        )
    if utm is None:
        rule = (
            f"{share}, such as ({east[row]:g}, {north[row]:g}), fall outside the area of use "
            f"of {crs.name} ({_area_text(crs.area_of_use)})"
        )
    elif axis == 0:
        rule = (
            f"{share} have eastings outside {e_lo / 1e3:g}-{e_hi / 1e3:g} km ({east[row]:g} m, "
            f"...), so they cannot be in UTM zone {zone} ({crs.name})"
        )
    else:
        rule = (
            f"{share} have northings outside {n_lo / 1e3:g}-{n_hi / 1e3:g} km "
            f"({north[row]:g} m, ...), so they cannot be in UTM zone {zone} ({crs.name})"
        )
    raise ValueRangeError(
        rule,
        path=path,
        row=line,
        column=columns[axis],
        fix="omit --crs to read them as a local grid in metres, or name the CRS they were "
        "recorded in",
    )


def utm_outside(easting, northing, crs):
    """Masks of fixes outside a UTM zone's eastings, and (only) outside its northings.

    The ranges are :data:`UTM_EASTING_M` and the hemisphere's :data:`UTM_NORTHING_M`.
    :func:`check_projected_fit` refuses coordinates when most fixes are outside; the
    readers flag the few that are (no fix).

    Parameters
    ----------
    easting, northing : array_like
        Coordinates (m) in ``crs``; non-finite entries are not outside.
    crs : pyproj.CRS
        The CRS the coordinates are said to be in.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray) or None
        Boolean masks (out in easting; in easting but out in northing), or None when
        ``crs`` is not a UTM zone in metres.

    Examples
    --------
    >>> out_east, out_north = utm_outside([5e5, 5e4, 5e5], [4.1e6, 4.1e6, 9.9e6],
    ...                                   pyproj.CRS("EPSG:32616"))
    >>> out_east.tolist(), out_north.tolist()
    ([False, True, False], [False, False, True])
    """
    utm = _utm_ranges(crs)
    if utm is None:
        return None
    _, (e_lo, e_hi), (n_lo, n_hi) = utm
    east = np.asarray(easting, float)
    north = np.asarray(northing, float)
    with np.errstate(invalid="ignore"):
        out_east = (east < e_lo) | (east > e_hi)
        out_north = ~out_east & ((north < n_lo) | (north > n_hi))
    return out_east, out_north


def check_geographic_fit(
    longitude, latitude, northing, crs, *, path=None, line_of=None, columns=None
):
    """Refuse a target CRS far from geographic data (e.g. the wrong UTM zone).

    For a UTM zone most fixes must lie within :data:`UTM_MAX_OFFSET_DEG` of
    its central meridian (data in a neighbouring zone may be projected into it)
    and project into the hemisphere's :data:`UTM_NORTHING_M`; for another CRS
    with a known area of use most fixes must fall in that area (widened by 1°
    or a quarter of its size).

    Parameters
    ----------
    longitude, latitude : array_like
        Degrees (WGS 84); NaN where a row has no fix.
    northing : array_like
        The same points' northings in ``crs`` (m), for the hemisphere of a UTM zone.
    crs : pyproj.CRS
        The target CRS the user asked for.
    path, line_of : optional
        The file and the 0-based row -> line number map, for the message.
    columns : tuple of str, optional
        The input columns of longitude and latitude, for the message.

    Raises
    ------
    ValueRangeError
        Naming the CRS, the data's longitude and latitude and the UTM zone
        that fits them (:func:`utm_crs_for`).

    Examples
    --------
    >>> lon, lat = [-87.0, -87.0], [37.0, 37.00001]
    >>> e, n = project_lonlat(lon, lat, pyproj.CRS("EPSG:32633"))
    >>> check_geographic_fit(lon, lat, n, pyproj.CRS("EPSG:32633"))
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: column 'longitude': the data (longitude -87.0°, \
latitude 37.0°) are far from WGS 84 / UTM zone 33N (central meridian 15° E): 2 of 2 fixes \
lie more than 9° from its central meridian, beyond its neighbouring zones. Fix: use --crs \
EPSG:32616 (WGS 84 / UTM zone 16N, the zone of the data) or omit --crs to have it chosen.
    """
    lon = np.asarray(longitude, float)
    lat = np.asarray(latitude, float)
    north = np.asarray(northing, float)
    columns = columns or ("longitude", "latitude")
    ok = np.isfinite(lon) & np.isfinite(lat)
    if not ok.any():
        return
    utm = _utm_ranges(crs)
    if utm is not None:
        zone, _, (n_lo, n_hi) = utm
        meridian = _central_meridian(crs)
        with np.errstate(invalid="ignore"):
            out_east = ok & ~(np.abs(_wrap(lon - meridian)) <= UTM_MAX_OFFSET_DEG)
            out_north = ok & ~out_east & ~((north >= n_lo) & (north <= n_hi))
        where = f" (central meridian {abs(meridian):g}° {'E' if meridian >= 0 else 'W'})"
        how = (
            f"lie more than {UTM_MAX_OFFSET_DEG:g}° from its central meridian, beyond its "
            "neighbouring zones"
            if out_east.any()
            else f"project outside its northings of {n_lo / 1e3:g}-{n_hi / 1e3:g} km"
        )
    else:
        if crs.area_of_use is None:
            return
        out_east, out_north = _outside_bounds(lon, lat, crs)
        out_east &= ok
        out_north &= ok
        where = ""
        how = f"lie outside its area of use ({_area_text(crs.area_of_use)})"
    outside = out_east | out_north
    if 2 * outside.sum() <= ok.sum():
        return
    axis = 0 if out_east.any() else 1
    row = int(np.flatnonzero(out_east if axis == 0 else out_north)[0])
    west, east_edge = _longitude_span(lon[ok])
    centre = float(_wrap((west + east_edge) / 2))
    middle = float((np.nanmin(lat[ok]) + np.nanmax(lat[ok])) / 2)
    fitting = utm_crs_for(lon, lat)
    raise ValueRangeError(
        f"the data (longitude {centre:.1f}°, latitude {middle:.1f}°) are far from "
        f"{crs.name}{where}: {int(outside.sum())} of {int(ok.sum())} fixes {how}",
        path=path,
        row=None if line_of is None else line_of([row])[0],
        column=columns[axis],
        fix=f"use --crs EPSG:{fitting.to_epsg()} ({fitting.name}, the zone of the data) or "
        "omit --crs to have it chosen",
    )


# --------------------------------------------------------------------------- helpers


def _wrap(longitude):
    """Longitude (degrees) wrapped to [-180, 180)."""
    return (np.asarray(longitude, float) + 180.0) % 360.0 - 180.0


def _longitude_span(longitude):
    """West and east edges (degrees) of the data; east above 180 across the antimeridian."""
    west, east = float(longitude.min()), float(longitude.max())
    if east - west > 180.0:  # e.g. +179.9 and -179.9: the short way round is eastward
        shifted = np.where(longitude < 0.0, longitude + 360.0, longitude)
        west, east = float(shifted.min()), float(shifted.max())
    return west, east


def _utm_ranges(crs):
    """(zone, easting range, northing range) in metres for a UTM CRS, else None."""
    zone = getattr(crs, "utm_zone", None)
    if not zone or crs.axis_info[0].unit_name != "metre" or zone[-1] not in UTM_NORTHING_M:
        return None
    return zone, UTM_EASTING_M, UTM_NORTHING_M[zone[-1]]


def _central_meridian(crs):
    for param in crs.coordinate_operation.params:
        if "natural origin" in param.name and "Longitude" in param.name:
            return float(param.value)
    return float("nan")  # pragma: no cover - every UTM zone has one


def _unit(crs):
    unit = crs.axis_info[0].unit_name
    return {"metre": "metres"}.get(unit, unit)


def _area_text(area):
    return (
        f"longitude {area.west:g}° to {area.east:g}°, latitude {area.south:g}° to {area.north:g}°"
    )


def _outside_bounds(lon, lat, crs):
    """Masks of points outside the CRS's area of use in longitude, and (only) in latitude.

    The area is widened by 1° or a quarter of its size, whichever is more: data
    just across a boundary are still used with the CRS of the next area.
    Points that failed to transform (NaN) count as outside in longitude.
    """
    area = crs.area_of_use
    width = (area.east - area.west) % 360.0 or 360.0
    pad_lon = max(1.0, 0.25 * width)
    pad_lat = max(1.0, 0.25 * (area.north - area.south))
    with np.errstate(invalid="ignore"):
        if width + 2 * pad_lon >= 360.0:
            in_lon = np.isfinite(lon)
        elif area.west <= area.east:
            in_lon = (lon >= area.west - pad_lon) & (lon <= area.east + pad_lon)
        else:  # the area crosses the antimeridian
            in_lon = (lon >= area.west - pad_lon) | (lon <= area.east + pad_lon)
        in_lat = (lat >= area.south - pad_lat) & (lat <= area.north + pad_lat)
    out_lon = ~in_lon
    return out_lon, ~out_lon & ~in_lat
