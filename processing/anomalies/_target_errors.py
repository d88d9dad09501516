"""How far a fitted target may lie from where the fit puts it, position error included.

A dipole fit's own covariance counts the instrument noise and, through
:func:`processing.anomalies.data_errors`, a position error taken as independent from
reading to reading. The error a correction leaves is not like that: a tilt the terrain
model misjudges, or a lag, moves every reading of a place (or of a pass) the same way, and
a shift common to a fit window's readings moves the whole anomaly, and the fitted target
with it, by that shift. Independent data errors average it away; it does not average.

:class:`PositionErrorModel` is the error the survey's own correction states it left
(:func:`processing.correct`'s ``position_error_m``, the lag's interval, the mast height's),
as a random field: the lever-arm error varies smoothly over the ground (correlated over the
cart's wheel baseline, shared by passes over the same ground), the lag error is one number
for the survey that moves each reading along its own travel. :func:`target_covariance`
propagates it, linearised, through the fit: with ``A = (JᵀWJ)⁻¹JᵀW`` the fit's
least-squares operator (``W`` the weights it used) and ``G`` the model's gradient with
respect to the sensor's position, a position error ``ε`` shifts the parameters by
``−A·G·ε``, so their covariance is ``A (N + G Σ_ε Gᵀ) Aᵀ``: the noise ``N`` and the full,
correlated position error ``Σ_ε``. ``A`` and ``G`` are the joint ones of the fit and the
fits its window's data also see (backfitting converges to their joint fit): a close
neighbour's parameters trade with its own, and holding them fixed understates its error.
:func:`radius_95` is the radius of the circle holding 95 % of the bivariate normal of a
horizontal covariance. Lengths in metres
(``docs/conventions.md``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import scipy.linalg
from scipy.special import ndtr

from .._validation import check_number
from ._backfit import model_near, window
from ._selection import fit_position

__all__ = [
    "DEFAULT_CORRELATION",
    "PositionErrorModel",
    "TargetError",
    "radius_95",
    "target_covariance",
]

#: The lever-arm error's correlation length (m) when the wheel distances are not known:
#: the slope under a cart is an average over its wheel track, 1 m on an EM61-MK2 trailer.
DEFAULT_CORRELATION = 1.0
# Gauss-Legendre nodes of the 95 % radius's integral (smooth integrand: 96 are plenty)
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(96)
_Z95 = 1.959963984540054  # the two-sided 95 % point of the normal


@dataclass(frozen=True)
class PositionErrorModel:
    """The horizontal position error a correction leaves, as a random field.

    Attributes
    ----------
    tilt_sd_m : float
        Standard deviation (m, per axis) of the error that varies over the ground: the
        lever-arm error of the tilt (``position_error_m``), the mast height's
        uncertainty times the tilt added in quadrature.
    correlation_m : float
        Its correlation length (m): ``exp(-d² / (2 L²))`` between readings ``d`` apart,
        whichever pass took them (the error belongs to the ground under the cart).
    lag_sd : float
        Root mean square error of the lag applied (s, or m along track for a distance lag):
        every reading moves by its velocity times it.
    lag_unit : {"s", "m"}
        Unit of ``lag_sd``.
    source : str
        Where ``tilt_sd_m`` came from: ``"correction"`` (its ``position_error_m``) or
        ``"fit settings"`` (the correction estimated none; the fits' default error).

    Examples
    --------
    >>> m = PositionErrorModel.from_correction(
    ...     {"position_error_m": 0.02, "track_width_m": 1.0, "wheelbase_m": 0.5,
    ...      "latency_s": None, "latency_interval_s": [-0.03, 0.03], "latency_source": "none"})
    >>> m.tilt_sd_m, m.correlation_m, round(m.lag_sd, 4), m.source
    (0.02, 1.0, 0.0153, 'correction')
    """

    tilt_sd_m: float
    correlation_m: float = DEFAULT_CORRELATION
    lag_sd: float = 0.0
    lag_unit: str = "s"
    source: str = "correction"

    def __post_init__(self):
        check_number("tilt_sd_m", self.tilt_sd_m, low=0, unit=" m", fix="give 0 or more")
        check_number("correlation_m", self.correlation_m, low=0, low_open=True, unit=" m")
        check_number("lag_sd", self.lag_sd, low=0, fix="give 0 or more")

    @classmethod
    def from_correction(cls, parameters, fallback=0.0):
        """The model a correction's ``parameters`` state.

        Parameters
        ----------
        parameters : dict
            :attr:`processing.positioning.Correction.parameters` (after the lag was
            estimated or given): ``position_error_m``, ``antenna_height_interval_m``,
            ``tilt_roll_rms_deg``/``tilt_pitch_rms_deg``, ``wheelbase_m``/``track_width_m``,
            ``latency_s``/``latency_interval_s``/``latency_source`` (or their
            ``latency_distance_*`` forms).
        fallback : float
            Error (m per axis) when the correction states none (e.g. no tilt estimate).

        Returns
        -------
        PositionErrorModel
        """
        p = parameters
        tilt, source = p.get("position_error_m"), "correction"
        if tilt is None or not np.isfinite(tilt):
            tilt, source = float(fallback), "fit settings"
        tilt = float(tilt)
        interval = p.get("antenna_height_interval_m")
        if interval is not None and p.get("antenna_height_source") == "estimated":
            # a mast height off by δh leaves δh·sin(tilt) of the lever arm uncorrected
            height_sd = (float(interval[1]) - float(interval[0])) / (2 * _Z95)
            angles = [p.get(f"tilt_{a}_rms_deg") or 0.0 for a in ("roll", "pitch")]
            tilt = float(
                np.hypot(tilt, height_sd * np.sqrt(np.mean(np.sin(np.radians(angles)) ** 2)))
            )
        widths = [p.get(k) for k in ("wheelbase_m", "track_width_m") if p.get(k)]
        correlation = float(max(widths)) if widths else DEFAULT_CORRELATION
        lag_sd, unit = _lag_error(p)
        return cls(tilt, correlation, lag_sd, unit, source)

    def parameters(self):
        """The model as the run's parameters record it (``diglist_error_model``)."""
        return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in asdict(self).items()}

    def data_covariance(self, easting, northing, velocity, gradient):
        """Covariance of the data the position error causes, ``G Σ_ε Gᵀ`` (data units²).

        Parameters
        ----------
        easting, northing : ndarray
            The readings' positions (m), n of them.
        velocity : ndarray
            (n, 2) d(position)/d(lag unit) (m/s, or a unit tangent for a distance lag);
            NaN: no lag term there.
        gradient : ndarray
            (n, 2) the model's gradient with respect to the sensor's (east, north) position.
        """
        d2 = (easting[:, None] - easting[None, :]) ** 2 + (
            northing[:, None] - northing[None, :]
        ) ** 2
        kernel = self.tilt_sd_m**2 * np.exp(-0.5 * d2 / self.correlation_m**2)
        ge, gn = gradient[:, 0], gradient[:, 1]
        cov = kernel * (np.outer(ge, ge) + np.outer(gn, gn))
        if self.lag_sd > 0:
            lag = np.nan_to_num(np.sum(gradient * velocity, axis=1))
            cov += self.lag_sd**2 * np.outer(lag, lag)
        return cov


