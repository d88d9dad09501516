"""Coordinate reference systems: the UTM zone of a survey, and lon/lat projection.

Geographic input is projected once, in the readers, with :mod:`pyproj`.
"""

from __future__ import annotations

import numpy as np
import pyproj

__all__ = ["LOCAL_CRS_WKT", "WGS84", "project_lonlat", "utm_crs_for"]

#: A local engineering CRS in metres, for projected text input with no CRS known.
LOCAL_CRS_WKT = (
    'ENGCRS["Local survey grid (metres)",EDATUM["Local survey datum"],CS[Cartesian,2],'
    'AXIS["easting (E)",east,ORDER[1],LENGTHUNIT["metre",1]],'
    'AXIS["northing (N)",north,ORDER[2],LENGTHUNIT["metre",1]]]'
)
#: Geographic CRS of GNSS latitude/longitude.
WGS84 = "EPSG:4326"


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
    transformer = pyproj.Transformer.from_crs(WGS84, crs, always_xy=True)
    with np.errstate(invalid="ignore"):
        east, north = transformer.transform(lon, lat, errcheck=False)
    east = np.asarray(east, float).copy()
    north = np.asarray(north, float).copy()
    bad = ~(np.isfinite(east) & np.isfinite(north))
    east[bad] = np.nan
    north[bad] = np.nan
    return east, north
