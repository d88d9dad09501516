"""Simulated surveys: the report's cart paths (section 2.1) and GPS errors (section 2.3).

Two kinds of simulation live here.

* The **idealized paths** of the report's Fig. 1 (:data:`IDEALIZED_PATHS`): 500 fixes
  exactly one unit apart (straight chord length) along a line, five circular arcs and
  five sinusoids, used by the filter study of :mod:`processing.studies`.
* The **realistic survey** of the report's Fig. 3, made physical: a cart with four
  wheels and a GPS antenna on a mast drives six boustrophedon passes over a terrain
  surface. The tilt of the cart is not drawn at random: roll and pitch follow from the
  terrain heights under the wheels, and the antenna's horizontal offset from the
  sensor ground point follows from the attitude and the mast height.

Frames and angles
-----------------
World frame: local east-north-up (ENU), ``easting``/``northing``/``upward`` in metres.
Attitude follows the project's convention (and the aerospace one):

* ``heading``: degrees clockwise from north (0 = north, 90 = east);
* ``pitch``: degrees, positive nose (front) up;
* ``roll``: degrees, positive right side down;
* body frame forward-right-down (FRD); the antenna mast points along body −z (up).

The rotation from body FRD to world north-east-down (NED) is
``Rotation.from_euler("ZYX", [heading, pitch, roll], degrees=True)`` (intrinsic
yaw-pitch-roll); a NED vector (n, e, d) is the ENU vector (e, n, −d).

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

import functools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import linalg, optimize
from scipy.spatial.transform import Rotation

from .errors import SurveyError
from .survey import Survey

__all__ = [
    "IDEALIZED_PATHS",
    "SIMULATIONS",
    "MOTION_KINDS",
    "DETOURS",
    "DEFAULT_BUMPS",
    "DEFAULT_CRS",
    "SINE_AMPLITUDE",
    "Bump",
    "Detour",
    "Terrain",
    "SimulatedSurvey",
    "idealized_path",
    "idealized_curvature",
    "idealized_survey",
    "gps_errors",
    "terrain_upward",
    "cart_attitude",
    "antenna_offset",
    "realistic_ground_path",
    "realistic_survey",
    "simulate",
]

#: The idealized cart paths of the report's Fig. 1.
IDEALIZED_PATHS = (
    "line",
    "arc-1/8",
    "arc-1/4",
    "arc-1/2",
    "arc-3/4",
    "circle",
    "sine-1",
    "sine-2",
    "sine-3",
    "sine-4",
    "sine-5",
)
#: Every simulation :func:`simulate` knows.
SIMULATIONS = IDEALIZED_PATHS + ("realistic",)
#: The motion labels of the true state (``"stopped"`` is reserved for later simulations).
MOTION_KINDS = ("forward", "detour-left", "detour-right", "turn", "stopped")
#: The default projected CRS of simulated surveys (UTM 16N, as at ATD/JPG).
DEFAULT_CRS = "EPSG:32616"
#: Amplitude of the sinusoidal idealized paths, as a fraction of the path length
#: ((n - 1) × step): 0.04 × 499 ≈ 20 units, so that five cycles still fit (4 A c < length).
SINE_AMPLITUDE = 0.04

_ARC_FRACTIONS = {
    "arc-1/8": 1 / 8,
    "arc-1/4": 1 / 4,
    "arc-1/2": 1 / 2,
    "arc-3/4": 3 / 4,
    "circle": 1.0,
}
_SINE_CYCLES = {f"sine-{c}": c for c in range(1, 6)}


def _check_number(name, value, *, low=None, high=None, low_open=False, fix=None):
    """Return ``value`` as a float, or raise SurveyError naming the rule broken."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise SurveyError(
            f"{name} must be a number, got {value!r}", fix=fix or f"pass a number for {name}"
        ) from None
    bad = not np.isfinite(number)
    if low is not None:
        bad |= number <= low if low_open else number < low
    if high is not None:
        bad |= number > high
    if bad:
        rule = [] if low is None else [f"{'>' if low_open else '>='} {low}"]
        rule += [] if high is None else [f"<= {high}"]
        raise SurveyError(
            f"{name} must be finite{' and ' if rule else ''}{' and '.join(rule)}, got {value!r}",
            fix=fix or f"pass a valid {name}",
        )
    return number