def _lag_error(p):
    """Root mean square error of the lag applied, and its unit ("s" or "m")."""
    for unit, key, applied in (
        ("s", "latency", "latency_s"),
        ("m", "latency_distance", "latency_distance_m"),
    ):
        interval = p.get(f"{key}_interval_s" if unit == "s" else f"{key}_interval_m")
        if interval is None:
            continue
        if p.get("latency_source") == "given":
            return 0.0, unit
        low, high = (float(v) for v in interval)
        offset = 0.5 * (low + high) - float(p.get(applied) or 0.0)
        return float(np.hypot(offset, (high - low) / (2 * _Z95))), unit
    return 0.0, "s"


@dataclass(frozen=True)
class TargetError:
    """One fit's horizontal and depth covariance, with and without the position error.

    Attributes
    ----------
    covariance : ndarray
        (3, 3) covariance of (easting, northing, depth) (m²): noise and position error.
    noise_covariance : ndarray
        (3, 3) the noise's part alone (the channel-specific part).
    fit_covariance : ndarray
        (3, 3) the fit's own covariance (:attr:`processing.dipoles.DipoleFit.covariance`).
    snr : float
        Peak of the fitted model in its window over the instrument noise.
    peak : float
        Peak of the fitted model's magnitude in its window (data units).
    n_points : int
        Readings in the window.
    """

    covariance: np.ndarray
    noise_covariance: np.ndarray
    fit_covariance: np.ndarray
    snr: float
    peak: float
    n_points: int


