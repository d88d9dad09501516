"""Dipole fits: multi-start and multi-dipole least squares with uncertainties.

The inverse side of :mod:`processing.dipoles._dipole`: given EMI (EM61) or magnetometer data
at sensor positions, find the target (position, depth, polarisabilities and axis,
or moment) that explains them. Variable projection solves the amplitudes exactly
for each geometry, a few informed and random starts guard against local minima,
and the covariance comes from the Jacobian at the optimum. Also: joint fits of
several dipoles with BIC/AIC model selection (:func:`fit_multi`), fits on gridded
data, and background removal before fitting.

Conventions: ``docs/conventions.md`` (the target axis as in :mod:`processing.dipoles._dipole`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, nnls

from ..errors import ColumnError, ValueRangeError
from ._dipole import (
    _NAMES,
    MAG_PARAMETERS,
    _emi_jacobian_jit,
    _field_direction,
    _mag_jacobian_jit,
    _number,
    _option,
    _sensors,
    emi_response,
    mag_anomaly,
)
from ._dipole_search import _cholesky_solve

__all__ = [
    "BACKGROUND_METHODS",
    "CRITERIA",
    "DEPTH_BOUNDS",
    "KINDS",
    "DipoleFit",
    "MultiDipoleFit",
    "cancelling",
    "fit_emi",
    "fit_emi_grid",
    "fit_mag",
    "fit_mag_grid",
    "fit_multi",
    "fit_seeded",
    "refine_joint",
    "remove_background",
]

#: Sensor models that the fitters and :func:`remove_background` know.
KINDS = ("emi", "mag")
#: Model-selection criteria of :func:`fit_multi`.
CRITERIA = ("bic", "aic")
#: Background estimators of :func:`remove_background`.
BACKGROUND_METHODS = ("median", "plane")
#: Default depth bounds of the fits (m). A target right at the ground is singular for
#: sensors at ground level, and EM61/magnetometer carts see little below a few metres.
DEPTH_BOUNDS = (0.01, 10.0)

_LOG_DEPTH = (math.log(1e-3), math.log(1e3))
_AMPLITUDES = {"emi": (3, 4), "mag": (3, 4, 5)}
_ANGLES = {"emi": (5, 6), "mag": ()}
#: A dipole of :func:`fit_seeded` predicting more than this many times the largest
#: |datum| is one of a cancelling pair; a model holding one is never preferred.
CANCELLING_RATIO = 3.0


# --------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DipoleFit:
    """The result of one dipole fit.

    Attributes
    ----------
    kind : str
        ``"emi"`` or ``"mag"``.
    parameters : dict
        Fitted values. EMI: the names of :data:`EMI_PARAMETERS` (m, mV·m⁶, degrees).
        Magnetic: :data:`MAG_PARAMETERS` (m, A·m²) plus the derived ``amplitude``
        (A·m², ≥ 0), ``inclination`` (0–180°) and ``azimuth`` (0–360°) of the moment.
        EMI angles are in the canonical range described in :func:`fit_emi`.
    uncertainties : dict
        1-σ uncertainties, same keys and units; 0 for fixed parameters and ``inf``
        for parameters the data do not constrain (e.g. the azimuth of a vertical or
        spherical target). Derived magnetic angles come from linear propagation.
    covariance : ndarray
        Covariance of the free parameters, in the order of ``parameter_names``
        and in the public units (angles in degrees).
    parameter_names : tuple of str
        Names of the free parameters (rows and columns of ``covariance``).
    misfit : float
        RMS residual (data units).
    coherence : float
        ``R² = 1 - SS_res / SS_tot``.
    n_points : int
        Number of data fitted.
    m2_m1 : float or None
        ``m2 / m1`` for EMI (ordnance: roughly 2 to 10), ``None`` for magnetic fits.
    converged : bool
        Whether the best local fit met a convergence test (not the evaluation limit).
    n_starts : int
        Local fits run (informed, user and random starts).
    cost : float
        ``0.5 Σ (weighted residual)²`` at the optimum, as least squares reports it.
    field_inclination, field_declination : float or None
        Main-field direction (degrees) of a magnetic fit.
    """

    kind: str
    parameters: dict
    uncertainties: dict
    covariance: np.ndarray = field(repr=False)
    parameter_names: tuple
    misfit: float
    coherence: float
    n_points: int
    m2_m1: float | None
    converged: bool
    n_starts: int
    cost: float
    field_inclination: float | None = None
    field_declination: float | None = None

    def predict(self, easting, northing, upward):
        """Model values (mV or nT) of the fitted dipole at other sensors.

        Parameters
        ----------
        easting, northing, upward : array_like
            Sensor coordinates (m).

        Returns
        -------
        ndarray
            Predicted data.

        Examples
        --------
        >>> e, n = np.meshgrid(np.arange(-1, 1.01, 0.1), np.arange(-1, 1.01, 0.1))
        >>> data = emi_response(e, n, 0.4, target_easting=0.1, target_northing=0.0,
        ...     depth=0.5, m1=10.0, m2=30.0, inclination=90.0, azimuth=45.0)
        >>> fit = fit_emi(e, n, 0.4, data, n_starts=2)
        >>> bool(np.allclose(fit.predict(e, n, 0.4), data, atol=1e-6))
        True
        """
        p = self.parameters
        common = dict(
            target_easting=p["target_easting"],
            target_northing=p["target_northing"],
            depth=p["depth"],
        )
        if self.kind == "emi":
            return emi_response(
                easting,
                northing,
                upward,
                **common,
                m1=p["m1"],
                m2=p["m2"],
                inclination=p["inclination"],
                azimuth=p["azimuth"],
            )
        return mag_anomaly(
            easting,
            northing,
            upward,
            **common,
            moment=(p["moment_e"], p["moment_n"], p["moment_u"]),
            field_inclination=self.field_inclination,
            field_declination=self.field_declination,
        )


@dataclass(frozen=True)
class MultiDipoleFit:
    """Joint fits of 1 to ``max_dipoles`` dipoles and the chosen count.

    Attributes
    ----------
    kind : str
        ``"emi"`` or ``"mag"``.
    n_dipoles : int
        The chosen number of dipoles.
    dipoles : list of DipoleFit
        The chosen model's dipoles, strongest first; each carries its block of the
        joint covariance, and the joint fit's misfit, coherence and cost.
    table : list of dict
        One row per tried count: ``n_dipoles``, ``misfit``, ``bic``, ``aic``,
        ``n_parameters``.
    criterion : str
        The criterion used, one of :data:`CRITERIA`.
    fits : dict
        Every tried count → its list of DipoleFit.
    """

    kind: str
    n_dipoles: int
    dipoles: list
    table: list
    criterion: str
    fits: dict = field(repr=False)


# --------------------------------------------------------------------------------------
# Fitting machinery
# --------------------------------------------------------------------------------------


def _canonical_emi_angles(theta, phi):
    """Map an EMI axis (radians) to θ ∈ [0, π], φ ∈ [0, π); return (θ, φ, dθ'/dθ).

    ``a`` and ``-a`` give the same tensor, so (θ, φ) ≡ (π - θ, φ + π), and
    (θ, φ) ≡ (2π - θ, φ + π) names the same vector. φ' always differs from φ by a
    constant, so only θ's derivative can change sign (used for the covariance).
    """
    sign = 1.0
    theta = theta % (2.0 * math.pi)
    if theta > math.pi:
        theta = 2.0 * math.pi - theta
        phi += math.pi
        sign = -sign
    phi = phi % (2.0 * math.pi)
    if phi >= math.pi:
        phi -= math.pi
        theta = math.pi - theta
        sign = -sign
    return theta, phi % math.pi, sign


class _Problem:
    """Sum of ``n_dipoles`` dipoles of one kind, some parameters held fixed.

    Two views of the same least-squares problem:

    - the full problem over every free parameter (bounded, used for the final
      polish and the covariance);
    - its variable projection (Golub & Pereyra): the amplitudes (``m1``, ``m2`` or
      the moment) enter linearly, so for every geometry (position, depth, axis)
      they are solved exactly, by non-negative least squares for EMI, and the
      optimiser only sees the geometry. This halves the dimension, removes the
      valleys along which amplitude and depth trade off, and so needs far fewer
      iterations and falls into fewer local minima. Its Jacobian is Kaufman's
      approximation ``P⊥ ∂(A c)/∂x`` with ``P⊥`` the projector off the active
      amplitude columns.
    """

    def __init__(self, kind, flat, data, weights, direction, n_dipoles, fixed):
        self.kind = kind
        self.flat = flat
        self.data = data
        self.weights = weights
        self.wdata = data if weights is None else weights * data
        self.direction = direction
        self.n_dipoles = n_dipoles
        self.size = len(_NAMES[kind])
        total = self.size * n_dipoles
        self.full = np.zeros(total)
        for index, value in fixed.items():
            self.full[index] = value
        self.free = np.array([i for i in range(total) if i not in fixed], dtype=int)
        amplitudes = [k * self.size + j for k in range(n_dipoles) for j in _AMPLITUDES[kind]]
        self.amplitudes = np.array(amplitudes, dtype=int)
        self.geometry = np.array([i for i in self.free if i not in amplitudes], dtype=int)
        self.depths = (self.geometry % self.size) == 2
        # Whole metres near the data's centre: the optimisers work on offsets from it.
        centre = [float(np.round(0.5 * (np.min(c) + np.max(c)))) for c in flat[:2]]
        self.origin = np.zeros(total)
        self.origin[0 :: self.size] = centre[0]  # target_easting of every dipole
        self.origin[1 :: self.size] = centre[1]  # target_northing
        self._key = None
        self._projected_key = None

    def expand(self, x):
        full = self.full.copy()
        full[self.free] = x
        return full

    def evaluate(self, full):
        """Model values and full Jacobian (all parameters, angles per radian)."""
        n = self.flat[0].size
        value = np.zeros(n)
        jac = np.empty((n, full.size))
        for k in range(self.n_dipoles):
            params = full[k * self.size : (k + 1) * self.size]
            if self.kind == "emi":
                _emi_jacobian_jit(*self.flat, params, value, jac, k * self.size)
            else:
                _mag_jacobian_jit(*self.flat, params, self.direction, value, jac, k * self.size)
        return value, jac

    # -- the full problem ------------------------------------------------------------
    def _update(self, x):
        key = x.tobytes()
        if key != self._key:
            value, jac = self.evaluate(self.expand(x))
            self._residual = value - self.data
            self._jac = jac[:, self.free]
            if self.weights is not None:
                self._residual *= self.weights
                self._jac *= self.weights[:, None]
            self._key = key

    def residual(self, x):
        self._update(x)
        return self._residual

    def jacobian(self, x):
        self._update(x)
        return self._jac

    # -- the variable projection -----------------------------------------------------
    def with_geometry(self, g):
        """Full parameter vector for geometry ``g`` with the best amplitudes.

        Also returns the weighted design matrix of the active amplitude columns
        and the full Jacobian at unit amplitudes (reused by the projection).
        """
        full = self.full.copy()
        full[self.geometry] = g
        full[self.amplitudes] = 1.0
        _, jac = self.evaluate(full)
        # The amplitude columns do not depend on the amplitudes (the model is linear
        # in them), so one evaluation at unit amplitudes gives the design matrix.
        design = jac[:, self.amplitudes]
        if self.weights is not None:
            design *= self.weights[:, None]
        # Column scaling: EMI columns are ~1/r⁶ and badly scaled for nnls.
        norms = np.sqrt(np.einsum("ij,ij->j", design, design))
        norms[norms == 0] = 1.0
        design /= norms
        scaled = _solve_normal(design, design.T @ self.wdata)
        if self.kind == "emi" and np.any(scaled < 0):
            # only then the slower active-set solve (EMI polarisabilities are >= 0)
            scaled = nnls(design, self.wdata)[0]
            design = design[:, scaled > 0]
        full[self.amplitudes] = scaled / norms
        return full, design

    def _project(self, u):
        # u is the geometry with log(depth) in place of depth: the unbounded
        # Levenberg-Marquardt of the first stage then cannot lift a target through
        # the sensors.
        key = u.tobytes()
        if key != self._projected_key:
            g = u.copy()
            # exp of a clipped log depth (1 mm to 1 km): an excursion of the unbounded
            # first stage must neither overflow nor reach the sensors
            g[self.depths] = np.exp(np.clip(u[self.depths], _LOG_DEPTH[0], _LOG_DEPTH[1]))
            full, active = self.with_geometry(g)
            value, jac = self.evaluate(full)
            block = jac[:, self.geometry]
            residual = value - self.data
            if self.weights is not None:
                residual *= self.weights
                block *= self.weights[:, None]
            block[:, self.depths] *= g[self.depths]
            if active.shape[1]:
                # P⊥ B = B - A (AᵀA)⁻¹ AᵀB: a few small products instead of a QR
                block -= active @ _solve_normal(active, active.T @ block)
            self._p_residual, self._p_jac = residual, block
            self._projected_key = key
        return self._p_residual, self._p_jac

    def to_projected(self, full):
        """The projected-problem vector (log depths) of a full parameter vector."""
        u = full[self.geometry].copy()
        u[self.depths] = np.log(u[self.depths])
        return u

    def from_projected(self, u):
        """Full parameter vector (best amplitudes) of a projected-problem vector."""
        g = u.copy()
        g[self.depths] = np.exp(np.clip(u[self.depths], _LOG_DEPTH[0], _LOG_DEPTH[1]))
        return self.with_geometry(g)[0]

    def projected_residual(self, u):
        return self._project(u)[0]

    def projected_jacobian(self, u):
        return self._project(u)[1]

    def projected_cost(self, u):
        r = self._project(u)[0]
        return 0.5 * float(r @ r)


def _solve_normal(design, rhs):
    """Solve ``(AᵀA) x = rhs`` for column-scaled ``A``; least squares if singular.

    With unit-norm columns ``AᵀA`` is as well conditioned as the geometry allows
    (the condition number squares, but stays far from 1/eps for separable
    amplitudes), and solving the 2×2 or 3×3 system is much cheaper than a QR.
    """
    gram = design.T @ design
    vector = rhs.ndim == 1
    solution = np.array(rhs, dtype=np.float64, ndmin=2, order="C")
    if vector:
        solution = np.ascontiguousarray(solution.T)
    if _cholesky_solve(gram, solution):
        return solution[:, 0] if vector else solution
    return np.linalg.lstsq(gram, rhs, rcond=None)[0]


def _field_setup(kind, field_inclination, field_declination):
    """Main-field unit vector and angles of a magnetic fit; (None, (None, None)) for EMI."""
    if kind != "mag":
        return None, (None, None)
    if field_inclination is None or field_declination is None:
        raise ValueRangeError(
            "a magnetic fit needs the Earth's field direction",
            fix="pass field_inclination and field_declination in degrees",
        )
    direction = _field_direction(field_inclination, field_declination)
    return direction, (float(field_inclination), float(field_declination))


def _default_bounds(kind, flat, bounds):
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
            inclination=(-np.inf, np.inf),
            azimuth=(-np.inf, np.inf),
        )
    else:
        table.update({name: (-np.inf, np.inf) for name in MAG_PARAMETERS[3:]})
    for name, pair in (bounds or {}).items():
        if name not in table:
            raise ValueRangeError(
                f"bounds names an unknown parameter {name!r}",
                fix=f"use names from {', '.join(_NAMES[kind])}",
            )
        if name in ("inclination", "azimuth"):
            raise ValueRangeError(
                "EMI angles are fitted unbounded and then mapped to a canonical range",
                fix="leave inclination and azimuth out of bounds",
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
    names = _NAMES[kind]
    return np.array([table[n][0] for n in names]), np.array([table[n][1] for n in names])


def _fit_data(easting, northing, upward, data, noise, n_parameters):
    """Validate the inputs of a fit; return (flat sensors, data, weights)."""
    shape, flat = _sensors(easting, northing, upward)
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
        noise = np.broadcast_to(np.asarray(noise, dtype=np.float64), shape).ravel()
        if not np.all(np.isfinite(noise) & (noise > 0)):
            raise ValueRangeError(
                "noise must be positive and finite (data units)",
                column="noise",
                fix="pass the standard deviation of each datum, or None",
            )
        weights = 1.0 / noise
    return flat, data, weights


def _peak(kind, flat, values):
    """Index of the anomaly peak: largest value for EMI, largest |value| for magnetics."""
    return int(np.argmax(values if kind == "emi" else np.abs(values)))


def _depth_guess(kind, flat, values, index, low, high):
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


def _new_dipole(kind, flat, values, lower, upper, rng, informed):
    """A start for one dipole around the peak of ``values`` (amplitudes solved later)."""
    index = _peak(kind, flat, values)
    size = len(_NAMES[kind])
    params = np.zeros(size)
    e0, n0 = flat[0][index], flat[1][index]
    if informed:
        params[0], params[1] = e0, n0
        params[2] = _depth_guess(kind, flat, values, index, lower[2], upper[2])
        if kind == "emi":
            # a horizontal axis along the longer extent of the half-maximum region
            params[5] = 0.5 * math.pi
            params[6] = _strike_guess(flat, values, index)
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


def _screen(problem, start, dipole, lower, upper, keep=3):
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


def _search_starts(kind, flat, data, weights, centre, lower, upper, direction, fixed=()):
    """Starts from the position grid search of :mod:`processing.dipoles._dipole_search`.

    The search spans ±0.5 m around ``centre``: a pick can sit 0.3 m or more off an
    inclined target. With the location fixed, only depths are searched.
    """
    from ._dipole_search import candidates

    located = 0 in fixed
    starts = candidates(
        kind,
        *flat,
        data,
        centre,
        direction=direction,
        weights=weights,
        radius=0.0 if located else 0.5,
        depth_bounds=(lower[2], upper[2]),
        keep=1 if located else 2,
    )
    return [np.clip(s, lower, upper) for s in starts]


def _strike_guess(flat, values, index):
    """Azimuth (radians) of the principal axis of the half-maximum region."""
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


def _covariance(jac, cost, n, noise_known):
    """(JᵀJ)⁻¹ s² by SVD; directions the data cannot see get infinite variance."""
    k = jac.shape[1]
    _, singular, vt = np.linalg.svd(jac, full_matrices=False)
    # The cut-off follows numpy's matrix_rank default: below it, singular values are
    # rounding noise of the largest one.
    tolerance = singular.max(initial=0.0) * max(jac.shape) * np.finfo(float).eps
    good = singular > tolerance
    inverse = (vt[good].T / singular[good] ** 2) @ vt[good]
    s2 = 1.0 if noise_known else 2.0 * cost / max(n - k, 1)
    covariance = inverse * s2
    if not good.all():
        blind = np.any(np.abs(vt[~good]) > 1e-6, axis=0)
        covariance[blind, :] = np.inf
        covariance[:, blind] = np.inf
    return covariance


def _least_squares_from(origin, fun, x0, jac, bounds=None, **options):
    """:func:`scipy.optimize.least_squares` over the offsets ``x - origin``.

    Its step tolerance is relative to the size of x (MINPACK's ``delta <= xtol ·
    |D x|``): on target positions at UTM coordinates (4e6 m) ``xtol=1e-6`` stops
    Levenberg-Marquardt after its first step, metres from the minimum. Offsets from
    a local origin make every tolerance mean what it means near (0, 0).
    """
    if bounds is not None:
        options["bounds"] = (bounds[0] - origin, bounds[1] - origin)
    result = least_squares(
        lambda d: fun(d + origin), np.asarray(x0) - origin, jac=lambda d: jac(d + origin),
        **options,
    )  # fmt: skip
    result.x = result.x + origin
    return result


def _multistart(problem, starts, lower, upper):
    """Fit from every start by variable projection; polish the best on the full problem.

    Returns the polished least-squares result and the number of starts run.

    Stage 1 runs Levenberg-Marquardt (MINPACK, a few times cheaper per iteration
    than the bounded solvers on problems this small) on the projected problem
    from every start, to a loose tolerance: the basins of different local minima
    differ in cost by orders of magnitude, so this ranks the starts reliably.
    Stage 2 iterates only the best one to tight tolerances over all free
    parameters with the bounds (trust-region reflective), which also gives the
    Jacobian for the covariance.
    """
    best, best_cost, count = None, np.inf, 0

    def run(start):
        nonlocal best, best_cost, count
        count += 1
        u0 = problem.to_projected(np.clip(start, lower, upper))
        result = _least_squares_from(
            problem.origin[problem.geometry],
            problem.projected_residual,
            u0,
            problem.projected_jacobian,
            method="lm",
            x_scale="jac",
            ftol=1e-6,
            xtol=1e-6,
            gtol=1e-6,
            max_nfev=50,
        )
        if np.isfinite(result.cost) and result.cost < best_cost:
            best, best_cost = result.x, result.cost

    for start in starts:
        run(start)
    if best is None:
        best = problem.to_projected(np.clip(starts[0], lower, upper))
    if problem.kind == "emi":
        # The classic EMI ambiguity: an axial target (m2 > m1) and a plate-like one
        # (m1 > m2) with the axis turned 90 degrees fit similar anomalies. Restart
        # from the best fit with each dipole's axis turned to its two perpendiculars.
        found = problem.from_projected(best)
        for alternative in _perpendicular_axes(found, problem.n_dipoles, problem.size):
            run(alternative)
    full = problem.from_projected(best)
    polished = _polish(
        problem, full[problem.free], lower[problem.free], upper[problem.free], 1e-12, 200
    )
    return polished, count


def _polish(problem, x, lower, upper, tolerance, max_nfev):
    """Bounded trust-region least squares over the free parameters, from ``x``."""
    # strictly inside: trf starts from an interior point
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    x0 = np.clip(x, lower + 1e-9 * span, upper - 1e-9 * span)
    return _least_squares_from(
        problem.origin[problem.free],
        problem.residual,
        x0,
        problem.jacobian,
        bounds=(lower, upper),
        method="trf",
        x_scale="jac",
        ftol=tolerance,
        xtol=tolerance,
        gtol=tolerance,
        max_nfev=max_nfev,
    )


def _perpendicular_axes(full, n_dipoles, size):
    """Copies of ``full`` with one EMI dipole's axis turned to a perpendicular direction."""
    variants = []
    for k in range(n_dipoles):
        theta, phi = full[k * size + 5], full[k * size + 6]
        axis = np.array(
            [math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)]
        )
        horizontal = np.cross([0.0, 0.0, 1.0], axis)
        if np.linalg.norm(horizontal) < 1e-6:  # vertical axis: any horizontal one
            horizontal = np.array([math.cos(phi), math.sin(phi), 0.0])
        horizontal /= np.linalg.norm(horizontal)
        for b in (horizontal, np.cross(axis, horizontal)):
            variant = full.copy()
            variant[k * size + 5] = math.acos(np.clip(b[2], -1.0, 1.0))
            variant[k * size + 6] = math.atan2(b[1], b[0])
            variants.append(variant)
    return variants