def _check_count(name, value, minimum, fix=None):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise SurveyError(
            f"{name} must be a whole number >= {minimum}, got {value!r}",
            fix=fix or f"pass e.g. {name}={max(minimum, 2)}",
        )
    return int(value)


def _check_name(name, valid, what):
    if name not in valid:
        raise SurveyError(f"unknown {what} {name!r}", fix=f"choose one of {', '.join(valid)}")
    return name


# --------------------------------------------------------------------------- idealized


def _arc_radius(fraction, n, step):
    """Radius (m) of an arc of total turning 2π·fraction with n-1 chords of length step."""
    delta = 2 * np.pi * fraction / (n - 1)  # turning per step
    return step / (2 * np.sin(delta / 2))


def idealized_curvature(name, n=500, step=1.0):
    """The constant curvature of an idealized path, NaN for the sinusoids.

    Parameters
    ----------
    name : str
        One of :data:`IDEALIZED_PATHS`.
    n : int
        Number of fixes.
    step : float
        Distance between consecutive fixes (m).

    Returns
    -------
    float
        Curvature κ = 1/radius (1/m): 0 for ``"line"``, NaN for ``"sine-*"``.

    Examples
    --------
    >>> round(1 / idealized_curvature("circle"), 3)
    79.419
    """
    _check_name(name, IDEALIZED_PATHS, "idealized path")
    n = _check_count("n", n, 3)
    step = _check_number("step", step, low=0, low_open=True)
    if name == "line":
        return 0.0
    if name in _ARC_FRACTIONS:
        return float(1 / _arc_radius(_ARC_FRACTIONS[name], n, step))
    return float("nan")


@functools.lru_cache(maxsize=32)
def _sine_path(cycles, n, step):
    """Fixes exactly ``step`` apart on y = A sin(2π c x / X), ending at x = X (y = 0).

    The fixes are walked along the curve one chord at a time (each chord length
    solved with Brent's method), and the length X of the sinusoid is adjusted so
    that the last fix lands at the end of the last cycle.
    """
    amplitude = SINE_AMPLITUDE * (n - 1) * step

    def curve(x, length):
        return amplitude * np.sin(2 * np.pi * cycles * x / length)

    def walk(length):
        xs = np.empty(n)
        xs[0] = 0.0
        for i in range(1, n):
            x0, y0 = xs[i - 1], curve(xs[i - 1], length)

            def chord(x, x0=x0, y0=y0):
                return np.hypot(x - x0, curve(x, length) - y0) - step

            # chord(x0) = -step < 0 and chord(x0 + step) >= 0: the root is bracketed.
            xs[i] = optimize.brentq(chord, x0, x0 + step, xtol=1e-13, rtol=1e-15)
        return xs

    # First guess: the length whose arc length is (n - 1) * step (dense sampling).
    def arc_length(length):
        x = np.linspace(0.0, length, 20001)
        return np.sum(np.hypot(np.diff(x), np.diff(curve(x, length))))

    target = (n - 1) * step
    low = optimize.brentq(lambda length: arc_length(length) - target, 1e-3 * target, target)
    high = low * 1.05
    length = optimize.brentq(lambda length: walk(length)[-1] - length, low, high, xtol=1e-12)
    xs = walk(length)
    return xs, curve(xs, length)