def target_covariance(channel, fit, model, velocity, *, weighted, reach=4.0, coupled=3.0):
    """Linearised covariance of a fit's (easting, northing, depth), position error included.

    Parameters
    ----------
    channel : processing.positioning.FittedChannel
        The channel's readings, errors and fits (``fit`` among them).
    fit : processing.dipoles.DipoleFit
        The fit.
    model : PositionErrorModel
    velocity : ndarray
        (rows, 2) each reading's d(position)/d(lag unit)
        (:meth:`PositionErrorModel.data_covariance`).
    weighted : bool
        Whether the fit weighted each datum by ``channel.sd`` (else it weighted them alike).
    reach : float
        Other fits within this distance (m) are removed from the window's residual.
    coupled : float
        Other fits predicting at least this many noise sd in the fit's window are its
        partners: their parameters enter the linearisation with its own (the joint fit's
        marginal covariance), over the union of their windows. ``inf``: the fit alone.

    Returns
    -------
    TargetError
    """
    east, north = channel.easting, channel.northing
    ok = (
        np.isfinite(east) & np.isfinite(north) & np.isfinite(channel.data) & np.isfinite(channel.sd)
    )
    index = window(east, north, ok, [fit_position(fit)], channel.radius)
    fit_cov = _fit_block(fit)
    noise = float(np.nanmin(channel.sd)) if np.isfinite(channel.sd).any() else np.nan
    if index.size < 8 or not np.isfinite(noise):
        nan = np.full((3, 3), np.nan)
        return TargetError(nan, nan, fit_cov, np.nan, np.nan, int(index.size))
    values, _ = fit.jacobian(east[index], north[index], channel.height)
    peak = float(np.max(np.abs(values)))
    # the fits the data of this one's window also see were fitted with it (jointly, or
    # by backfitting, which converges to the joint fit): their parameters trade with its
    # own, so its covariance is the joint fit's marginal, over all their windows
    members = [fit] + _coupled(channel, fit, index, coupled * noise)
    index = window(east, north, ok, [fit_position(f) for f in members], channel.radius)
    e, n = east[index], north[index]
    jacobians = [np.asarray(f.jacobian(e, n, channel.height)[1], float) for f in members]
    jac = np.hstack([j.reshape(index.size, -1) for j in jacobians])
    w = 1.0 / channel.sd[index] ** 2 if weighted else np.ones(index.size)
    operator = np.linalg.pinv(jac.T @ (jac * w[:, None]), rcond=1e-10) @ (jac * w[:, None]).T
    # the model depends on sensor - target: its gradient in the sensor's position is -J
    gradient = -sum(j.reshape(index.size, -1)[:, :2] for j in jacobians)
    position = model.data_covariance(e, n, np.nan_to_num(velocity[index]), gradient)
    residual = channel.data[index] - model_near(
        channel.fits, east, north, channel.height, index, reach
    )
    noise_cov = _noise_covariance(operator, residual, index, noise)
    cov = noise_cov + operator @ position @ operator.T
    return TargetError(cov[:3, :3], noise_cov[:3, :3], fit_cov, peak / noise, peak, int(index.size))


def _coupled(channel, fit, index, level):
    """The channel's other fits whose model exceeds ``level`` somewhere in the window."""
    e, n = channel.easting[index], channel.northing[index]
    out = []
    for other in channel.fits:
        if other is fit:
            continue
        near = np.hypot(*(np.subtract(fit_position(other), fit_position(fit))))
        if (
            near <= 2 * channel.radius
            and np.max(np.abs(other.predict(e, n, float(channel.height)))) >= level
        ):
            out.append(other)
    return out


def _noise_covariance(operator, residual, index, noise):
    """The parameters' covariance from the data's own errors: white noise, or what the misfit says.

    White instrument noise gives ``noise² A Aᵀ``. A misfit the model leaves (a neighbour's
    tail, ground that is not flat, an axis the dipole gets wrong) is correlated along each
    pass and does not average like noise; the cluster-robust sandwich ``A Ω Aᵀ`` with ``Ω``
    the outer products of each pass's residuals (consecutive rows of the window), scaled by
    ``g / (g − 1)`` for ``g`` passes, counts it. The larger of the two is taken in every
    direction (:func:`_at_least_both`): never less than the noise. The sandwich alone has
    rank at most ``g``, so over two or three passes it states no error at all along some
    direction; a merge weighting by its inverse then gave one fit all the weight there.
    """
    white = noise**2 * operator @ operator.T
    passes = np.split(np.arange(index.size), np.flatnonzero(np.diff(index) > 1) + 1)
    if len(passes) < 2:
        return white
    weighted = np.stack([operator[:, rows] @ residual[rows] for rows in passes])
    robust = weighted.T @ weighted * len(passes) / (len(passes) - 1)
    return _at_least_both(white, robust)


