"""Simulated surveys: the report's cart paths (section 2.1) and GPS errors (section 2.3).

Two kinds of simulation live here.

* The **idealized paths** of the report's Fig. 1 (:data:`IDEALIZED_PATHS`): 500 fixes
  exactly one unit apart (straight chord length) along a line, five circular arcs and
  five sinusoids, used by the filter study of :mod:`processing.studies._gps_filters`.
* The **realistic survey** of the report's Fig. 3, made physical: a cart with four
  wheels and a GPS antenna on a mast drives six boustrophedon passes over a terrain
  surface. The tilt of the cart is not drawn at random: roll and pitch follow from the
  terrain heights under the wheels, and the antenna's horizontal offset from the
  sensor ground point follows from the attitude and the mast height. That ground,
  cart and mast model lives in :mod:`processing.simulation._terrain` (its names are re-exported
  here); this module holds the paths, the GPS errors and the assembled surveys.

Conventions (frames, angles, units): ``docs/conventions.md``. The realistic survey's
layout frame (``along``, ``across``, turned to the pass ``azimuth``) is described in
:mod:`processing.simulation._terrain`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import linalg, optimize

from ..errors import SurveyError
from ..survey import Survey
from ._terrain import (
    DEFAULT_BUMPS,
    Bump,
    Terrain,
    _check_number,
    _to_world,
    antenna_offset,
    cart_attitude,
    terrain_upward,
)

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
    targets : pandas.DataFrame, optional
        Buried targets in world coordinates (:func:`processing.simulation.target_table`)
        when the survey carries sensor channels.
    imu : pandas.DataFrame, optional
        The IMU log at its own rate (``time``, ``roll``, ``pitch``, ``heading``) when
        the survey carries attitude.
    """

    data: pd.DataFrame
    truth: pd.DataFrame
    name: str
    crs: str = DEFAULT_CRS
    parameters: dict = field(default_factory=dict)
    terrain: Terrain | None = None
    targets: pd.DataFrame | None = None
    imu: pd.DataFrame | None = None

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
        for role in ("elevation", "time", "line", "roll", "pitch", "heading"):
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
    targets : sequence of processing.simulation.BuriedTarget, optional
        Buried objects: the survey then carries ``EM61`` (mV) and ``MAG`` (nT)
        channels read at the true sensor positions with instrument noise
        (:data:`processing.simulation.DEFAULT_TARGETS` is the example survey's set).
    attitude : bool
        Add IMU columns ``roll``, ``pitch``, ``heading`` (degrees): the true attitude
        logged at ``imu_rate`` with noise and bias, merged at each fix; the log at its
        own rate is kept in ``SimulatedSurvey.imu``.
    imu_rate : float
        IMU sampling rate (Hz).
    emi_height, mag_height : float
        Sensor heights above the ground (m).
    field : (float, float), optional
        Earth's field inclination and declination (degrees).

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
    targets=None,
    attitude=False,
    imu_rate=50.0,
    emi_height=0.4,
    mag_height=0.3,
    field=None,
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
    sensor_rng = np.random.default_rng(_child_seed(seed, 1))
    target_frame = None
    if targets is not None and len(targets):
        from ._sensors import DEFAULT_FIELD, sensor_channels, target_table

        field = DEFAULT_FIELD if field is None else tuple(field)
        target_frame = target_table(targets, azimuth=azimuth, origin=origin)
        channels = sensor_channels(
            true_e,
            true_n,
            target_frame,
            sensor_rng,
            emi_height=emi_height,
            mag_height=mag_height,
            field=field,
        )
        for name in channels:
            data[name] = channels[name].to_numpy()
    imu = None
    if attitude:
        from ._sensors import imu_log

        imu = imu_log(
            data["time"].to_numpy(),
            roll,
            pitch,
            heading,
            np.random.default_rng(_child_seed(seed, 2)),
            rate=imu_rate,
        )
        # the logger merges the latest IMU record at each fix
        latest = np.searchsorted(imu["time"].to_numpy(), data["time"].to_numpy() + 1e-9) - 1
        for name in ("roll", "pitch", "heading"):
            data[name] = imu[name].to_numpy()[np.clip(latest, 0, len(imu) - 1)]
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
        "attitude": bool(attitude),
        "imu_rate": imu_rate if attitude else None,
        "emi_height": emi_height if target_frame is not None else None,
        "mag_height": mag_height if target_frame is not None else None,
        "field": field if target_frame is not None else None,
    }
    return SimulatedSurvey(
        data,
        truth,
        name="realistic",
        crs=crs,
        parameters=params,
        terrain=terrain,
        targets=target_frame,
        imu=imu,
    )


def _child_seed(seed, key):
    """An independent stream for the sensors, leaving the GPS noise of ``seed`` unchanged."""
    if isinstance(seed, np.random.SeedSequence):
        return np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, key))
    return np.random.SeedSequence(seed, spawn_key=(key,))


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