def idealized_path(name, n=500, step=1.0):
    """An idealized cart path of the report's Fig. 1.

    Consecutive fixes are exactly ``step`` apart (straight-line distance), so 500
    fixes cover 499 steps. Every path starts at (0, 0) heading east.

    * ``"line"``: along easting.
    * ``"arc-1/8"`` ... ``"circle"``: circular arcs turning left (anticlockwise) by
      1/8, 1/4, 1/2, 3/4 and 1 full turn; the radius is
      ``step / (2 sin(θ / (2 (n - 1))))`` for total turning θ, i.e. 499/θ to within
      a relative 1e-5 (see :func:`idealized_curvature`).
    * ``"sine-1"`` ... ``"sine-5"``: ``northing = A sin(2π c easting / X)`` with
      ``A = SINE_AMPLITUDE * (n - 1) * step`` (20 units for 500 fixes) and c cycles,
      sampled at equal chord length; X is chosen so that the last fix ends the last
      cycle.

    Parameters
    ----------
    name : str
        One of :data:`IDEALIZED_PATHS`.
    n : int
        Number of fixes (>= 3).
    step : float
        Distance between consecutive fixes (m, or "units" as in the report).

    Returns
    -------
    easting, northing : numpy.ndarray
        Path coordinates (m), shape (n,).

    Examples
    --------
    >>> easting, northing = idealized_path("arc-1/4")
    >>> d = np.hypot(np.diff(easting), np.diff(northing))
    >>> bool(np.allclose(d, 1.0)), len(easting)
    (True, 500)
    """
    _check_name(name, IDEALIZED_PATHS, "idealized path")
    n = _check_count("n", n, 3)
    step = _check_number("step", step, low=0, low_open=True)
    if name == "line":
        return np.arange(n) * step, np.zeros(n)
    if name in _ARC_FRACTIONS:
        fraction = _ARC_FRACTIONS[name]
        radius = _arc_radius(fraction, n, step)
        angle = np.arange(n) * (2 * np.pi * fraction / (n - 1))
        return radius * np.sin(angle), radius * (1 - np.cos(angle))
    easting, northing = _sine_path(_SINE_CYCLES[name], n, step)
    return easting.copy(), northing.copy()


# --------------------------------------------------------------------------- GPS errors


def gps_errors(n, sigma2, rho, rng):
    """Jointly Gaussian GPS errors in easting and northing (report section 2.3).

    Uncorrelated standard normal samples are post-multiplied by the upper triangular
    Cholesky factor U of R = [[1, r], [r, 1]] (R = UᵀU) and scaled by √σ², so each
    row is N(0, σ² R).

    Parameters
    ----------
    n : int
        Number of fixes.
    sigma2 : float
        Error variance per axis (m²), >= 0.
    rho : float
        Correlation r between the easting and northing errors, -1 < r < 1.
    rng : numpy.random.Generator or int or None
        Random generator, or a seed for ``numpy.random.default_rng``.

    Returns
    -------
    numpy.ndarray
        Errors (m), shape (n, 2): columns easting, northing.

    Examples
    --------
    >>> e = gps_errors(100_000, 0.1, 0.5, np.random.default_rng(0))
    >>> np.round(np.cov(e.T), 2)
    array([[0.1 , 0.05],
           [0.05, 0.1 ]])
    """
    n = _check_count("n", n, 0)
    sigma2 = _check_number("sigma2", sigma2, low=0, fix="pass a variance >= 0 in m², e.g. 1e-4")
    rho = _check_number("rho", rho, fix="pass a correlation strictly between -1 and 1")
    if not -1 < rho < 1:
        raise SurveyError(
            f"rho must lie strictly between -1 and 1, got {rho!r}",
            fix="pass e.g. rho=0.9 (a correlation of ±1 has no Cholesky factor)",
        )
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    upper = linalg.cholesky(np.array([[1.0, rho], [rho, 1.0]]), lower=False)
    return np.sqrt(sigma2) * (rng.standard_normal((n, 2)) @ upper)


# --------------------------------------------------------------------------- terrain and cart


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


def _to_world(along, across, azimuth, origin):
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
    wheel_track = _check_number("wheel_track", wheel_track, low=0, low_open=True)
    wheelbase = _check_number("wheelbase", wheelbase, low=0, low_open=True)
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
    antenna_height = _check_number("antenna_height", antenna_height, low=0)
    yaw, pitch, roll = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(a, dtype=float)) for a in (heading, pitch, roll))
    )
    angles = np.stack([yaw, pitch, roll], axis=-1)
    ned = Rotation.from_euler("ZYX", angles, degrees=True).apply([0.0, 0.0, -antenna_height])
    ned = np.atleast_2d(ned)
    return ned[:, 1], ned[:, 0], -ned[:, 2]


# --------------------------------------------------------------------------- realistic path


