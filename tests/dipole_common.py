"""Shared set-up of the dipole tests: the report's Table 1 and its survey geometry."""

import numpy as np

#: The report's Table 1 (EMI: all six; magnetics: 1 to 4 use the axis and d only), with
#: the report's (θ, φ_m) turned into axis_inclination = θ − 90° and
#: axis_azimuth = (90° − φ_m) mod 360° (docs/conventions.md, "The report's angles"):
#: θ = 90°, φ_m = 90° is a horizontal axis along the passes (north); θ = 0 vertical.
TABLE_1 = [
    dict(m1=10.0, m2=20.0, axis_inclination=0.0, axis_azimuth=0.0, depth=0.75),  # θ 90, φ 90
    dict(m1=10.0, m2=50.0, axis_inclination=-90.0, axis_azimuth=90.0, depth=0.75),  # θ 0, φ 0
    dict(m1=10.0, m2=50.0, axis_inclination=-90.0, axis_azimuth=0.0, depth=0.75),  # θ 0, φ 90
    dict(m1=10.0, m2=50.0, axis_inclination=0.0, axis_azimuth=90.0, depth=0.75),  # θ 90, φ 0
    dict(m1=10.0, m2=50.0, axis_inclination=0.0, axis_azimuth=0.0, depth=0.75),  # θ 90, φ 90
    dict(m1=10.0, m2=100.0, axis_inclination=0.0, axis_azimuth=0.0, depth=0.75),  # θ 90, φ 90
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


def unit_axis(axis_inclination, axis_azimuth):
    """Unit vector (east, north, up) of a target axis (degrees: below the horizontal,
    positive down; clockwise from north)."""
    i, a = np.radians(axis_inclination), np.radians(axis_azimuth)
    return np.array([np.cos(i) * np.sin(a), np.cos(i) * np.cos(a), -np.sin(i)])
