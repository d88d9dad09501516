"""The linear parts of the dipole models: design matrices, normal equations, small solves.

Both dipole models are linear in all but the target position: the magnetic anomaly in
the moment's three components, the EMI response in the six entries of a general
symmetric polarisability tensor. At a fixed trial position the best linear part is
one small least-squares solve; :mod:`processing.dipoles._search` searches positions
with these, and the fits solve their amplitudes with :func:`solve_normal`.

An EM61-style response is ``h(r)ᵀ M h(r)`` (see :func:`processing.dipoles.emi_response`),
linear in the six independent entries of ``M``; :func:`axisymmetric` reduces the best
tensor to the report's axisymmetric form ``m1·I + (m2 − m1)·a aᵀ`` by its
eigenvectors (the standard remedy in UXO EMI inversion, e.g. Pasion & Oldenburg's
tensor fits).

Conventions (axes, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import jit, prange

from .._validation import check_noise
from ._forward import canonical_axis
from ._kernels import MU0_4PI, NT_PER_TESLA

__all__ = ["TENSOR_ENTRIES", "axisymmetric", "best_tensor", "mag_design", "tensor_design"]

#: The six independent entries of a symmetric EMI polarisability tensor (mV·m⁶), in the
#: order of :func:`tensor_design`'s columns: ``m_ee`` is east-east, ``m_en`` east-north,
#: ``m_eu`` east-up and so on (e = east, n = north, u = up).
TENSOR_ENTRIES = ("m_ee", "m_nn", "m_uu", "m_en", "m_eu", "m_nu")


#: μ0/4π in nT·m³/(A·m²): a unit moment's field scale.
_NT_PER_M3 = MU0_4PI * NT_PER_TESLA


def tensor_design(easting, northing, upward, target):
    """Design matrices of the six tensor entries at many trial positions.

    Parameters
    ----------
    easting, northing, upward : ndarray
        Sensor positions (m), shape (n,).
    target : ndarray
        Trial positions (easting, northing, depth) in metres, shape (m, 3).

    Returns
    -------
    ndarray
        Shape (m, n, 6): the response per unit tensor entry, in the order of
        :data:`TENSOR_ENTRIES` (``m_ee, m_nn, m_uu, m_en, m_eu, m_nu``).

    Examples
    --------
    A unit isotropic tensor (``m_ee = m_nn = m_uu = 1``) gives |h|², i.e. m1 = m2 = 1:

    >>> from processing.dipoles import emi_response
    >>> a = tensor_design(np.array([0.3]), np.array([0.1]), np.array([0.4]),
    ...                   np.array([[0.0, 0.0, 0.5]]))
    >>> bool(np.isclose(a[0, 0, :3].sum(), emi_response(0.3, 0.1, 0.4, target_easting=0.0,
    ...      target_northing=0.0, depth=0.5, m1=1, m2=1, axis_inclination=90.0,
    ...      axis_azimuth=0.0)))
    True
    """
    target = np.atleast_2d(np.asarray(target, float))
    rx = easting[None, :] - target[:, 0:1]
    ry = northing[None, :] - target[:, 1:2]
    rz = upward[None, :] + target[:, 2:3]
    r2 = rx * rx + ry * ry + rz * rz
    inv3 = r2**-1.5
    # h = (3 r (r·z) / r² − z) / r³
    hx = 3.0 * rx * rz / r2 * inv3
    hy = 3.0 * ry * rz / r2 * inv3
    hz = (3.0 * rz * rz / r2 - 1.0) * inv3
    return np.stack([hx * hx, hy * hy, hz * hz, 2 * hx * hy, 2 * hx * hz, 2 * hy * hz], axis=-1)


def mag_design(easting, northing, upward, target, direction):
    """Design matrices of the moment's (east, north, up) components at trial positions.

    The total-field anomaly (nT) per unit moment (A·m²) of :func:`processing.dipoles.mag_anomaly`:
    ``μ0/4π · (3 (F·r̂) r̂ − F) / r³`` with ``F`` the main-field unit vector.

    Parameters
    ----------
    easting, northing, upward : ndarray
        Sensor positions (m), shape (n,).
    target : ndarray
        Trial positions (easting, northing, depth) in metres, shape (m, 3).
    direction : ndarray
        Main-field unit vector (east, north, up).

    Returns
    -------
    ndarray
        Shape (m, n, 3).

    Examples
    --------
    >>> from processing.dipoles import mag_anomaly
    >>> from processing.dipoles._forward import field_direction
    >>> a = mag_design(np.array([0.3]), np.array([0.1]), np.array([0.3]),
    ...                np.array([[0.0, 0.0, 0.5]]), field_direction(65.0, 2.0))
    >>> bool(np.isclose(a[0, 0] @ [0.2, -0.1, 0.4], mag_anomaly(0.3, 0.1, 0.3,
    ...      target_easting=0.0, target_northing=0.0, depth=0.5, moment=(0.2, -0.1, 0.4),
    ...      field_inclination=65.0, field_declination=2.0)))
    True
    """
    target = np.atleast_2d(np.asarray(target, float))
    r = np.stack(
        [
            easting[None, :] - target[:, 0:1],
            northing[None, :] - target[:, 1:2],
            upward[None, :] + target[:, 2:3],
        ],
        axis=-1,
    )
    distance = np.sqrt(np.einsum("mnk,mnk->mn", r, r))
    unit = r / distance[..., None]
    along = np.einsum("mnk,k->mn", unit, direction)
    scale = _NT_PER_M3 / distance**3
    return scale[..., None] * (3.0 * along[..., None] * unit - direction[None, None, :])


def _normal_kernel(
    easting, northing, upward, data, weights, target, direction, held, gram, rhs, cross
):
    """Normal equations of the linear part at every trial position, without the design.

    ``direction`` of length 3 selects the magnetic columns; of length 0, the EMI
    tensor's six. Writes ``gram`` (m, k, k) and ``rhs`` (m, k), and ``cross``
    (m, k, q): the weighted products with ``held`` (n, q), the design columns of
    dipoles solved jointly with the trial one.
    """
    k = rhs.shape[1]
    q = held.shape[1]
    for t in prange(target.shape[0]):
        row = np.empty(k)
        for i in range(easting.size):
            rx = easting[i] - target[t, 0]
            ry = northing[i] - target[t, 1]
            rz = upward[i] + target[t, 2]
            r2 = rx * rx + ry * ry + rz * rz
            inv3 = 1.0 / (r2 * math.sqrt(r2))
            if k == 6:
                hx = 3.0 * rx * rz / r2 * inv3
                hy = 3.0 * ry * rz / r2 * inv3
                hz = (3.0 * rz * rz / r2 - 1.0) * inv3
                row[0], row[1], row[2] = hx * hx, hy * hy, hz * hz
                row[3], row[4], row[5] = 2 * hx * hy, 2 * hx * hz, 2 * hy * hz
            else:
                r = math.sqrt(r2)
                along = (rx * direction[0] + ry * direction[1] + rz * direction[2]) / r
                scale = _NT_PER_M3 * inv3
                row[0] = scale * (3.0 * along * rx / r - direction[0])
                row[1] = scale * (3.0 * along * ry / r - direction[1])
                row[2] = scale * (3.0 * along * rz / r - direction[2])
            w = weights[i] * weights[i]
            for a in range(k):
                rhs[t, a] += w * row[a] * data[i]
                for b in range(q):
                    cross[t, a, b] += w * row[a] * held[i, b]
                for b in range(a, k):
                    gram[t, a, b] += w * row[a] * row[b]
        for a in range(k):
            for b in range(a):
                gram[t, a, b] = gram[t, b, a]


_normal_jit = jit(nopython=True, parallel=True, error_model="numpy", cache=True)(_normal_kernel)


def _scaled_solve(gram, rhs):
    """Batched least-squares coefficients from normal equations, columns scaled first.

    ``gram`` (m, k, k), ``rhs`` (m, k). Returns (coefficients (m, k), explained (m,)),
    with ``explained`` the drop in the residual sum of squares.
    """
    k = rhs.shape[-1]
    norms = np.sqrt(np.einsum("mkk->mk", gram))
    norms[norms == 0] = 1.0
    scaled = gram / (norms[:, :, None] * norms[:, None, :]) + 1e-10 * np.eye(k)[None]
    coef = np.linalg.solve(scaled, (rhs / norms)[..., None])[..., 0]
    return coef / norms, np.einsum("mk,mk->m", coef, rhs / norms)


def linear_fit(easting, northing, upward, data, weights, target, direction, held=None):
    """Best linear part and its residual sum of squares at every trial position.

    ``direction`` None: the EMI tensor's six entries; else the magnetic moment's
    three. ``held`` (n, q), optional: design columns of other dipoles, solved
    jointly at every trial position. Returns (coefficients (m, k + q), rss (m,)).
    """
    k = 6 if direction is None else 3
    w = np.ones(data.size) if weights is None else np.asarray(weights, float)
    held = np.zeros((data.size, 0)) if held is None else np.ascontiguousarray(held, float)
    q = held.shape[1]
    m = len(target)
    gram = np.zeros((m, k + q, k + q))
    rhs = np.zeros((m, k + q))
    cross = np.zeros((m, k, q))
    inner = np.zeros((m, k, k))
    _normal_jit(
        easting,
        northing,
        upward,
        data,
        w,
        np.ascontiguousarray(target, float),
        np.zeros(0) if direction is None else np.asarray(direction, float),
        held,
        inner,
        rhs[:, :k],
        cross,
    )
    gram[:, :k, :k] = inner
    if q:
        weighted = held * (w * w)[:, None]
        gram[:, :k, k:] = cross
        gram[:, k:, :k] = cross.transpose(0, 2, 1)
        gram[:, k:, k:] = held.T @ weighted
        rhs[:, k:] = weighted.T @ data
    coef, drop = _scaled_solve(gram, rhs)
    wd = w * data
    return coef, np.maximum(float(wd @ wd) - drop, 0.0)


def noise_weights(noise, size):
    """Weights 1 / noise (one per datum) of an optional noise, or None.

    Parameters
    ----------
    noise : float or array_like or None
        Standard deviation of each datum (the data's unit), or one for all.
    size : int
        Number of data.

    Returns
    -------
    ndarray or None
    """
    if noise is None:
        return None
    return 1.0 / check_noise(noise, size)


def best_tensor(easting, northing, upward, data, target, noise=None):
    """Best tensor (3 × 3, mV·m⁶) and residual sum of squares at one trial position.

    Parameters
    ----------
    easting, northing, upward, data : array_like
        Sensor positions (m) and EMI readings (mV), shape (n,).
    target : (float, float, float)
        Trial position (easting, northing, depth) in metres.
    noise : float or array_like, optional
        Standard deviation of each datum (mV); residuals are divided by it.

    Returns
    -------
    (ndarray, float)
        The tensor, rows and columns (east, north, up), and the residual sum of
        squares (divided by the noise when given).

    Examples
    --------
    >>> from processing.dipoles import emi_response
    >>> e, n = np.meshgrid(np.linspace(-1, 1, 21), np.linspace(-1, 1, 41))
    >>> e, n = e.ravel(), n.ravel(); up = np.full(e.size, 0.4)
    >>> d = emi_response(e, n, up, target_easting=0.1, target_northing=0.0, depth=0.6,
    ...                  m1=5.0, m2=30.0, axis_inclination=0.0, axis_azimuth=90.0)
    >>> m, rss = best_tensor(e, n, up, d, (0.1, 0.0, 0.6))
    >>> np.round(np.diag(m), 6).tolist(), bool(rss < 1e-9 * (d @ d))
    ([30.0, 5.0, 5.0], True)
    """
    coef, rss = linear_fit(
        np.asarray(easting, float),
        np.asarray(northing, float),
        np.asarray(upward, float),
        np.asarray(data, float),
        noise_weights(noise, np.size(data)),
        np.atleast_2d(np.asarray(target, float)),
        None,
    )
    return tensor_matrix(coef[0]), float(rss[0])


def tensor_matrix(c):
    xx, yy, zz, xy, xz, yz = c
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def axisymmetric(tensor):
    """The report's axisymmetric (m1, m2, axis) nearest a tensor: axial and plate-like.

    The axis is the eigenvector whose eigenvalue stands apart: the largest for a
    rod-like (axial, m2 > m1) reading, the smallest for a plate-like one; ``m1`` is
    the mean of the other two. Negative eigenvalues (noise) are clipped at zero.

    Returns
    -------
    list of (m1, m2, axis_inclination, axis_azimuth)
        The axial reading first, then the plate-like one; angles in degrees, the
        axis in the canonical form of :func:`processing.dipoles.fit_emi` (azimuth
        clockwise from grid north in [0, 180), inclination below the horizontal).

    Examples
    --------
    >>> readings = axisymmetric(np.diag([4.0, 4.0, 20.0]))
    >>> [round(float(x), 6) for x in readings[0]]
    [4.0, 20.0, -90.0, 0.0]
    """
    values, vectors = np.linalg.eigh(0.5 * (tensor + tensor.T))
    values = np.clip(values, 0.0, None)
    out = []
    for axis_index, others in ((2, (0, 1)), (0, (1, 2))):
        a = vectors[:, axis_index]
        if a[2] < 0:
            a = -a
        inclination, azimuth, _ = canonical_axis(
            math.degrees(math.asin(float(np.clip(-a[2], -1.0, 1.0)))),
            math.degrees(math.atan2(float(a[0]), float(a[1]))),
        )
        out.append(
            (
                float(np.mean(values[list(others)])),
                float(values[axis_index]),
                inclination,
                azimuth,
            )
        )
    return out


def linear_design(kind, easting, northing, upward, target, direction):
    """Design matrices (m, n, p) of the linear part at trial positions (m, 3): EMI or magnetic."""
    if kind == "emi":
        return tensor_design(easting, northing, upward, target)
    return mag_design(easting, northing, upward, target, direction)


def _cholesky_solve_kernel(gram, rhs):
    """Solve ``gram x = rhs`` (symmetric positive definite, small) in place of ``rhs``.

    Returns False when ``gram`` is not numerically positive definite. A compiled
    2×2 or 3×3 solve costs a microsecond against ~10 µs for a LAPACK call from
    Python, and the fits make thousands of them.
    """
    k = gram.shape[0]
    factor = np.zeros((k, k))
    for j in range(k):
        s = gram[j, j]
        for p in range(j):
            s -= factor[j, p] * factor[j, p]
        if not s > 1e-13 * gram[j, j]:
            return False
        factor[j, j] = math.sqrt(s)
        for i in range(j + 1, k):
            s = gram[i, j]
            for p in range(j):
                s -= factor[i, p] * factor[j, p]
            factor[i, j] = s / factor[j, j]
    for c in range(rhs.shape[1]):
        for i in range(k):  # forward: L y = b
            s = rhs[i, c]
            for p in range(i):
                s -= factor[i, p] * rhs[p, c]
            rhs[i, c] = s / factor[i, i]
        for i in range(k - 1, -1, -1):  # backward: Lᵀ x = y
            s = rhs[i, c]
            for p in range(i + 1, k):
                s -= factor[p, i] * rhs[p, c]
            rhs[i, c] = s / factor[i, i]
    return True


cholesky_solve = jit(nopython=True, error_model="numpy", cache=True)(_cholesky_solve_kernel)


def solve_normal(design, rhs):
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
    if cholesky_solve(gram, solution):
        return solution[:, 0] if vector else solution
    return np.linalg.lstsq(gram, rhs, rcond=None)[0]