@dataclass(frozen=True)
class Detour:
    """A sideways excursion of one pass around an obstacle, in the layout frame.

    Parameters
    ----------
    line : int
        Pass number (1-based).
    start, end : float
        Along-line extent (m) of the excursion.
    offset : float
        Signed sideways excursion (m) towards higher pass numbers (positive) or lower.
    ramp : float
        Along-line length (m) of the swerve out and of the swerve back (smootherstep).
    """

    line: int
    start: float
    end: float
    offset: float
    ramp: float = 0.2


#: The report's detours: passes 2-3 between along 2.5 and 3 m, passes 5-6 between 2 and
#: 3 m. Each pair dodges an obstacle lying between its two passes, so each pass swerves
#: away from it by 0.25 m: passes 2 (heading west) and 3 (east) swerve to their left,
#: passes 5 (east) and 6 (west) to their right.
DETOURS = (
    Detour(2, 2.5, 3.0, -0.25),
    Detour(3, 2.5, 3.0, 0.25),
    Detour(5, 2.0, 3.0, -0.25),
    Detour(6, 2.0, 3.0, 0.25),
)


def _smootherstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (u * (6 * u - 15) + 10)


def _detour_offset(along, detour):
    ramp = min(detour.ramp, (detour.end - detour.start) / 2)
    return (
        detour.offset
        * _smootherstep((along - detour.start) / ramp)
        * _smootherstep((detour.end - along) / ramp)
    )


def realistic_ground_path(
    *, step=0.05, pass_spacing=0.5, n_passes=6, pass_length=5.0, detours=DETOURS
):
    """The cart's ground path of the report's Fig. 3, in the layout frame.

    Passes alternate direction (odd passes towards +along, even towards −along) and
    are joined by half-circle turns of radius ``pass_spacing``/2 beyond the pass
    ends. Each pass is sampled at equal arc length, as close to ``step`` as a whole
    number of steps allows (exactly ``step`` on a pass without detour); each turn has
    ``round(π pass_spacing / (2 step))`` equal steps (16 for the defaults).

    Parameters
    ----------
    step : float
        Target distance between fixes (m).
    pass_spacing : float
        Distance between neighbouring passes (m).
    n_passes : int
        Number of passes.
    pass_length : float
        Length of each pass (m).
    detours : tuple of Detour
        Excursions around obstacles; those on passes beyond ``n_passes`` are ignored.

    Returns
    -------
    pandas.DataFrame
        Columns ``along``, ``across`` (m), ``line`` (pass number; turns belong to the
        pass they leave) and ``state`` (one of :data:`MOTION_KINDS`: the motion from
        this fix to the next).

    Examples
    --------
    >>> path = realistic_ground_path()
    >>> path["state"].value_counts()["turn"]  # 5 turns of 16 steps each
    np.int64(80)
    """
    step = _check_number("step", step, low=0, low_open=True, fix="pass e.g. step=0.05 (m)")
    pass_spacing = _check_number("pass_spacing", pass_spacing, low=0, low_open=True)
    n_passes = _check_count("n_passes", n_passes, 1)
    pass_length = _check_number("pass_length", pass_length, low=0, low_open=True)
    by_line = {}
    for detour in detours:
        if detour.line > n_passes:
            continue
        if not 0 <= detour.start < detour.end <= pass_length:
            raise SurveyError(
                f"the detour on pass {detour.line} spans along {detour.start}..{detour.end} m, "
                f"outside the pass (0..{pass_length} m)",
                fix="pass detours=() or a pass_length that holds them",
            )
        by_line.setdefault(detour.line, []).append(detour)

    along, across, line, state = [], [], [], []
    dense = np.linspace(0.0, pass_length, max(2001, int(pass_length / step) * 40 + 1))
    for p in range(1, n_passes + 1):
        c0 = (p - 1) * pass_spacing
        offset = np.zeros_like(dense)
        for detour in by_line.get(p, ()):
            offset += _detour_offset(dense, detour)
        a_dense = dense if p % 2 else dense[::-1]
        c_dense = c0 + (offset if p % 2 else offset[::-1])
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(a_dense), np.diff(c_dense)))])
        n_steps = max(1, round(s[-1] / step))
        s_fix = np.linspace(0.0, s[-1], n_steps + 1)
        a = np.interp(s_fix, s, a_dense)
        c = np.interp(s_fix, s, c_dense)
        off = c - c0
        moving = np.abs(off) > 1e-12
        moving = moving | np.append(moving[1:], False)  # the step leaving this fix swerves
        # Left of the direction of travel is +across on odd passes, -across on even ones.
        left = np.sign(off + np.append(off[1:], 0.0)) * (1 if p % 2 else -1) > 0
        kinds = np.where(moving, np.where(left, "detour-left", "detour-right"), "forward")
        if p < n_passes:
            kinds[-1] = "turn"
        along.append(a)
        across.append(c)
        line.append(np.full(len(a), p))
        state.append(kinds)
        if p < n_passes:  # the half circle to the next pass, its end excluded
            radius = pass_spacing / 2
            n_turn = max(2, round(np.pi * radius / step))
            phi = -np.pi / 2 + np.pi * np.arange(1, n_turn) / n_turn
            a_end = pass_length if p % 2 else 0.0
            sign = 1.0 if p % 2 else -1.0
            along.append(a_end + sign * radius * np.cos(phi))
            across.append(c0 + radius + radius * np.sin(phi))
            line.append(np.full(n_turn - 1, p))
            state.append(np.full(n_turn - 1, "turn"))
    return pd.DataFrame(
        {
            "along": np.concatenate(along),
            "across": np.concatenate(across),
            "line": np.concatenate(line),
            "state": np.concatenate(state),
        }
    )