def _start_vector(kind, user, lower, upper):
    """A user's start dict (public units) as one dipole's parameter vector."""
    names = _NAMES[kind]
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
            value = _number(f"start[{name!r}]", user[name])
            params[i] = math.radians(value) if name in ("inclination", "azimuth") else value
    return params


def _summarise(problem, result, n_starts, noise_known, field_angles):
    """DipoleFit per dipole from the best least-squares result."""
    kind, size = problem.kind, problem.size
    full = problem.expand(result.x)
    value, _ = problem.evaluate(full)
    residual = value - problem.data
    ss_res = float(residual @ residual)
    ss_tot = float(np.sum((problem.data - problem.data.mean()) ** 2))
    n = problem.data.size
    covariance = _covariance(result.jac, result.cost, n, noise_known)
    # Full-vector covariance (fixed parameters: zero variance).
    full_cov = np.zeros((full.size, full.size))
    full_cov[np.ix_(problem.free, problem.free)] = covariance
    signs = np.ones(full.size)
    for k in range(problem.n_dipoles):
        if kind == "emi":
            i_t, i_p = k * size + 5, k * size + 6
            full[i_t], full[i_p], signs[i_t] = _canonical_emi_angles(full[i_t], full[i_p])
    full_cov = full_cov * np.outer(signs, signs)
    degrees = np.ones(full.size)
    for k in range(problem.n_dipoles):
        for j in _ANGLES[kind]:
            degrees[k * size + j] = 180.0 / math.pi
    public_cov = full_cov * np.outer(degrees, degrees)
    # inf · 0 on fixed rows gives NaN; a fixed parameter has zero variance.
    public_cov[np.isnan(public_cov)] = 0.0
    fits = []
    for k in range(problem.n_dipoles):
        block = slice(k * size, (k + 1) * size)
        params = full[block] * degrees[block]
        cov = public_cov[block, block]
        free_local = [i - k * size for i in problem.free if k * size <= i < (k + 1) * size]
        names = _NAMES[kind]
        parameters = {name: float(v) for name, v in zip(names, params, strict=True)}
        sigma = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        uncertainties = {name: float(s) for name, s in zip(names, sigma, strict=True)}
        if kind == "emi":
            ratio = parameters["m2"] / parameters["m1"] if parameters["m1"] > 0 else np.inf
        else:
            ratio = None
            _moment_angles(parameters, uncertainties, cov[3:6, 3:6])
        fits.append(
            DipoleFit(
                kind=kind,
                parameters=parameters,
                uncertainties=uncertainties,
                covariance=cov[np.ix_(free_local, free_local)],
                parameter_names=tuple(names[i] for i in free_local),
                misfit=math.sqrt(ss_res / n),
                coherence=1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan"),
                n_points=n,
                m2_m1=None if ratio is None else float(ratio),
                converged=bool(result.status > 0),
                n_starts=n_starts,
                cost=float(result.cost),
                field_inclination=field_angles[0],
                field_declination=field_angles[1],
            )
        )
    return fits, ss_res


