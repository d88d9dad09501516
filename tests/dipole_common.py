"""Shared set-up of the dipole tests: the report's Table 1 and its survey geometry."""

import numpy as np

#: The report's Table 1 (EMI: all six; magnetics: 1 to 4 use θ, φ and d only).
TABLE_1 = [
    dict(m1=10.0, m2=20.0, inclination=90.0, azimuth=90.0, depth=0.75),
    dict(m1=10.0, m2=50.0, inclination=0.0, azimuth=0.0, depth=0.75),
    dict(m1=10.0, m2=50.0, inclination=0.0, azimuth=90.0, depth=0.75),
    dict(m1=10.0, m2=50.0, inclination=90.0, azimuth=0.0, depth=0.75),
    dict(m1=10.0, m2=50.0, inclination=90.0, azimuth=90.0, depth=0.75),
    dict(m1=10.0, m2=100.0, inclination=90.0, azimuth=90.0, depth=0.75),
]
#: EM61 bottom coil height above ground (m); depths are below the ground.
EMI_HEIGHT = 0.4
MAG_HEIGHT = 0.3
FIELD = dict(field_inclination=65.0, field_declination=-4.0)


def report_grid(half_east=1.5, north=(-2.5, 2.5)):
    """The report's sampling: 0.05 m down-track (northing), 0.5 m between passes."""
    grid_easting = np.arange(-half_east, half_east + 1e-9, 0.5)
    grid_northing = np.arange(north[0], north[1] + 1e-9, 0.05)
    east, north_ = np.meshgrid(grid_easting, grid_northing)
    return grid_easting, grid_northing, east, north_


def unit_axis(inclination, azimuth):
    """Unit vector of a target axis (degrees: from vertical, from east)."""
    t, p = np.radians(inclination), np.radians(azimuth)
    return np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