def _heading(easting, northing):
    """Heading (degrees clockwise from north, 0..360) of a sampled path."""
    de, dn = np.gradient(easting), np.gradient(northing)
    return np.degrees(np.arctan2(de, dn)) % 360.0


# --------------------------------------------------------------------------- surveys


@dataclass(eq=False)
class SimulatedSurvey:
    """A simulated survey: what the field crew hands over, and the truth kept apart.

    Parameters
    ----------
    data : pandas.DataFrame
        The delivered fixes: ``easting``, ``northing`` (m), ``elevation`` (m, realistic
        survey only), ``time`` (s) and ``line``.
    truth : pandas.DataFrame
        Row for row: ``true_easting``, ``true_northing`` (the sensor ground point, m),
        ``true_state`` (one of :data:`MOTION_KINDS`) and, for the realistic survey,
        ``antenna_easting``, ``antenna_northing``, ``antenna_upward`` (error-free
        antenna, m), ``roll``, ``pitch``, ``heading`` (true attitude, degrees) and
        ``terrain_upward`` (ground height under the ground point, m).
    name : str
        The simulation's name (one of :data:`SIMULATIONS`).
    crs : str
        Projected CRS of the coordinates.
    parameters : dict
        The parameters that made it.
    terrain : Terrain, optional
        The ground (realistic survey), in the layout frame.
    """

    data: pd.DataFrame
    truth: pd.DataFrame
    name: str
    crs: str = DEFAULT_CRS
    parameters: dict = field(default_factory=dict)
    terrain: Terrain | None = None

    def __len__(self):
        return len(self.data)

    def to_survey(self, crs=None):
        """The delivered data as a :class:`processing.survey.Survey`.

        Parameters
        ----------
        crs : str or pyproj.CRS, optional
            Projected CRS to declare; the survey's own ``crs`` if None.

        Returns
        -------
        Survey
            Fixes from ``data`` (``has_fix`` True everywhere), ``table`` = ``data``,
            format ``"simulated"``.

        Examples
        --------
        >>> s = simulate("line", seed=1).to_survey()
        >>> s.n_fixes, s.format, s.crs.to_epsg()
        (500, 'simulated', 32616)
        """
        fixes = pd.DataFrame(
            {
                "easting": self.data["easting"].to_numpy(float),
                "northing": self.data["northing"].to_numpy(float),
                "has_fix": np.ones(len(self.data), dtype=bool),
            }
        )
        roles = {"easting": "easting", "northing": "northing"}
        for role in ("elevation", "time", "line"):
            if role in self.data:
                fixes[role] = self.data[role].to_numpy()
                roles[role] = role
        return Survey(
            fixes,
            table=self.data.copy(),
            crs=self.crs if crs is None else crs,
            roles=roles,
            format="simulated",
        )