def _moment_angles(parameters, uncertainties, cov):
    """Add amplitude, inclination and azimuth of a moment, with propagated 1-σ."""
    m = np.array([parameters["moment_e"], parameters["moment_n"], parameters["moment_u"]])
    amplitude = float(np.linalg.norm(m))
    rho = math.hypot(m[0], m[1])
    parameters["amplitude"] = amplitude
    parameters["inclination"] = math.degrees(math.acos(m[2] / amplitude)) if amplitude else 0.0
    parameters["azimuth"] = math.degrees(math.atan2(m[1], m[0])) % 360.0
    if amplitude == 0 or rho == 0 or not np.all(np.isfinite(cov)):
        uncertainties.update(amplitude=np.inf, inclination=np.inf, azimuth=np.inf)
        return
    a2 = amplitude * amplitude
    # Derivatives of (|m|, θ, φ) with respect to (m_e, m_n, m_u); angles in degrees.
    d = np.array(
        [
            m / amplitude,
            np.array([m[2] * m[0] / (a2 * rho), m[2] * m[1] / (a2 * rho), -rho / a2])
            * 180.0
            / math.pi,
            np.array([-m[1] / rho**2, m[0] / rho**2, 0.0]) * 180.0 / math.pi,
        ]
    )
    sigma = np.sqrt(np.clip(np.diag(d @ cov @ d.T), 0.0, None))
    uncertainties.update(
        amplitude=float(sigma[0]), inclination=float(sigma[1]), azimuth=float(sigma[2])
    )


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
    size = len(_NAMES[kind])
    n_free = size - (0 if fixed_location is None else 2)
    flat, data, weights = _fit_data(easting, northing, upward, data, noise, n_free)
    n_starts = int(_number("n_starts", n_starts, low=0, high=10_000))
    rng = np.random.default_rng(seed)
    lower, upper = _default_bounds(kind, flat, bounds)
    fixed = {}
    if fixed_location is not None:
        if len(fixed_location) != 2:
            raise ValueRangeError(
                f"fixed_location must be (easting, northing), got {fixed_location!r}",
                fix="pass fixed_location=(easting, northing) in metres, or None",
            )
        fixed = {
            0: _number("fixed_location[0] (easting)", fixed_location[0], unit=" m"),
            1: _number("fixed_location[1] (northing)", fixed_location[1], unit=" m"),
        }
    problem = _Problem(kind, flat, data, weights, direction, 1, fixed)
    starts = [_new_dipole(kind, flat, data, lower, upper, rng, informed=True)]
    if start is not None:
        starts.append(_start_vector(kind, start, lower, upper))
    starts += [
        _new_dipole(kind, flat, data, lower, upper, rng, informed=False) for _ in range(n_starts)
    ]
    for s in starts:
        for index, value in fixed.items():
            s[index] = value
    # one screened informed start: the grid-search starts below cover its basins
    starts[:1] = _screen(problem, starts[0], 0, lower, upper, keep=1)
    index = _peak(kind, flat, data)
    centre = (fixed[0], fixed[1]) if fixed else (flat[0][index], flat[1][index])
    starts[:0] = _search_starts(kind, flat, data, weights, centre, lower, upper, direction, fixed)
    result, count = _multistart(problem, starts, lower, upper)
    fits, _ = _summarise(problem, result, count, noise is not None, field_angles)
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
        ``kind="emi"``. Angles are canonical: the axes ``a`` and ``-a`` are the same
        target, so the fit reports the one with azimuth φ ∈ [0°, 180°) and
        inclination θ ∈ [0°, 180°]; θ > 90° means the end towards φ dips down.
        This keeps horizontal targets (θ ≈ 90°, the common case) continuous; a
        vertical target may read θ ≈ 0° or ≈ 180°, and φ ≈ 0° and ≈ 180° are the
        same horizontal strike. ``m1 > m2`` (plate-like clutter) is allowed.

    Examples
    --------
    >>> e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.5), np.arange(-2, 2.01, 0.05))
    >>> data = emi_response(e, n, 0.4, target_easting=0.0, target_northing=0.0,
    ...     depth=0.75, m1=10.0, m2=20.0, inclination=90.0, azimuth=90.0)
    >>> fit = fit_emi(e, n, 0.4, data, n_starts=3)
    >>> {k: round(v, 4) + 0.0 for k, v in fit.parameters.items()}  # doctest: +NORMALIZE_WHITESPACE
    {'target_easting': 0.0, 'target_northing': 0.0, 'depth': 0.75, 'm1': 10.0, 'm2': 20.0,
     'inclination': 90.0, 'azimuth': 90.0}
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
        ``kind="mag"``; ``parameters`` also holds ``amplitude`` (A·m²),
        ``inclination`` (0–180° from up) and ``azimuth`` (0–360° from east) of the
        moment.

    Examples
    --------
    >>> e, n = np.meshgrid(np.arange(-2, 2.01, 0.5), np.arange(-2, 2.01, 0.1))
    >>> data = mag_anomaly(e, n, 0.3, target_easting=0.2, target_northing=-0.1,
    ...     depth=0.8, moment=(0.3, 0.4, -0.5), field_inclination=65.0,
    ...     field_declination=-3.0)
    >>> fit = fit_mag(e, n, 0.3, data, field_inclination=65.0, field_declination=-3.0,
    ...               n_starts=2)
    >>> [round(fit.parameters[k], 4) for k in ("depth", "moment_e", "moment_n", "moment_u")]
    [0.8, 0.3, 0.4, -0.5]
    """
    direction = _field_direction(field_inclination, field_declination)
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
    >>> ge, gn = np.arange(-1.5, 1.51, 0.1), np.arange(-1.5, 1.51, 0.1)
    >>> e, n = np.meshgrid(ge, gn)
    >>> grid = emi_response(e, n, 0.4, target_easting=0.0, target_northing=0.0,
    ...     depth=0.6, m1=5.0, m2=25.0, inclination=45.0, azimuth=30.0)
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


# --------------------------------------------------------------------------------------
# Overlapping anomalies
# --------------------------------------------------------------------------------------


def fit_multi(
    kind,
    easting,
    northing,
    upward,
    data,
    *,
    max_dipoles=3,
    criterion="bic",
    min_improvement=0.01,
    n_starts=10,
    seed=0,
    field_inclination=None,
    field_declination=None,
    bounds=None,
    noise=None,
):
    """Fit 1 to ``max_dipoles`` dipoles jointly and choose how many the data support.

    The one-dipole model is :func:`fit_emi` / :func:`fit_mag`. Each larger model
    starts from the previous one plus a new dipole at the peak of the previous
    model's residual (an informed start and ``n_starts`` random ones around it);
    all amplitudes are re-solved linearly for each start and all parameters refined
    jointly.

    **How the number is decided**: counts are tried in order and a dipole is added
    only while it both lowers the criterion (BIC ``n ln(SS_res/n) + k ln n`` or
    AIC ``n ln(SS_res/n) + 2k``, ``k`` free parameters) and lowers the RMS misfit by
    at least ``min_improvement`` times the standard deviation of the data. The
    second test stops noise-free or very clean data from "improving" with dipoles
    that only fit rounding error, where ``ln(SS_res)`` keeps falling.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    easting, northing, upward, data : array_like
        As in :func:`fit_emi` (mV) or :func:`fit_mag` (nT).
    max_dipoles : int
        Largest count tried (1 to 5).
    criterion : str
        One of :data:`CRITERIA`.
    min_improvement : float
        Least misfit reduction per added dipole, as a fraction of the data's
        standard deviation.
    n_starts, seed, bounds, noise
        As in :func:`fit_emi`; ``bounds`` apply to every dipole.
    field_inclination, field_declination : float, optional
        Required for ``kind="mag"`` (degrees).

    Returns
    -------
    MultiDipoleFit

    Examples
    --------
    >>> e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.25), np.arange(-1.5, 1.51, 0.05))
    >>> one = dict(depth=0.4, m1=10.0, m2=40.0, inclination=90.0, azimuth=0.0)
    >>> data = (emi_response(e, n, 0.4, target_easting=-0.4, target_northing=0.0, **one)
    ...         + emi_response(e, n, 0.4, target_easting=0.4, target_northing=0.1, **one))
    >>> result = fit_multi("emi", e, n, 0.4, data, max_dipoles=2, n_starts=2)
    >>> result.n_dipoles
    2
    """
    kind = _option("kind", kind, KINDS)
    criterion = _option("criterion", criterion, CRITERIA)
    max_dipoles = int(_number("max_dipoles", max_dipoles, low=1, high=5))
    min_improvement = _number("min_improvement", min_improvement, low=0.0)
    n_starts = int(_number("n_starts", n_starts, low=0, high=10_000))
    direction, field_angles = _field_setup(kind, field_inclination, field_declination)
    size = len(_NAMES[kind])
    flat, data, weights = _fit_data(easting, northing, upward, data, noise, size)
    rng = np.random.default_rng(seed)
    lower1, upper1 = _default_bounds(kind, flat, bounds)
    n = data.size
    spread = float(np.std(data))
    fits, table = {}, []
    previous = None
    for count in range(1, max_dipoles + 1):
        if count * size >= n:
            break
        problem = _Problem(kind, flat, data, weights, direction, count, {})
        lower, upper = np.tile(lower1, count), np.tile(upper1, count)
        if previous is None:
            starts = [_new_dipole(kind, flat, data, lower1, upper1, rng, True)]
            starts += [
                _new_dipole(kind, flat, data, lower1, upper1, rng, False) for _ in range(n_starts)
            ]
        else:
            model, _ = _Problem(kind, flat, data, weights, direction, count - 1, {}).evaluate(
                previous
            )
            residual = data - model
            starts = [
                np.concatenate(
                    [previous, _new_dipole(kind, flat, residual, lower1, upper1, rng, informed)]
                )
                for informed in [True] + [False] * n_starts
            ]
        starts[:1] = _screen(problem, starts[0], count - 1, lower, upper)
        result, n_run = _multistart(problem, starts, lower, upper)
        dipoles, ss_res = _summarise(problem, result, n_run, noise is not None, field_angles)
        previous = problem.expand(result.x)
        k = size * count
        # guard ln(0) for exact fits
        log_term = n * math.log(max(ss_res / n, np.finfo(float).tiny))
        strength = [_strength(kind, d) for d in dipoles]
        order = np.argsort(strength)[::-1]
        fits[count] = [dipoles[i] for i in order]
        table.append(
            {
                "n_dipoles": count,
                "misfit": dipoles[0].misfit,
                "bic": log_term + k * math.log(n),
                "aic": log_term + 2.0 * k,
                "n_parameters": k,
            }
        )
    chosen = 1
    for row, following in zip(table, table[1:], strict=False):
        better = following[criterion] < row[criterion]
        enough = row["misfit"] - following["misfit"] >= min_improvement * spread
        if not (better and enough):
            break
        chosen = following["n_dipoles"]
    return MultiDipoleFit(
        kind=kind,
        n_dipoles=chosen,
        dipoles=fits[chosen],
        table=table,
        criterion=criterion,
        fits=fits,
    )


def _search_around(problem, full, dipole, lower, upper):
    """``full`` with one dipole replaced by the best grid-search start near it.

    The others are held: the search sees the data minus their model. Keeps
    ``full`` when no candidate lowers the projected cost.
    """
    size = problem.size
    base = dipole * size
    full = problem.with_geometry(np.clip(full, lower, upper)[problem.geometry])[0]
    others = full.copy()
    amplitudes = [base + j for j in _AMPLITUDES[problem.kind]]
    others[amplitudes] = 0.0  # this dipole off: the model of the others
    model, _ = problem.evaluate(others)
    # the data near it: a joint problem may span many anomalies
    near = np.hypot(problem.flat[0] - full[base], problem.flat[1] - full[base + 1]) <= 1.2
    if near.sum() < 3 * size:
        return full
    candidates = _search_starts(
        problem.kind,
        tuple(f[near] for f in problem.flat),
        (problem.data - model)[near],
        None if problem.weights is None else problem.weights[near],
        (full[base], full[base + 1]),
        lower[base : base + size],
        upper[base : base + size],
        problem.direction,
    )
    trials = []
    for candidate in candidates:
        trial = full.copy()
        trial[base : base + size] = candidate
        trials.append(np.clip(trial, lower, upper))
    return _cheapest(problem, full, trials)


def _cheapest(problem, full, trials):
    """Whichever of ``full`` and ``trials`` has the least projected cost (``full`` on ties)."""
    best, best_cost = full, problem.projected_cost(problem.to_projected(full))
    for trial in trials:
        cost = problem.projected_cost(problem.to_projected(trial))
        if np.isfinite(cost) and cost < best_cost:
            best, best_cost = trial, cost
    return best


def _joint_start(problem, full, lower, upper):
    """``full`` with every dipole placed by the joint position search, if that is better.

    :func:`processing.dipoles.joint_positions` moves the dipoles over position
    grids with all their linear parts solved jointly; for EMI every combination of
    the dipoles' axial and plate-like tensor readings is then tried (the best by
    projected cost is kept).
    """
    from ._dipole_search import _matrix, axisymmetric, joint_positions

    size, count = problem.size, problem.n_dipoles
    full = np.clip(full, lower, upper)
    found, coef, _ = joint_positions(
        problem.kind,
        *problem.flat,
        problem.data,
        full.reshape(count, size)[:, :3],
        direction=problem.direction,
        weights=problem.weights,
        depth_bounds=(lower[2], upper[2]),
    )
    if problem.kind == "emi":
        readings = [axisymmetric(_matrix(c)) for c in coef]
        # 2^k combinations for small groups, else all axial and all plate-like
        combos = (
            itertools.product((0, 1), repeat=count) if count <= 3 else ((0,) * count, (1,) * count)
        )
        starts = []
        for combo in combos:
            parts = []
            for d, c in enumerate(combo):
                m1, m2, theta, phi = readings[d][c]
                parts.append([*found[d], max(m1, 1e-6), max(m2, 1e-6), theta, phi])
            starts.append(np.concatenate(parts))
    else:
        starts = [np.column_stack([found, coef]).ravel()]
    return _cheapest(problem, full, [np.clip(start, lower, upper) for start in starts])


def cancelling(fits, easting, northing, upward, data):
    """Whether some fit predicts far more than the data hold: one of a cancelling pair.

    Two close magnetic dipoles with large opposite moments fit a residual's
    gradient (position error, a non-dipolar target) better than any single one,
    and each alone is unphysical: it predicts more than :data:`CANCELLING_RATIO`
    times the largest |datum|. EMI dipoles cannot cancel (non-negative
    polarisabilities).

    Parameters
    ----------
    fits : sequence of DipoleFit
    easting, northing, upward, data : ndarray
        The fitted data (m; mV or nT).

    Returns
    -------
    bool
    """
    peak = float(np.max(np.abs(data))) if np.size(data) else 0.0
    return any(
        float(np.max(np.abs(f.predict(easting, northing, upward)))) > CANCELLING_RATIO * peak
        for f in fits
    )


def _seeded_start(kind, flat, data, seeds, lower1, upper1):
    """One dipole per seed (easting, northing): depth and strike from the nearest datum."""
    size = len(_NAMES[kind])
    parts = []
    for e0, n0 in seeds:
        index = int(np.argmin(np.hypot(flat[0] - e0, flat[1] - n0)))
        params = np.zeros(size)
        params[0], params[1] = e0, n0
        params[2] = _depth_guess(kind, flat, data, index, lower1[2], upper1[2])
        if kind == "emi":
            params[3:5] = 1.0
            params[5] = 0.5 * math.pi
            params[6] = _strike_guess(flat, np.abs(data), index)
        parts.append(np.clip(params, lower1, upper1))
    return np.concatenate(parts) if parts else np.zeros(0)


def fit_seeded(
    kind,
    easting,
    northing,
    upward,
    data,
    seeds,
    *,
    max_extra=1,
    prune=True,
    criterion="bic",
    min_improvement=0.01,
    n_starts=2,
    seed=0,
    field_inclination=None,
    field_declination=None,
    bounds=None,
    noise=None,
):
    """Fit one dipole per seed position jointly, then let the data add or drop dipoles.

    :func:`fit_multi` finds every dipole from residual peaks; when the anomalies
    were already picked (several overlapping ones, or the two lobes of a magnetic
    anomaly), starting each dipole at its pick is faster and lands in the right
    basin far more often. Each seeded dipole is first placed by the position grid
    search of :mod:`processing.dipoles._dipole_search` (±0.5 m, linear part solved exactly)
    on the data minus the others' model (two sweeps), then all are refined jointly
    from that start and
    ``n_starts`` perturbed copies. Then, as in :func:`fit_multi`, the weakest
    dipole is dropped while the smaller model is as good by the criterion or the
    misfit barely changes (``prune``; e.g. two seeds on one magnetic anomaly),
    and up to ``max_extra`` dipoles are added at the residual peak while each
    lowers the criterion and the RMS misfit by ``min_improvement`` times the
    data's standard deviation (two targets under one pick). A model holding a
    :func:`cancelling` pair (two dipoles with large opposite moments) is never
    preferred to one without.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    easting, northing, upward, data : array_like
        As in :func:`fit_emi` (mV) or :func:`fit_mag` (nT).
    seeds : array_like
        Shape (k, 2): start positions (easting, northing) in metres, k ≥ 1.
    max_extra : int
        Most dipoles added beyond the seeds.
    prune : bool
        Try dropping seeded dipoles the data do not need.
    criterion, min_improvement, n_starts, seed, bounds, noise
        As in :func:`fit_multi`.
    field_inclination, field_declination : float, optional
        Required for ``kind="mag"`` (degrees).

    Returns
    -------
    MultiDipoleFit
        ``dipoles`` are those of the chosen model, strongest first.

    Examples
    --------
    >>> e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.5), np.arange(-1.5, 1.51, 0.05))
    >>> one = dict(depth=0.5, m1=5.0, m2=30.0, inclination=90.0, azimuth=30.0)
    >>> data = (emi_response(e, n, 0.4, target_easting=-0.4, target_northing=0.0, **one)
    ...         + emi_response(e, n, 0.4, target_easting=0.5, target_northing=0.3, **one))
    >>> result = fit_seeded("emi", e, n, 0.4, data, [(-0.3, 0.1), (0.4, 0.2)], n_starts=1)
    >>> result.n_dipoles, sorted(round(d.parameters["depth"], 3) for d in result.dipoles)
    (2, [0.5, 0.5])
    """
    kind = _option("kind", kind, KINDS)
    criterion = _option("criterion", criterion, CRITERIA)
    max_extra = int(_number("max_extra", max_extra, low=0, high=4))
    min_improvement = _number("min_improvement", min_improvement, low=0.0)
    n_starts = int(_number("n_starts", n_starts, low=0, high=10_000))
    seeds = np.asarray(seeds, dtype=np.float64).reshape(-1, 2) if len(seeds) else np.zeros((0, 2))
    if seeds.shape[0] < 1 or not np.all(np.isfinite(seeds)):
        raise ValueRangeError(
            "seeds must be at least one finite (easting, northing) pair",
            fix="pass the picked anomaly positions, shape (k, 2), in metres",
        )
    direction, field_angles = _field_setup(kind, field_inclination, field_declination)
    size = len(_NAMES[kind])
    flat, data, weights = _fit_data(easting, northing, upward, data, noise, size)
    rng = np.random.default_rng(seed)
    lower1, upper1 = _default_bounds(kind, flat, bounds)
    n = data.size
    spread = float(np.std(data))

    def solve(full):
        count = full.size // size
        problem = _Problem(kind, flat, data, weights, direction, count, {})
        lower, upper = np.tile(lower1, count), np.tile(upper1, count)
        full = np.clip(full, lower, upper)
        for _ in range(2 if count > 1 else 1):
            for k in range(count):
                full = _search_around(problem, full, k, lower, upper)
        starts = [full]
        for _ in range(n_starts):
            jitter = full.copy()
            for k in range(count):
                jitter[k * size : k * size + 2] += rng.normal(scale=0.1, size=2)
                jitter[k * size + 2] *= rng.uniform(0.75, 1.33)
                if kind == "emi":
                    jitter[k * size + 5 : k * size + 7] = rng.uniform(0.0, math.pi, 2)
            starts.append(jitter)
        result, n_run = _multistart(problem, starts, lower, upper)
        dipoles, ss_res = _summarise(problem, result, n_run, noise is not None, field_angles)
        if weights is not None:
            ss_res = 2.0 * float(result.cost)  # weighted: per-datum noise (e.g. position error)
        log_term = n * math.log(max(ss_res / n, np.finfo(float).tiny))
        k = size * count
        row = {
            "n_dipoles": count,
            "misfit": dipoles[0].misfit,
            "bic": log_term + k * math.log(n),
            "aic": log_term + 2.0 * k,
            "n_parameters": k,
            "cancelling": cancelling(dipoles, *flat, data),
        }
        return problem.expand(result.x), dipoles, row

    def better(small, large):
        """Whether the larger model earns its extra dipole."""
        if large["cancelling"] != small["cancelling"]:
            return small["cancelling"]  # the model without a cancelling pair
        return (
            large[criterion] < small[criterion]
            and small["misfit"] - large["misfit"] >= min_improvement * spread
        )

    fits, table = {}, []
    full = _seeded_start(kind, flat, data, seeds, lower1, upper1)
    while full.size // size * size >= n:
        full = full[:-size]
    current = solve(full)
    fits[current[2]["n_dipoles"]] = current[1]
    table.append(current[2])
    while prune and current[2]["n_dipoles"] > 1:
        # weakest by its signal over these data: a shallow tiny dipole fitting a
        # wiggle can out-rank a deep real one by polarisability over depth⁶
        weakest = int(np.argmin([_energy(flat, d) for d in current[1]]))
        keep = np.delete(current[0].reshape(-1, size), weakest, axis=0).ravel()
        smaller = solve(keep)
        table.append(smaller[2])
        if better(smaller[2], current[2]):
            break
        current = smaller
        fits[current[2]["n_dipoles"]] = current[1]
    for _ in range(max_extra):
        count = current[2]["n_dipoles"] + 1
        if count * size >= n or count > 5:
            break
        model, _ = _Problem(kind, flat, data, weights, direction, count - 1, {}).evaluate(
            current[0]
        )
        extra = _new_dipole(kind, flat, data - model, lower1, upper1, rng, True)
        larger = solve(np.concatenate([current[0], extra]))
        table.append(larger[2])
        if not better(current[2], larger[2]):
            break
        current = larger
        fits[current[2]["n_dipoles"]] = current[1]
    order = np.argsort([_energy(flat, d) for d in current[1]])[::-1]
    return MultiDipoleFit(
        kind=kind,
        n_dipoles=current[2]["n_dipoles"],
        dipoles=[current[1][i] for i in order],
        table=table,
        criterion=criterion,
        fits=fits,
    )


def refine_joint(
    kind,
    easting,
    northing,
    upward,
    data,
    fits,
    *,
    field_inclination=None,
    field_declination=None,
    bounds=None,
    noise=None,
    max_nfev=100,
    search=False,
):
    """Refine many dipoles jointly over all their data, starting from separate fits.

    Fits of neighbouring anomalies made on separate windows each see the other's
    tail; one joint least-squares fit of every dipole over the union of the data
    removes that bias. Only a local refinement from the given fits (variable
    projection, then a bounded polish of every parameter); the joint covariance's
    blocks give each dipole's uncertainties.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    easting, northing, upward, data : array_like
        As in :func:`fit_emi` (mV) or :func:`fit_mag` (nT).
    fits : sequence of DipoleFit
        Starting dipoles, all of ``kind``.
    field_inclination, field_declination : float, optional
        Required for ``kind="mag"`` (degrees).
    bounds, noise
        As in :func:`fit_emi`.
    max_nfev : int
        Most evaluations of each stage.
    search : bool
        Also start from the joint position search of
        :func:`processing.dipoles.joint_positions` (all dipoles' positions on
        grids, their linear parts solved jointly) and keep the better fit: a close
        pair fitted one at a time often ends with the stronger target's dipole
        between the two and the weaker one off to the side.

    Returns
    -------
    list of DipoleFit
        In the order of ``fits``; each has the joint misfit and coherence.

    Examples
    --------
    >>> e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.5), np.arange(-1.5, 1.51, 0.05))
    >>> one = dict(depth=0.5, m1=5.0, m2=30.0, inclination=90.0, azimuth=30.0)
    >>> data = (emi_response(e, n, 0.4, target_easting=-0.4, target_northing=0.0, **one)
    ...         + emi_response(e, n, 0.4, target_easting=0.5, target_northing=0.3, **one))
    >>> starts = fit_seeded("emi", e, n, 0.4, data, [(-0.3, 0.1), (0.4, 0.2)], n_starts=0)
    >>> starts = starts.dipoles
    >>> joint = refine_joint("emi", e, n, 0.4, data, starts)
    >>> sorted(round(f.parameters["depth"], 3) for f in joint)
    [0.5, 0.5]
    """
    kind = _option("kind", kind, KINDS)
    fits = list(fits)
    if not fits or any(f.kind != kind for f in fits):
        raise ValueRangeError(
            f"refine_joint needs at least one {kind} DipoleFit", fix="pass the fits to refine"
        )
    direction, field_angles = _field_setup(kind, field_inclination, field_declination)
    names = _NAMES[kind]
    size = len(names)
    flat, data, weights = _fit_data(easting, northing, upward, data, noise, size * len(fits))
    lower1, upper1 = _default_bounds(kind, flat, bounds)
    count = len(fits)
    lower, upper = np.tile(lower1, count), np.tile(upper1, count)
    start = np.concatenate(
        [
            [
                math.radians(f.parameters[name])
                if name in ("inclination", "azimuth") and kind == "emi"
                else f.parameters[name]
                for name in names
            ]
            for f in fits
        ]
    )
    problem = _Problem(kind, flat, data, weights, direction, count, {})
    if search and count > 1:
        start = np.clip(start, lower, upper)
        found = _joint_start(problem, start, lower, upper)
        result, n_run = _multistart(problem, [start, found], lower, upper)
        return _summarise(problem, result, n_run, noise is not None, field_angles)[0]
    stage = _least_squares_from(
        problem.origin[problem.geometry],
        problem.projected_residual,
        problem.to_projected(start),
        problem.projected_jacobian,
        method="lm",
        x_scale="jac",
        ftol=1e-8,
        xtol=1e-8,
        gtol=1e-8,
        max_nfev=max_nfev,
    )
    initial = problem.from_projected(problem.to_projected(np.clip(start, lower, upper)))
    full = initial
    if np.isfinite(stage.cost):
        # clip the geometry into the bounds, then re-solve the amplitudes for it
        u = stage.x.copy()
        g = problem.expand(problem.from_projected(u)[problem.free])[problem.geometry]
        g = np.clip(g, lower[problem.geometry], upper[problem.geometry])
        candidate = problem.with_geometry(g)[0]
        if problem.projected_cost(problem.to_projected(candidate)) <= problem.projected_cost(
            problem.to_projected(initial)
        ):
            full = candidate
    # then every parameter together, bounded: the projected problem of EMI data is
    # only piecewise smooth (the non-negative amplitudes), the full one is smooth
    polished = _polish(problem, full, lower, upper, 1e-10, max_nfev)
    dipoles, _ = _summarise(problem, polished, 1, noise is not None, field_angles)
    return dipoles


def _energy(flat, fit):
    """Sum of squares of one dipole's predicted signal at the sensors ``flat``."""
    value = fit.predict(flat[0], flat[1], flat[2])
    return float(value @ value)


