"""GPS errors of the simulated surveys (report section 2.3): jointly Gaussian, correlated."""

from __future__ import annotations

import numpy as np
from scipy import linalg

from .._validation import check_count, check_number
from ..errors import SurveyError

__all__ = ["gps_errors"]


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
    n = check_count("n", n, 0)
    sigma2 = check_number("sigma2", sigma2, low=0, fix="pass a variance >= 0 in m², e.g. 1e-4")
    rho = check_number("rho", rho, fix="pass a correlation strictly between -1 and 1")
    if not -1 < rho < 1:
        raise SurveyError(
            f"rho must lie strictly between -1 and 1, got {rho!r}",
            fix="pass e.g. rho=0.9 (a correlation of ±1 has no Cholesky factor)",
        )
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    upper = linalg.cholesky(np.array([[1.0, rho], [rho, 1.0]]), lower=False)
    return np.sqrt(sigma2) * (rng.standard_normal((n, 2)) @ upper)
