"""The physical ground, cart and mast model behind the realistic survey.

A terrain surface (a plane, a gentle undulation and Gaussian :class:`Bump` mounds,
:class:`Terrain`), the roll and pitch of a four-wheeled cart resting on it
(:func:`cart_attitude`), and the horizontal offset of a GPS antenna on a mast
that this tilt produces (:func:`antenna_offset`). :mod:`processing.simulation._simulate`
drives a cart over this model to make the report's realistic survey (Fig. 3).

Frames and angles (world ENU, body forward-right-down, heading-pitch-roll in degrees)
are the project's: ``docs/conventions.md``.

Survey layout frame (realistic survey)
--------------------------------------
The layout is defined in a local frame (``along``, ``across``) in metres: pass 1 runs
along ``across = 0`` from ``along = 0`` to ``pass_length``, pass p lies at
``across = (p - 1) * pass_spacing`` (passes numbered from the first, "bottom to top"
as in the report), and ``across`` points to the left of pass 1. The whole layout is
then turned so that ``along`` points to ``azimuth`` (degrees clockwise from north) and
moved so that its (0, 0) lands on ``origin``. With the defaults (azimuth 90°, origin
(0, 0)) ``along`` is easting and ``across`` is northing, as in the report's Fig. 3.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .._validation import check_number

__all__ = [
    "DEFAULT_BUMPS",
    "Bump",
    "Terrain",
    "antenna_offset",
    "cart_attitude",
    "terrain_upward",
]


@dataclass(frozen=True)
class Bump:
    """A Gaussian mound on the terrain, in the survey layout frame.

    Parameters
    ----------
    along, across : float
        Centre (m) in the layout frame.
    height : float
        Peak height (m).
    width : float
        Gaussian standard deviation (m); the full width at half height is 2.35 × width.
    """

    along: float
    across: float
    height: float = 0.06
    width: float = 0.1


#: The report's bumps: near along = 1 m under passes 2-5 and along = 4.2 m under passes
#: 3-6 (for the default 0.5 m pass spacing). Each mound sits on the wheel track shared by
#: two neighbouring passes, so one side of the cart rides over it: it rolls the cart.
DEFAULT_BUMPS = (
    Bump(1.0, 0.75),  # passes 2 and 3
    Bump(1.0, 1.75),  # passes 4 and 5
    Bump(4.2, 1.25),  # passes 3 and 4
    Bump(4.2, 2.25),  # passes 5 and 6
)


@dataclass(frozen=True)
class Terrain:
    """Ground surface ``upward = f(along, across)`` in the survey layout frame.

    The smooth ground is a plane (``datum`` at the layout origin, grades along and
    across) plus a gentle undulation
    ``undulation * sin(2π along / wavelength) * cos(2π across / wavelength)``;
    the :class:`Bump` mounds are added on top.

    Parameters
    ----------
    datum : float
        Ground height at the layout origin (m).
    grade_along, grade_across : float
        Slopes d(upward)/d(along) and d(upward)/d(across) (m/m).
    undulation : float
        Amplitude of the undulation (m).
    wavelength : float
        Wavelength of the undulation (m).
    bumps : tuple of Bump
        Local mounds.

    Examples
    --------
    >>> flat = Terrain(grade_along=0, grade_across=0, undulation=0, bumps=())
    >>> float(flat.upward(3.0, 1.0))
    0.0
    """

    datum: float = 0.0
    grade_along: float = 0.01
    grade_across: float = 0.005
    undulation: float = 0.01
    wavelength: float = 4.0
    bumps: tuple = field(default=DEFAULT_BUMPS)

    def upward(self, along, across):
        """Ground height (m) at layout coordinates ``along``, ``across`` (m)."""
        a = np.asarray(along, dtype=float)
        c = np.asarray(across, dtype=float)
        k = 2 * np.pi / self.wavelength
        z = self.datum + self.grade_along * a + self.grade_across * c
        z = z + self.undulation * np.sin(k * a) * np.cos(k * c)
        for bump in self.bumps:
            r2 = (a - bump.along) ** 2 + (c - bump.across) ** 2
            z = z + bump.height * np.exp(-r2 / (2 * bump.width**2))
        return z


def _layout_axes(azimuth):
    """Unit vectors (east, north) of the layout's ``along`` and ``across`` axes."""
    az = np.radians(azimuth)
    along = np.array([np.sin(az), np.cos(az)])
    across = np.array([-np.cos(az), np.sin(az)])  # 90° anticlockwise of along (its left)
    return along, across


def to_world(along, across, azimuth, origin):
    u, v = _layout_axes(azimuth)
    easting = origin[0] + along * u[0] + across * v[0]
    northing = origin[1] + along * u[1] + across * v[1]
    return easting, northing


def _to_layout(easting, northing, azimuth, origin):
    u, v = _layout_axes(azimuth)
    de = np.asarray(easting, dtype=float) - origin[0]
    dn = np.asarray(northing, dtype=float) - origin[1]
    return de * u[0] + dn * u[1], de * v[0] + dn * v[1]


