"""The least-squares problem of a sum of dipoles and the solvers that run it.

Variable projection solves the amplitudes exactly for each geometry
(:class:`DipoleProblem`); :func:`multistart` runs Levenberg-Marquardt from several
starts and polishes the best with bounds.

Conventions (axes, angles, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares, nnls

from ._forward import PARAMETER_NAMES
from ._kernels import emi_jacobian_jit, mag_jacobian_jit
from ._linear import solve_normal

_LOG_DEPTH = (math.log(1e-3), math.log(1e3))


AMPLITUDE_COLUMNS = {"emi": (3, 4), "mag": (3, 4, 5)}


class DipoleProblem:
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
        self.size = len(PARAMETER_NAMES[kind])
        total = self.size * n_dipoles
        self.full = np.zeros(total)
        for index, value in fixed.items():
            self.full[index] = value
        self.free = np.array([i for i in range(total) if i not in fixed], dtype=int)
        amplitudes = [k * self.size + j for k in range(n_dipoles) for j in AMPLITUDE_COLUMNS[kind]]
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
                emi_jacobian_jit(*self.flat, params, value, jac, k * self.size)
            else:
                mag_jacobian_jit(*self.flat, params, self.direction, value, jac, k * self.size)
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
        scaled = solve_normal(design, design.T @ self.wdata)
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
                block -= active @ solve_normal(active, active.T @ block)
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


def least_squares_from(origin, fun, x0, jac, bounds=None, **options):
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


def multistart(problem, starts, lower, upper):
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
        result = least_squares_from(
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
    polished = polish(
        problem, full[problem.free], lower[problem.free], upper[problem.free], 1e-12, 200
    )
    return polished, count


def polish(problem, x, lower, upper, tolerance, max_nfev):
    """Bounded trust-region least squares over the free parameters, from ``x``."""
    # strictly inside: trf starts from an interior point
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    x0 = np.clip(x, lower + 1e-9 * span, upper - 1e-9 * span)
    return least_squares_from(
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