def _at_least_both(first, second):
    """The least covariance no smaller than either in any direction (m², parameters' units).

    With ``V`` the generalised eigenvectors of ``second v = λ first v`` (``Vᵀ first V = I``,
    ``Vᵀ second V = Λ``), ``V⁻ᵀ max(Λ, I) V⁻¹`` takes the larger variance along each of
    the directions both are diagonal in: ``uᵀ M u ≥ max(uᵀ first u, uᵀ second u)`` for
    every ``u``. ``first`` must be positive definite; when it is not, their sum stands in.

    Examples
    --------
    >>> _at_least_both(np.diag([4.0, 1.0]), np.diag([1.0, 9.0]))
    array([[4., 0.],
           [0., 9.]])
    """
    try:
        values, vectors = scipy.linalg.eigh(second, first)
        inverse = np.linalg.inv(vectors)
    except (np.linalg.LinAlgError, ValueError):
        return first + second
    out = inverse.T @ (np.maximum(values, 1.0)[:, None] * inverse)
    return 0.5 * (out + out.T)


def _fit_block(fit):
    """The fit's own (easting, northing, depth) covariance (m²), NaN where not free."""
    names = list(fit.parameter_names)
    block = np.full((3, 3), np.nan)
    keys = ("target_easting", "target_northing", "depth")
    if all(k in names for k in keys):
        at = [names.index(k) for k in keys]
        block = np.asarray(fit.covariance, float)[np.ix_(at, at)]
    return block


def radius_95(covariance, level=0.95):
    """Radius (m) of the circle about the mean holding ``level`` of a 2-D normal.

    With eigenvalues ``a² ≥ b²`` of the covariance, ``P(|X| ≤ r)`` is
    ``∫ φ(z) [2Φ(√(r² − a²z²)/b) − 1] dz`` over ``|z| ≤ r/a``, evaluated by Gauss-Legendre
    (``z = (r/a) sin u``) and solved for ``r`` by bisection between the 1-D radius
    (``b = 0``: ``1.96 a``) and the circular one (``b = a``: ``√(−2 ln 0.05) a``).

    Parameters
    ----------
    covariance : array_like
        (2, 2) or (k, 2, 2) horizontal covariances (m²).
    level : float
        Probability the circle holds.

    Returns
    -------
    float or ndarray
        NaN where the covariance is not finite.

    Examples
    --------
    >>> round(float(radius_95(np.eye(2) * 0.01)), 4)  # circular: sqrt(-2 ln 0.05) * 0.1
    0.2448
    >>> round(float(radius_95(np.diag([0.01, 0.0]))), 4)  # a line: 1.96 * 0.1
    0.196
    """
    from scipy.stats import chi2, norm

    cov = np.asarray(covariance, float)
    single = cov.ndim == 2
    cov = cov.reshape(-1, 2, 2)
    out = np.full(len(cov), np.nan)
    good = np.all(np.isfinite(cov), axis=(1, 2))
    if good.any():
        lam = np.clip(np.linalg.eigvalsh(0.5 * (cov[good] + cov[good].transpose(0, 2, 1))), 0, None)
        a, b = np.sqrt(lam[:, 1]), np.sqrt(lam[:, 0])
        low = norm.ppf(0.5 + level / 2) * a
        high = np.sqrt(chi2.ppf(level, 2)) * a
        u = 0.5 * np.pi * _NODES
        for _ in range(60):
            r = 0.5 * (low + high)
            inside = _inside(r, a, b, u)
            below = inside < level
            low = np.where(below, r, low)
            high = np.where(below, high, r)
        out[good] = np.where(a > 0, 0.5 * (low + high), 0.0)
    return float(out[0]) if single else out


def _inside(r, a, b, u):
    """P(|X| ≤ r) for X ~ N(0, diag(a², b²)), per target (u: the nodes on (−π/2, π/2))."""
    safe_a = np.where(a > 0, a, 1.0)[:, None]
    z = (r[:, None] / safe_a) * np.sin(u)[None, :]
    half = r[:, None] * np.cos(u)[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(b[:, None] > 0, half / np.where(b > 0, b, 1.0)[:, None], np.inf)
    inner = 2.0 * ndtr(ratio) - 1.0
    density = np.exp(-0.5 * z**2) / np.sqrt(2 * np.pi)
    jac = (r[:, None] / safe_a) * np.cos(u)[None, :] * 0.5 * np.pi
    return np.sum(_WEIGHTS[None, :] * density * inner * jac, axis=1)