def terrain_upward(easting, northing, terrain=None, *, azimuth=90.0, origin=(0.0, 0.0)):
    """Ground height under world positions, for a terrain placed like the survey.

    Parameters
    ----------
    easting, northing : array_like
        World positions (m).
    terrain : Terrain, optional
        The ground in the layout frame; the default :class:`Terrain` if None.
    azimuth : float
        Direction of the layout's ``along`` axis (degrees clockwise from north).
    origin : (float, float)
        World (easting, northing) of the layout origin (m).

    Returns
    -------
    numpy.ndarray
        Ground height (m).

    Examples
    --------
    >>> ramp = Terrain(grade_along=0.1, grade_across=0, undulation=0, bumps=())
    >>> float(terrain_upward(0.0, 2.0, ramp, azimuth=0.0))  # along points north
    0.2
    """
    terrain = Terrain() if terrain is None else terrain
    along, across = _to_layout(easting, northing, azimuth, origin)
    return terrain.upward(along, across)


def cart_attitude(easting, northing, heading, ground, *, wheel_track=0.5, wheelbase=0.6):
    """Roll and pitch of a four-wheeled cart resting on the ground.

    The wheels touch the ground at ±``wheelbase``/2 forward and ±``wheel_track``/2
    sideways (horizontal distances) of the ground point, turned by ``heading``. The
    cart deck is parallel to the least-squares plane through the four wheel heights,
    whose slopes are g_f = (front − rear)/wheelbase and g_r = (right − left)/track
    (each side the mean of its two wheels). For that plane the ZYX attitude is
    exact: ``pitch = atan(g_f)`` and ``roll = atan2(−g_r, √(1 + g_f²))``.

    Parameters
    ----------
    easting, northing : array_like
        Ground point of the cart (m), shape (n,).
    heading : array_like
        Heading (degrees clockwise from north), shape (n,).
    ground : callable
        ``ground(easting, northing) -> upward`` (m), vectorised.
    wheel_track : float
        Distance between the left and right wheels (m).
    wheelbase : float
        Distance between the front and rear wheels (m).

    Returns
    -------
    roll, pitch, upward : numpy.ndarray
        Roll (degrees, positive right side down), pitch (degrees, positive nose up)
        and the height of the deck plane above the ground point (m, mean wheel height).

    Examples
    --------
    >>> def slope(e, n):  # rises 10 cm per metre northwards
    ...     return 0.1 * np.asarray(n)
    >>> roll, pitch, up = cart_attitude([0.0], [0.0], [90.0], slope)  # heading east
    >>> round(float(roll[0]), 3), round(float(pitch[0]), 3)  # right (south) side down
    (5.711, 0.0)
    """
    wheel_track = check_number("wheel_track", wheel_track, low=0, low_open=True)
    wheelbase = check_number("wheelbase", wheelbase, low=0, low_open=True)
    e = np.asarray(easting, dtype=float)
    n = np.asarray(northing, dtype=float)
    h = np.radians(np.asarray(heading, dtype=float))
    forward = np.stack([np.sin(h), np.cos(h)])  # (east, north)
    right = np.stack([np.cos(h), -np.sin(h)])
    heights = {}
    for fb, sf in (("front", 0.5), ("rear", -0.5)):
        for lr, sr in (("right", 0.5), ("left", -0.5)):
            offset = sf * wheelbase * forward + sr * wheel_track * right
            heights[fb, lr] = np.asarray(ground(e + offset[0], n + offset[1]), dtype=float)
    front = (heights["front", "right"] + heights["front", "left"]) / 2
    rear = (heights["rear", "right"] + heights["rear", "left"]) / 2
    right_side = (heights["front", "right"] + heights["rear", "right"]) / 2
    left_side = (heights["front", "left"] + heights["rear", "left"]) / 2
    g_f = (front - rear) / wheelbase
    g_r = (right_side - left_side) / wheel_track
    pitch = np.degrees(np.arctan(g_f))
    roll = np.degrees(np.arctan2(-g_r, np.hypot(1.0, g_f)))
    return roll, pitch, (front + rear) / 2


def antenna_offset(roll, pitch, heading, antenna_height=1.0):
    """World offset of the antenna from the foot of its mast, given the attitude.

    The mast has length ``antenna_height`` along body −z (up) in the FRD body frame;
    it is turned to the world with
    ``Rotation.from_euler("ZYX", [heading, pitch, roll], degrees=True)`` (body FRD to
    world NED) and returned in ENU.

    Parameters
    ----------
    roll, pitch, heading : array_like
        Attitude (degrees; see the module docstring for the conventions).
    antenna_height : float
        Mast length (m).

    Returns
    -------
    d_easting, d_northing, d_upward : numpy.ndarray
        Offset (m) of the antenna from the mast foot.

    Examples
    --------
    >>> de, dn, du = antenna_offset([10.0], [0.0], [90.0], 1.0)  # heading east, right down
    >>> round(float(dn[0]), 4), round(float(de[0]), 4)  # leans south by sin(10°)
    (-0.1736, 0.0)
    """
    antenna_height = check_number("antenna_height", antenna_height, low=0)
    yaw, pitch, roll = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(a, dtype=float)) for a in (heading, pitch, roll))
    )
    angles = np.stack([yaw, pitch, roll], axis=-1)
    ned = Rotation.from_euler("ZYX", angles, degrees=True).apply([0.0, 0.0, -antenna_height])
    ned = np.atleast_2d(ned)
    return ned[:, 1], ned[:, 0], -ned[:, 2]