def _strength(kind, fit):
    """Peak-signal proxy for ordering dipoles: polarisability or moment over distance."""
    p = fit.parameters
    if kind == "emi":
        return (p["m1"] + p["m2"]) / p["depth"] ** 6
    return p["amplitude"] / p["depth"] ** 3


# --------------------------------------------------------------------------------------
# Background
# --------------------------------------------------------------------------------------


def remove_background(values, *, kind, line=None, method="median", easting=None, northing=None):
    """Remove the background level: the main field (magnetics) or the EMI baseline.

    Parameters
    ----------
    values : array_like
        Total field (nT) for ``kind="mag"`` or EMI response (mV) for ``"emi"``.
        NaN values are ignored and stay NaN.
    kind : str
        One of :data:`KINDS`.
    line : array_like, optional
        Survey-line label per value. When given, each line gets its own background
        (EMI baseline drift and magnetometer heading error differ by line).
    method : str
        One of :data:`BACKGROUND_METHODS`: ``"median"`` subtracts the median (robust
        against the anomalies, which cover a small part of a survey); ``"plane"``
        subtracts a least-squares plane in easting and northing (a regional
        gradient), refitted without the points more than three (scaled) median
        absolute deviations off the previous plane until the kept set settles.
        A strong dipole's far field still tilts the plane slightly.
    easting, northing : array_like, optional
        Coordinates (m), required for ``method="plane"``.

    Returns
    -------
    ndarray
        ``values`` minus the background.

    Examples
    --------
    >>> remove_background([50010.0, 50012.0, 50300.0, 50011.0, 50009.0], kind="mag")
    array([ -1.,   1., 289.,   0.,  -2.])
    >>> remove_background([1.0, 1.2, 5.0, 2.0, 2.1, 2.2], kind="emi", line=[1, 1, 1, 2, 2, 2])
    array([-0.2,  0. ,  3.8, -0.1,  0. ,  0.1])
    """
    _option("kind", kind, KINDS)
    _option("method", method, BACKGROUND_METHODS)
    values = np.asarray(values, dtype=np.float64)
    flat = values.ravel()
    groups = np.zeros(flat.size, dtype=int)
    if line is not None:
        line = np.asarray(line).ravel()
        if line.size != flat.size:
            raise ColumnError(
                f"line has {line.size} labels for {flat.size} values",
                column="line",
                fix="pass one line label per value",
            )
        groups = np.unique(line, return_inverse=True)[1].ravel()
    if method == "plane":
        if easting is None or northing is None:
            raise ValueRangeError(
                "method='plane' needs the coordinates of the values",
                fix="pass easting= and northing= (m), or use method='median'",
            )
        east = np.broadcast_to(np.asarray(easting, dtype=np.float64), values.shape).ravel()
        north = np.broadcast_to(np.asarray(northing, dtype=np.float64), values.shape).ravel()
    background = np.full(flat.size, np.nan)
    for group in np.unique(groups):
        member = np.flatnonzero((groups == group) & np.isfinite(flat))
        if member.size == 0:
            continue
        if method == "median":
            background[member] = np.median(flat[member])
            continue
        design = np.column_stack(
            [
                np.ones(member.size),
                east[member] - east[member].mean(),
                north[member] - north[member].mean(),
            ]
        )
        keep = np.ones(member.size, dtype=bool)
        for _ in range(10):  # converges in a handful of passes
            coef = np.linalg.lstsq(design[keep], flat[member][keep], rcond=None)[0]
            misfit = flat[member] - design @ coef
            mad = np.median(np.abs(misfit - np.median(misfit)))
            kept = np.abs(misfit) <= 3.0 * 1.4826 * mad
            if mad == 0 or np.array_equal(kept, keep) or kept.sum() < 3:
                break
            keep = kept
        background[member] = design @ coef
    return (flat - background).reshape(values.shape)