def idealized_survey(name, *, sigma2=0.1, rho=0.0, seed=0, sample_interval=1.0, crs=DEFAULT_CRS):
    """GPS fixes along an idealized path of the report's Fig. 1.

    Parameters
    ----------
    name : str
        One of :data:`IDEALIZED_PATHS`.
    sigma2 : float
        GPS error variance per axis (units², the path having 1-unit steps).
    rho : float
        Correlation between the easting and northing errors.
    seed : int or numpy.random.SeedSequence
        Seed of the errors.
    sample_interval : float
        Time between fixes (s).
    crs : str
        Projected CRS to declare.

    Returns
    -------
    SimulatedSurvey
        ``data``: easting, northing, time, line (1); ``truth``: the path, state
        ``"forward"``.

    Examples
    --------
    >>> sim = idealized_survey("circle", sigma2=0.01, rho=0.5, seed=3)
    >>> list(sim.data.columns), len(sim)
    (['easting', 'northing', 'time', 'line'], 500)
    """
    true_e, true_n = idealized_path(name)
    sample_interval = _check_number("sample_interval", sample_interval, low=0, low_open=True)
    err = gps_errors(len(true_e), sigma2, rho, np.random.default_rng(seed))
    n = len(true_e)
    data = pd.DataFrame(
        {
            "easting": true_e + err[:, 0],
            "northing": true_n + err[:, 1],
            "time": np.arange(n) * sample_interval,
            "line": np.ones(n, dtype=int),
        }
    )
    truth = pd.DataFrame(
        {"true_easting": true_e, "true_northing": true_n, "true_state": ["forward"] * n}
    )
    params = {"sigma2": sigma2, "rho": rho, "seed": seed, "sample_interval": sample_interval}
    return SimulatedSurvey(data, truth, name=name, crs=crs, parameters=params)


