"""Simulated cart paths: the report's idealized paths (Fig. 1) and realistic ground path (Fig. 3).

* The **idealized paths** (:data:`IDEALIZED_PATHS`): 500 fixes exactly one unit apart
  (straight chord length) along a line, five circular arcs and five sinusoids, used by
  the filter study of :mod:`processing.studies`.
* The **realistic ground path**: six boustrophedon passes with detours around
  obstacles, joined by half-circle turns, in the survey layout frame (``along``,
  ``across``) of :mod:`processing.simulation._terrain`.

Conventions (frames, angles, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize

from .._validation import check_count, check_number, check_option
from ..errors import SurveyError

__all__ = [
    "DETOURS",
    "IDEALIZED_PATHS",
    "MOTION_KINDS",
    "SINE_AMPLITUDE",
    "Detour",
    "idealized_curvature",
    "idealized_path",
    "realistic_ground_path",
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
#: The motion labels of the true state (``"stopped"`` is reserved for later simulations).
MOTION_KINDS = ("forward", "detour-left", "detour-right", "turn", "stopped")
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
    check_option("idealized path", name, IDEALIZED_PATHS)
    n = check_count("n", n, 3)
    step = check_number("step", step, low=0, low_open=True)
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
    check_option("idealized path", name, IDEALIZED_PATHS)
    n = check_count("n", n, 3)
    step = check_number("step", step, low=0, low_open=True)
    if name == "line":
        return np.arange(n) * step, np.zeros(n)
    if name in _ARC_FRACTIONS:
        fraction = _ARC_FRACTIONS[name]
        radius = _arc_radius(fraction, n, step)
        angle = np.arange(n) * (2 * np.pi * fraction / (n - 1))
        return radius * np.sin(angle), radius * (1 - np.cos(angle))
    easting, northing = _sine_path(_SINE_CYCLES[name], n, step)
    return easting.copy(), northing.copy()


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
    step = check_number("step", step, low=0, low_open=True, fix="pass e.g. step=0.05 (m)")
    pass_spacing = check_number("pass_spacing", pass_spacing, low=0, low_open=True)
    n_passes = check_count("n_passes", n_passes, 1)
    pass_length = check_number("pass_length", pass_length, low=0, low_open=True)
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
