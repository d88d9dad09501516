"""Results of the dipole fits (:class:`DipoleFit`, :class:`MultiDipoleFit`) and their covariance.

Conventions (axes, angles, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._forward import (
    PARAMETER_NAMES,
    canonical_axis,
    emi_jacobian,
    emi_response,
    mag_anomaly,
    mag_jacobian,
    public_angles,
)

__all__ = ["DipoleFit", "MultiDipoleFit"]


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
        (A·m², ≥ 0) and direction of the moment, ``axis_inclination`` (−90° to 90°,
        below the horizontal, positive down) and ``axis_azimuth`` (0° to 360°,
        clockwise from grid north). The EMI axis is in the canonical form described
        in :func:`processing.dipoles.fit_emi` (``axis_azimuth`` in [0°, 180°)).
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
        >>> from processing.dipoles import emi_response, fit_emi
        >>> e, n = np.meshgrid(np.arange(-1, 1.01, 0.1), np.arange(-1, 1.01, 0.1))
        >>> data = emi_response(e, n, 0.4, target_easting=0.1, target_northing=0.0,
        ...     depth=0.5, m1=10.0, m2=30.0, axis_inclination=0.0, axis_azimuth=45.0)
        >>> fit = fit_emi(e, n, 0.4, data, n_starts=2)
        >>> bool(np.allclose(fit.predict(e, n, 0.4), data, atol=1e-6))
        True
        """
        forward = emi_response if self.kind == "emi" else mag_anomaly
        return forward(easting, northing, upward, **self._model_arguments())

    def jacobian(self, easting, northing, upward):
        """Model values and their Jacobian with respect to the fitted dipole's parameters.

        Parameters
        ----------
        easting, northing, upward : array_like
            Sensor coordinates (m).

        Returns
        -------
        values : ndarray
            As :meth:`predict`.
        jacobian : ndarray
            ``values.shape + (k,)``, columns in the order of :data:`EMI_PARAMETERS` or
            :data:`MAG_PARAMETERS` (:func:`processing.dipoles.emi_jacobian`,
            :func:`processing.dipoles.mag_jacobian`; angles per degree).

        Examples
        --------
        >>> from processing.dipoles import emi_response, fit_emi
        >>> e, n = np.meshgrid(np.arange(-1, 1.01, 0.1), np.arange(-1, 1.01, 0.1))
        >>> data = emi_response(e, n, 0.4, target_easting=0.1, target_northing=0.0,
        ...     depth=0.5, m1=10.0, m2=30.0, axis_inclination=0.0, axis_azimuth=45.0)
        >>> fit = fit_emi(e, n, 0.4, data, n_starts=2)
        >>> values, jac = fit.jacobian(e.ravel(), n.ravel(), 0.4)
        >>> jac.shape
        (441, 7)
        """
        derivative = emi_jacobian if self.kind == "emi" else mag_jacobian
        return derivative(easting, northing, upward, **self._model_arguments())

    def _model_arguments(self):
        """The forward model's keyword arguments for this fit."""
        p = self.parameters
        common = dict(
            target_easting=p["target_easting"],
            target_northing=p["target_northing"],
            depth=p["depth"],
        )
        if self.kind == "emi":
            names = ("m1", "m2", "axis_inclination", "axis_azimuth")
            return {**common, **{k: p[k] for k in names}}
        return dict(
            common,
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


def summarise(problem, result, n_starts, noise_known, field_angles):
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
    # d(public parameter)/d(kernel parameter): 1 but for the EMI angles, which go from
    # the kernels' (θ, φ) in radians to the canonical (axis_inclination, axis_azimuth)
    # in degrees, the one conversion out (dI/dθ = ±180/π, dA/dφ = -180/π).
    scale = np.ones(full.size)
    for k in range(problem.n_dipoles):
        if kind == "emi":
            i_t, i_p = k * size + 5, k * size + 6
            theta, phi, sign = _canonical_emi_angles(full[i_t], full[i_p])
            full[i_t], full[i_p], end = canonical_axis(*public_angles(theta, phi))
            scale[i_t] = sign * end * 180.0 / math.pi
            scale[i_p] = -180.0 / math.pi
    public_cov = full_cov * np.outer(scale, scale)
    # inf · 0 on fixed rows gives NaN; a fixed parameter has zero variance.
    public_cov[np.isnan(public_cov)] = 0.0
    fits = []
    for k in range(problem.n_dipoles):
        block = slice(k * size, (k + 1) * size)
        params = full[block]
        cov = public_cov[block, block]
        free_local = [i - k * size for i in problem.free if k * size <= i < (k + 1) * size]
        names = PARAMETER_NAMES[kind]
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
    """Add amplitude, axis_inclination and axis_azimuth of a moment, with propagated 1-σ."""
    m = np.array([parameters["moment_e"], parameters["moment_n"], parameters["moment_u"]])
    amplitude = float(np.linalg.norm(m))
    rho = math.hypot(m[0], m[1])
    parameters["amplitude"] = amplitude
    parameters["axis_inclination"] = (
        math.degrees(math.asin(max(-1.0, min(1.0, -m[2] / amplitude)))) if amplitude else 0.0
    )
    parameters["axis_azimuth"] = math.degrees(math.atan2(m[0], m[1])) % 360.0
    if amplitude == 0 or rho == 0 or not np.all(np.isfinite(cov)):
        uncertainties.update(amplitude=np.inf, axis_inclination=np.inf, axis_azimuth=np.inf)
        return
    a2 = amplitude * amplitude
    # Derivatives of (|m|, axis_inclination, axis_azimuth) with respect to (m_e, m_n,
    # m_u); angles in degrees.
    d = np.array(
        [
            m / amplitude,
            np.array([m[2] * m[0] / (a2 * rho), m[2] * m[1] / (a2 * rho), -rho / a2])
            * 180.0
            / math.pi,
            np.array([m[1] / rho**2, -m[0] / rho**2, 0.0]) * 180.0 / math.pi,
        ]
    )
    sigma = np.sqrt(np.clip(np.diag(d @ cov @ d.T), 0.0, None))
    uncertainties.update(
        amplitude=float(sigma[0]),
        axis_inclination=float(sigma[1]),
        axis_azimuth=float(sigma[2]),
    )