def realistic_survey(
    *,
    sigma2=1e-4,
    rho=0.0,
    seed=0,
    step=0.05,
    pass_spacing=0.5,
    n_passes=6,
    pass_length=5.0,
    antenna_height=1.0,
    wheel_track=0.5,
    wheelbase=0.6,
    azimuth=90.0,
    origin=(0.0, 0.0),
    sample_interval=0.1,
    terrain=None,
    detours=DETOURS,
    elevation_sigma2=None,
    crs=DEFAULT_CRS,
):
    """The report's realistic survey (Fig. 3), with tilt from terrain and cart geometry.

    The sensor ground point follows :func:`realistic_ground_path`; the cart's heading
    is the direction of that path, its roll and pitch come from the terrain under its
    wheels (:func:`cart_attitude`), and the GPS antenna sits ``antenna_height`` up the
    mast from the deck above the ground point (:func:`antenna_offset`). The GPS fixes
    are the antenna's horizontal position plus :func:`gps_errors`.

    Parameters
    ----------
    sigma2 : float
        GPS error variance per horizontal axis (m²).
    rho : float
        Correlation between the easting and northing errors.
    seed : int or numpy.random.SeedSequence
        Seed of all the noise (horizontal first, then elevation).
    step : float
        Distance between fixes along the ground path (m).
    pass_spacing : float
        Distance between passes (m); turns are half circles of half this radius.
    n_passes : int
        Number of passes.
    pass_length : float
        Length of a pass (m).
    antenna_height : float
        Mast length from the deck to the antenna (m).
    wheel_track, wheelbase : float
        Distances between the left and right, and the front and rear, wheels (m).
    azimuth : float
        Direction of pass 1 (degrees clockwise from north).
    origin : (float, float)
        World (easting, northing) of the start of pass 1 (m).
    sample_interval : float
        Time between fixes (s).
    terrain : Terrain, optional
        The ground in the layout frame; :class:`Terrain` () if None.
    detours : tuple of Detour
        Excursions around obstacles (default :data:`DETOURS`).
    elevation_sigma2 : float, optional
        Variance of the elevation error (m²); ``sigma2`` if None.
    crs : str
        Projected CRS to declare.

    Returns
    -------
    SimulatedSurvey
        See :class:`SimulatedSurvey` for the columns.

    Examples
    --------
    >>> sim = realistic_survey(seed=1)
    >>> len(sim), sorted(sim.data["line"].unique().tolist())
    (705, [1, 2, 3, 4, 5, 6])
    >>> sorted(set(sim.truth["true_state"]))
    ['detour-left', 'detour-right', 'forward', 'turn']
    """
    sample_interval = _check_number("sample_interval", sample_interval, low=0, low_open=True)
    azimuth = _check_number("azimuth", azimuth, fix="pass degrees clockwise from north")
    try:
        origin = (float(origin[0]), float(origin[1]))
    except (TypeError, ValueError, IndexError):
        raise SurveyError(
            f"origin must be an (easting, northing) pair in metres, got {origin!r}",
            fix="pass e.g. origin=(500000.0, 4300000.0)",
        ) from None
    terrain = Terrain() if terrain is None else terrain
    elevation_sigma2 = sigma2 if elevation_sigma2 is None else elevation_sigma2
    elevation_sigma2 = _check_number("elevation_sigma2", elevation_sigma2, low=0)

    path = realistic_ground_path(
        step=step,
        pass_spacing=pass_spacing,
        n_passes=n_passes,
        pass_length=pass_length,
        detours=detours,
    )
    n = len(path)
    along, across = path["along"].to_numpy(), path["across"].to_numpy()
    true_e, true_n = _to_world(along, across, azimuth, origin)
    heading = _heading(true_e, true_n)

    def ground(e, nn):
        return terrain_upward(e, nn, terrain, azimuth=azimuth, origin=origin)

    roll, pitch, deck = cart_attitude(
        true_e, true_n, heading, ground, wheel_track=wheel_track, wheelbase=wheelbase
    )
    de, dn, du = antenna_offset(roll, pitch, heading, antenna_height)
    ant_e, ant_n, ant_u = true_e + de, true_n + dn, deck + du

    rng = np.random.default_rng(seed)
    err = gps_errors(n, sigma2, rho, rng)
    err_up = np.sqrt(elevation_sigma2) * rng.standard_normal(n)
    data = pd.DataFrame(
        {
            "easting": ant_e + err[:, 0],
            "northing": ant_n + err[:, 1],
            "elevation": ant_u + err_up,
            "time": np.arange(n) * sample_interval,
            "line": path["line"].to_numpy(),
        }
    )
    truth = pd.DataFrame(
        {
            "true_easting": true_e,
            "true_northing": true_n,
            "true_state": path["state"].to_numpy(),
            "antenna_easting": ant_e,
            "antenna_northing": ant_n,
            "antenna_upward": ant_u,
            "roll": roll,
            "pitch": pitch,
            "heading": heading,
            "terrain_upward": ground(true_e, true_n),
        }
    )
    params = {
        "sigma2": sigma2,
        "rho": rho,
        "seed": seed,
        "step": step,
        "pass_spacing": pass_spacing,
        "n_passes": n_passes,
        "pass_length": pass_length,
        "antenna_height": antenna_height,
        "wheel_track": wheel_track,
        "wheelbase": wheelbase,
        "azimuth": azimuth,
        "origin": origin,
        "sample_interval": sample_interval,
        "elevation_sigma2": elevation_sigma2,
    }
    return SimulatedSurvey(
        data, truth, name="realistic", crs=crs, parameters=params, terrain=terrain
    )


def simulate(name, *, sigma2=None, rho=0.0, seed=0):
    """Any simulation of :data:`SIMULATIONS` by name (what ``cartgps simulate`` runs).

    Parameters
    ----------
    name : str
        One of :data:`SIMULATIONS`.
    sigma2 : float, optional
        GPS error variance per axis; 0.1 (units²) for the idealized paths and
        1e-4 m² for ``"realistic"`` if None.
    rho : float
        Correlation between the easting and northing errors.
    seed : int
        Seed of the noise.

    Returns
    -------
    SimulatedSurvey

    Examples
    --------
    >>> simulate("realistic", seed=2).parameters["sigma2"]
    0.0001
    """
    _check_name(name, SIMULATIONS, "simulation")
    if name == "realistic":
        return realistic_survey(sigma2=1e-4 if sigma2 is None else sigma2, rho=rho, seed=seed)
    return idealized_survey(name, sigma2=0.1 if sigma2 is None else sigma2, rho=rho, seed=seed)
