"""Single-dipole fits: multi-start least squares with uncertainties, on points or grids.

Given EMI (EM61) or magnetometer data at sensor positions, find the target (position,
depth, polarisabilities and axis, or moment) that explains them. Starts come from the
position search (:mod:`processing.dipoles._search`), the data and seeded random
draws; the problem and its solvers are in :mod:`processing.dipoles._problem`.

Conventions (axes, angles, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_noise, check_number
from ..errors import ColumnError, ValueRangeError
from ._forward import (
    MAG_PARAMETERS,
    PARAMETER_NAMES,
    field_direction,
    kernel_angles,
    sensor_arrays,
)
from ._problem import DipoleProblem, multistart
from ._results import summarise
from ._search import candidates

__all__ = ["DEPTH_BOUNDS", "fit_emi", "fit_emi_grid", "fit_mag", "fit_mag_grid"]


#: Default depth bounds of the fits (m). A target right at the ground is singular for
#: sensors at ground level, and EM61/magnetometer carts see little below a few metres.
DEPTH_BOUNDS = (0.01, 10.0)


def field_setup(kind, field_inclination, field_declination):
    """Main-field unit vector and angles of a magnetic fit; (None, (None, None)) for EMI."""
    if kind != "mag":
        return None, (None, None)
    if field_inclination is None or field_declination is None:
        raise ValueRangeError(
            "a magnetic fit needs the Earth's field direction",
            fix="pass field_inclination and field_declination in degrees",
        )
    direction = field_direction(field_inclination, field_declination)
    return direction, (float(field_inclination), float(field_declination))


def default_bounds(kind, flat, bounds):
    """Per-parameter (low, high) of one dipole, defaults overridden by ``bounds``."""
    easting, northing = flat[0], flat[1]
    pad_e = max(1.0, 0.5 * float(np.ptp(easting)))
    pad_n = max(1.0, 0.5 * float(np.ptp(northing)))
    table = {
        "target_easting": (float(easting.min()) - pad_e, float(easting.max()) + pad_e),
        "target_northing": (float(northing.min()) - pad_n, float(northing.max()) + pad_n),
        "depth": DEPTH_BOUNDS,
    }
    if kind == "emi":
        # EM61 decay responses are positive: polarisabilities are non-negative.
        table.update(
            m1=(0.0, np.inf),
            m2=(0.0, np.inf),
            axis_inclination=(-np.inf, np.inf),
            axis_azimuth=(-np.inf, np.inf),
        )
    else:
        table.update({name: (-np.inf, np.inf) for name in MAG_PARAMETERS[3:]})
    for name, pair in (bounds or {}).items():
        if name not in table:
            raise ValueRangeError(
                f"bounds names an unknown parameter {name!r}",
                fix=f"use names from {', '.join(PARAMETER_NAMES[kind])}",
            )
        if name in ("axis_inclination", "axis_azimuth"):
            raise ValueRangeError(
                "EMI angles are fitted unbounded and then mapped to a canonical range",
                fix="leave axis_inclination and axis_azimuth out of bounds",
            )
        low, high = (float(v) for v in pair)
        if not low < high:
            raise ValueRangeError(
                f"bounds for {name} must satisfy low < high, got ({low}, {high})",
                fix="pass (low, high) with low < high",
            )
        if name == "depth" and low <= 0:
            raise ValueRangeError(
                f"the lower depth bound must be > 0 m, got {low}",
                fix="pass a positive lower depth bound",
            )
        table[name] = (low, high)
    names = PARAMETER_NAMES[kind]
    return np.array([table[n][0] for n in names]), np.array([table[n][1] for n in names])


def fit_data(easting, northing, upward, data, noise, n_parameters):
    """Validate the inputs of a fit; return (flat sensors, data, weights)."""
    shape, flat = sensor_arrays(easting, northing, upward)
    data = np.asarray(data, dtype=np.float64)
    if data.shape != shape:
        raise ColumnError(
            f"data has shape {data.shape} but the coordinates broadcast to {shape}",
            column="data",
            fix="pass one datum per sensor position",
        )
    data = data.ravel()
    for name, values in zip(("easting", "northing", "upward", "data"), (*flat, data), strict=True):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ValueRangeError(
                f"{name} of point {bad[0]} (0-based) is {values[bad[0]]}; "
                f"{bad.size} point(s) are not finite",
                column=name,
                fix="drop those points first (fit_emi_grid and fit_mag_grid mask NaN cells)",
            )
    if data.size <= n_parameters:
        raise ValueRangeError(
            f"a fit of {n_parameters} parameters needs more than {n_parameters} data, "
            f"got {data.size}",
            fix="fit a larger patch around the anomaly",
        )
    if noise is None:
        weights = None
    else:
        weights = 1.0 / check_noise(noise, shape)
    return flat, data, weights


def _peak(kind, flat, values):
    """Index of the anomaly peak: largest value for EMI, largest |value| for magnetics."""
    return int(np.argmax(values if kind == "emi" else np.abs(values)))


def depth_guess(kind, flat, values, index, low, high):
    """Depth from the half-maximum radius of the anomaly around the peak.

    A 1/r⁶ (EMI) peak falls to half at 0.51 z from its centre and a 1/r³
    (magnetic) one near 0.77 z, with z the sensor-to-target distance.
    """
    strength = values if kind == "emi" else np.abs(values)
    peak = strength[index]
    distance = np.hypot(flat[0] - flat[0][index], flat[1] - flat[1][index])
    below = distance[strength < 0.5 * peak]
    if below.size == 0 or peak <= 0:
        return float(np.clip(0.5, low, high))
    z = float(below.min()) / (0.51 if kind == "emi" else 0.77)
    return float(np.clip(z - flat[2][index], low + 1e-3 * (high - low), high))


def new_dipole(kind, flat, values, lower, upper, rng, informed):
    """A start for one dipole around the peak of ``values`` (amplitudes solved later)."""
    index = _peak(kind, flat, values)
    size = len(PARAMETER_NAMES[kind])
    params = np.zeros(size)
    e0, n0 = flat[0][index], flat[1][index]
    if informed:
        params[0], params[1] = e0, n0
        params[2] = depth_guess(kind, flat, values, index, lower[2], upper[2])
        if kind == "emi":
            # a horizontal axis along the longer extent of the half-maximum region
            params[5] = 0.5 * math.pi
            params[6] = strike_guess(flat, values, index)
    else:
        # within half a metre of the peak: the anomaly of a cart-sized target
        params[0] = e0 + rng.uniform(-0.5, 0.5)
        params[1] = n0 + rng.uniform(-0.5, 0.5)
        params[2] = rng.uniform(max(lower[2], 0.05), min(upper[2], 2.0))
        if kind == "emi":
            params[5] = rng.uniform(0.0, math.pi)
            params[6] = rng.uniform(0.0, math.pi)
    params[:3] = np.clip(params[:3], lower[:3], upper[:3])
    if kind == "emi":
        params[3:5] = 1.0
    return params


def screen(problem, start, dipole, lower, upper, keep=3):
    """The ``keep`` best variants of ``start`` on a coarse grid of one dipole's geometry.

    The informed start knows where the peak is but not the axis, and for magnetic
    or inclined targets the peak is offset from the target; a few dozen projected
    cost evaluations (each one kernel call and a 2- or 3-column linear solve) pick
    a variant in the right basin far more cheaply than extra local fits.
    """
    base = k = dipole * problem.size
    # depth steps of a factor 1.4: the cost rises steeply with a wrong depth
    depths = start[k + 2] * np.array([0.5, 0.7, 1.0, 1.4, 2.0])
    if problem.kind == "emi":
        angles = np.radians([0.0, 45.0, 90.0, 135.0])
        grid = [(0.0, 0.0, z, t, p) for z in depths for t in angles for p in angles]
        columns = [0, 1, 2, 5, 6]
    else:
        offsets = (-0.3, 0.0, 0.3)
        grid = [(de, dn, z) for z in depths for de in offsets for dn in offsets]
        columns = [0, 1, 2]
    free = set(problem.geometry.tolist())
    candidates = []
    for values in grid:
        candidate = start.copy()
        for column, value in zip(columns, values, strict=True):
            index = base + column
            if index not in free:
                continue
            candidate[index] = value + (start[index] if column < 2 else 0.0)
        candidate = np.clip(candidate, lower, upper)
        cost = problem.projected_cost(problem.to_projected(candidate))
        candidates.append((cost if np.isfinite(cost) else np.inf, len(candidates), candidate))
    candidates.sort(key=lambda item: item[:2])
    return [candidate for _, _, candidate in candidates[:keep]]


def search_starts(kind, flat, data, weights, centre, lower, upper, direction, fixed=()):
    """Starts from the position grid search of :mod:`processing.dipoles._search`.

    The search spans ±0.5 m around ``centre``: a pick can sit 0.3 m or more off an
    inclined target. With the location fixed, only depths are searched.
    """
    located = 0 in fixed
    starts = candidates(
        kind,
        *flat,
        data,
        centre,
        direction=direction,
        noise=None if weights is None else 1.0 / weights,
        radius=0.0 if located else 0.5,
        depth_bounds=(lower[2], upper[2]),
        keep=1 if located else 2,
    )
    if kind == "emi":  # public degrees -> the kernels' (θ, φ) in radians
        for s in starts:
            s[5:7] = kernel_angles(s[5], s[6])
    return [np.clip(s, lower, upper) for s in starts]


def strike_guess(flat, values, index):
    """The kernels' φ (radians, counter-clockwise from east) of the half-maximum region's axis."""
    strength = values
    mask = strength >= 0.5 * strength[index]
    if mask.sum() < 3:
        return 0.5 * math.pi
    de = flat[0][mask] - flat[0][index]
    dn = flat[1][mask] - flat[1][index]
    cov = np.cov(np.vstack([de, dn]))
    eigval, eigvec = np.linalg.eigh(cov)
    major = eigvec[:, np.argmax(eigval)]
    return math.atan2(major[1], major[0]) % math.pi


def _start_vector(kind, user, lower, upper):
    """A user's start dict (public units) as one dipole's parameter vector."""
    names = PARAMETER_NAMES[kind]
    unknown = set(user) - set(names)
    if unknown:
        raise ValueRangeError(
            f"start names unknown parameters {sorted(unknown)}",
            fix=f"use names from {', '.join(names)}",
        )
    params = 0.5 * (np.clip(lower, -1e3, 1e3) + np.clip(upper, -1e3, 1e3))
    params[2] = 0.5
    if kind == "emi":
        params[3:5] = 1.0
        params[5:7] = 0.5 * math.pi
    for i, name in enumerate(names):
        if name in user:
            value = check_number(f"start[{name!r}]", user[name])
            params[i] = value
            if name == "axis_inclination":
                params[i] = kernel_angles(value, 0.0)[0]
            elif name == "axis_azimuth":
                params[i] = kernel_angles(0.0, value)[1]
    return params


def _fit(
    kind,
    easting,
    northing,
    upward,
    data,
    *,
    direction,
    field_angles,
    start,
    n_starts,
    seed,
    fixed_location,
    bounds,
    noise,
):
    """Shared body of :func:`fit_emi` and :func:`fit_mag`."""
    size = len(PARAMETER_NAMES[kind])
    n_free = size - (0 if fixed_location is None else 2)
    flat, data, weights = fit_data(easting, northing, upward, data, noise, n_free)
    n_starts = int(check_number("n_starts", n_starts, low=0, high=10_000))
    rng = np.random.default_rng(seed)
    lower, upper = default_bounds(kind, flat, bounds)
    fixed = {}
    if fixed_location is not None:
        if len(fixed_location) != 2:
            raise ValueRangeError(
                f"fixed_location must be (easting, northing), got {fixed_location!r}",
                fix="pass fixed_location=(easting, northing) in metres, or None",
            )
        fixed = {
            0: check_number("fixed_location[0] (easting)", fixed_location[0], unit=" m"),
            1: check_number("fixed_location[1] (northing)", fixed_location[1], unit=" m"),
        }
    problem = DipoleProblem(kind, flat, data, weights, direction, 1, fixed)
    starts = [new_dipole(kind, flat, data, lower, upper, rng, informed=True)]
    if start is not None:
        starts.append(_start_vector(kind, start, lower, upper))
    starts += [
        new_dipole(kind, flat, data, lower, upper, rng, informed=False) for _ in range(n_starts)
    ]
    for s in starts:
        for index, value in fixed.items():
            s[index] = value
    # one screened informed start: the grid-search starts below cover its basins
    starts[:1] = screen(problem, starts[0], 0, lower, upper, keep=1)
    index = _peak(kind, flat, data)
    centre = (fixed[0], fixed[1]) if fixed else (flat[0][index], flat[1][index])
    starts[:0] = search_starts(kind, flat, data, weights, centre, lower, upper, direction, fixed)
    result, count = multistart(problem, starts, lower, upper)
    fits, _ = summarise(problem, result, count, noise is not None, field_angles)
    return fits[0]


def fit_emi(
    easting,
    northing,
    upward,
    data,
    *,
    start=None,
    n_starts=10,
    seed=0,
    fixed_location=None,
    bounds=None,
    noise=None,
):
    """Fit one EM61 dipole by multi-start bounded least squares.

    One start comes from the data: the target under the peak, a depth from the
    half-maximum radius, a horizontal axis along the anomaly's longer extent.
    ``n_starts`` more are drawn at random (seeded) within 0.5 m of the peak,
    depth 0.05–2 m and any axis, as the report's 10 random starts; ``m1`` and
    ``m2`` of every start are solved by non-negative linear least squares. Each
    start runs :func:`scipy.optimize.least_squares` (trust-region reflective,
    analytic Jacobian); the lowest cost wins.

    Parameters
    ----------
    easting, northing, upward : array_like
        Sensor coordinates (m), broadcast against each other.
    data : array_like
        Background-free EMI response (mV), one per sensor.
    start : dict, optional
        An extra start, by the names of :data:`EMI_PARAMETERS` (degrees for angles).
    n_starts : int
        Number of random starts besides the informed one (and ``start``).
    seed : int or numpy.random.Generator, optional
        Seed of the random starts; the same seed gives the same fit.
    fixed_location : tuple of float, optional
        ``(easting, northing)`` of the target (m), held fixed.
    bounds : dict, optional
        ``{name: (low, high)}`` overriding the defaults: the data extent padded by
        max(1 m, half the extent) for the location, :data:`DEPTH_BOUNDS` for the
        depth, ``[0, inf)`` for ``m1`` and ``m2``. Angles are not bounded.
    noise : float or array_like, optional
        Standard deviation of the data (mV). When given, residuals are weighted
        by 1/noise and the covariance is ``(JᵀWJ)⁻¹`` (noise taken as known);
        otherwise it is ``(JᵀJ)⁻¹ s²`` with ``s² = SS_res / (n - k)``.

    Returns
    -------
    DipoleFit
        ``kind="emi"``. The axis is canonical: the axes ``a`` and ``-a`` are the
        same target, so the fit reports the end with ``axis_azimuth`` in [0°, 180°)
        (clockwise from grid north) and ``axis_inclination`` in [−90°, 90°] (below
        the horizontal, positive down): ``axis_inclination > 0`` means the end
        towards ``axis_azimuth`` dips down. A vertical target may read ±90°, and a
        strike near north-south may read ``axis_azimuth`` ≈ 0° or ≈ 180° (the same
        line). ``m1 > m2`` (plate-like clutter) is allowed.

    Examples
    --------
    >>> from processing.dipoles import emi_response
    >>> e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.5), np.arange(-2, 2.01, 0.05))
    >>> data = emi_response(e, n, 0.4, target_easting=0.0, target_northing=0.0,
    ...     depth=0.75, m1=10.0, m2=20.0, axis_inclination=0.0, axis_azimuth=0.0)
    >>> fit = fit_emi(e, n, 0.4, data, n_starts=3)
    >>> {k: round(v, 4) + 0.0 for k, v in fit.parameters.items()}  # doctest: +NORMALIZE_WHITESPACE
    {'target_easting': 0.0, 'target_northing': 0.0, 'depth': 0.75, 'm1': 10.0, 'm2': 20.0,
     'axis_inclination': 0.0, 'axis_azimuth': 0.0}
    """
    return _fit(
        "emi",
        easting,
        northing,
        upward,
        data,
        direction=None,
        field_angles=(None, None),
        start=start,
        n_starts=n_starts,
        seed=seed,
        fixed_location=fixed_location,
        bounds=bounds,
        noise=noise,
    )


def fit_mag(
    easting,
    northing,
    upward,
    data,
    *,
    field_inclination,
    field_declination,
    start=None,
    n_starts=10,
    seed=0,
    fixed_location=None,
    bounds=None,
    noise=None,
):
    """Fit one magnetic dipole (position, depth, moment) by multi-start least squares.

    The moment enters linearly: every start takes its position and depth (one
    from the anomaly peak, ``n_starts`` seeded random ones within 0.5 m of it and
    0.05–2 m deep) and solves the moment by linear least squares; then all six
    parameters are refined jointly with the analytic Jacobian. The report's
    three-parameter form (θ, φ, amplitude) is returned as derived parameters.

    Parameters
    ----------
    easting, northing, upward : array_like
        Sensor coordinates (m).
    data : array_like
        Total-field anomaly (nT), base field removed (see :func:`remove_background`).
    field_inclination, field_declination : float
        Earth's field direction (degrees; inclination positive downward).
    start, n_starts, seed, fixed_location, bounds, noise
        As in :func:`fit_emi`; names from :data:`MAG_PARAMETERS`, noise in nT;
        moments are unbounded by default.

    Returns
    -------
    DipoleFit
        ``kind="mag"``; ``parameters`` also holds the moment's ``amplitude`` (A·m²)
        and direction: ``axis_inclination`` (−90° to 90°, below the horizontal,
        positive down) and ``axis_azimuth`` (0° to 360°, clockwise from grid north)
        of the end the moment points to.

    Examples
    --------
    >>> from processing.dipoles import mag_anomaly
    >>> e, n = np.meshgrid(np.arange(-2, 2.01, 0.5), np.arange(-2, 2.01, 0.1))
    >>> data = mag_anomaly(e, n, 0.3, target_easting=0.2, target_northing=-0.1,
    ...     depth=0.8, moment=(0.3, 0.4, -0.5), field_inclination=65.0,
    ...     field_declination=-3.0)
    >>> fit = fit_mag(e, n, 0.3, data, field_inclination=65.0, field_declination=-3.0,
    ...               n_starts=2)
    >>> [round(fit.parameters[k], 4) for k in ("depth", "moment_e", "moment_n", "moment_u")]
    [0.8, 0.3, 0.4, -0.5]
    """
    direction = field_direction(field_inclination, field_declination)
    return _fit(
        "mag",
        easting,
        northing,
        upward,
        data,
        direction=direction,
        field_angles=(float(field_inclination), float(field_declination)),
        start=start,
        n_starts=n_starts,
        seed=seed,
        fixed_location=fixed_location,
        bounds=bounds,
        noise=noise,
    )


def _grid_points(grid_easting, grid_northing, values):
    grid_easting = np.asarray(grid_easting, dtype=np.float64)
    grid_northing = np.asarray(grid_northing, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if grid_easting.ndim != 1 or grid_northing.ndim != 1:
        raise ColumnError(
            "grid_easting and grid_northing must be 1-D coordinate vectors",
            fix="pass the grid's easting and northing vectors, not a meshgrid",
        )
    if values.shape != (grid_northing.size, grid_easting.size):
        raise ColumnError(
            f"values must have shape (northing, easting) = "
            f"({grid_northing.size}, {grid_easting.size}), got {values.shape}",
            column="values",
            fix="pass values with rows along northing and columns along easting",
        )
    east, north = np.meshgrid(grid_easting, grid_northing)
    keep = np.isfinite(values)
    return east[keep], north[keep], values[keep]


def fit_emi_grid(grid_easting, grid_northing, values, upward, **kwargs):
    """Fit one EMI dipole to a gridded (interpolated) anomaly, as the report did.

    Parameters
    ----------
    grid_easting, grid_northing : array_like
        1-D grid coordinates (m).
    values : array_like
        2-D grid, shape ``(grid_northing.size, grid_easting.size)`` (mV); NaN
        cells (outside the data) are left out.
    upward : float
        Sensor height (m) of the grid.
    **kwargs
        Passed to :func:`fit_emi`.

    Returns
    -------
    DipoleFit

    Examples
    --------
    >>> from processing.dipoles import emi_response
    >>> ge, gn = np.arange(-1.5, 1.51, 0.1), np.arange(-1.5, 1.51, 0.1)
    >>> e, n = np.meshgrid(ge, gn)
    >>> grid = emi_response(e, n, 0.4, target_easting=0.0, target_northing=0.0,
    ...     depth=0.6, m1=5.0, m2=25.0, axis_inclination=-45.0, axis_azimuth=60.0)
    >>> grid[:3, :3] = np.nan
    >>> fit = fit_emi_grid(ge, gn, grid, 0.4, n_starts=2)
    >>> fit.n_points, round(fit.parameters["depth"], 4)
    (952, 0.6)
    """
    east, north, data = _grid_points(grid_easting, grid_northing, values)
    return fit_emi(east, north, upward, data, **kwargs)


def fit_mag_grid(grid_easting, grid_northing, values, upward, **kwargs):
    """Fit one magnetic dipole to a gridded anomaly; NaN cells are left out.

    Parameters
    ----------
    grid_easting, grid_northing : array_like
        1-D grid coordinates (m).
    values : array_like
        2-D grid (nT), shape ``(grid_northing.size, grid_easting.size)``.
    upward : float
        Sensor height (m).
    **kwargs
        Passed to :func:`fit_mag` (``field_inclination`` and ``field_declination``
        are required).

    Returns
    -------
    DipoleFit

    Examples
    --------
    >>> from processing.dipoles import mag_anomaly
    >>> g = np.arange(-1.5, 1.51, 0.1)
    >>> e, n = np.meshgrid(g, g)
    >>> grid = mag_anomaly(e, n, 0.3, target_easting=0.0, target_northing=0.0, depth=0.6,
    ...     moment=(0.0, 0.5, -0.5), field_inclination=60.0, field_declination=0.0)
    >>> fit = fit_mag_grid(g, g, grid, 0.3, field_inclination=60.0, field_declination=0.0,
    ...                    n_starts=1)
    >>> round(fit.parameters["amplitude"], 4)
    0.7071
    """
    east, north, data = _grid_points(grid_easting, grid_northing, values)
    return fit_mag(east, north, upward, data, **kwargs)
