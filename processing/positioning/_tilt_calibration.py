"""How far to trust the terrain tilt's stated uncertainty: :func:`tilt_error_scale`.

The terrain model's posterior (:mod:`processing.positioning._terrain_model`) knows the
height noise and the wander, not the terrain detail its spline cannot follow: on rough
ground its stated tilt uncertainty reads low. The survey itself carries a second
estimate of the pitch, the elevation profile's (the least-squares slope of the heights
along the track over the wheelbase, :func:`processing.positioning.pitch_from_track`),
which follows the detail along the track but is noisier. The scatter of their
difference against what both stated uncertainties, and the covariance the shared
heights give them (:func:`profile_covariance`), allow is the calibration.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["error_left", "profile_covariance", "tilt_error_scale"]

#: Fewest fixes with both pitches for a calibration.
_MIN_FIXES = 30
#: Differences are clipped at this many robust standard deviations.
_CLIP = 5.0


def profile_covariance(fit, e, n, g_rows, sample, baseline):
    """Covariance of the terrain's and the profile's slope errors through shared heights.

    The terrain's slope at fix j is gⱼ·coef, and the coefficients respond to the height
    of fix i by N⁻¹aᵢ/σ² (aᵢ the fix's row of the design, N the normal matrix of the
    system, its rows scaled by the per-fix scale σ the solve assumed); the profile's
    slope is Σ bᵢuᵢ with bᵢ = (sᵢ − s̄)/Sₓₓ over the fixes within ``baseline``/2 along
    the track. With white height noise of variance σₙ² their covariance is
    (σₙ/σ)²·gⱼᵀN⁻¹vⱼ with vⱼ = Σ bᵢaᵢ; this returns gⱼᵀN⁻¹vⱼ, the covariance when the
    noise is what the solve assumed. The bilinear form comes from the fit's posterior
    variances by polarisation, (q(g + v) − q(g − v))/4. The wander's columns are left
    out: the weights bᵢ sum to zero within a window, which rarely straddles a wander
    time bin.

    Parameters
    ----------
    fit : TerrainFit
        The fitted model (local frame).
    e, n : numpy.ndarray
        Positions (m, local frame) of the fixes the slopes are for, in travel order.
    g_rows : scipy.sparse.csr_array
        The terrain's slope functional at each fix of ``sample`` (one row each).
    sample : numpy.ndarray of int
        The fixes at which to compute it.
    baseline : float
        The profile's baseline (m).

    Returns
    -------
    numpy.ndarray
        Per sample fix, the covariance of the two slopes (dimensionless², slope units)
        for white noise of the solve's scale.
    """
    s = np.r_[0.0, np.cumsum(np.hypot(np.diff(e), np.diff(n)))]
    lo = np.searchsorted(s, s[sample] - baseline / 2, side="left")
    hi = np.searchsorted(s, s[sample] + baseline / 2, side="right")
    rows, cols, vals = [], [], []
    for k, (a, b) in enumerate(zip(lo, hi, strict=True)):
        x = s[a:b] - s[a:b].mean()
        sxx = float(np.sum(x**2))
        if b - a >= 3 and sxx > 0:
            rows.append(np.full(b - a, k))
            cols.append(np.arange(a, b))
            vals.append(x / sxx)
    if not rows:
        return np.zeros(sample.size)
    weights = sp.csr_array(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(sample.size, e.size),
    )
    used = np.unique(np.concatenate(cols))
    design = fit.design(e[used], n[used])
    v = (weights[:, used] @ design).tocsr()
    g = g_rows
    q = fit.posterior_sd(sp.vstack([g + v, g - v], format="csr")) ** 2
    return (q[: sample.size] - q[sample.size :]) / 4


def tilt_error_scale(terrain_pitch, terrain_sd, track_pitch, track_sd, covariance=0.0):
    """The factor by which the terrain model's stated tilt uncertainties are too small.

    The terrain model's pitch and the elevation profile's estimate the same pitch. The
    profile measures the slope along the track directly, from the heights over the
    wheelbase, with the error its white height noise gives; the spline and its
    smoothness prior cannot follow terrain detail finer than the knots, and the
    posterior does not see what it misses. Were both stated uncertainties honest, the
    mean square of the difference would be σ_terrain² + σ_track² − 2·cov, cov the
    covariance their shared heights give them (:func:`profile_covariance`). The excess
    over that is what the terrain model misses; relative to its mean stated variance::

        k² = 1 + max(0, M[(p_terrain − p_track)²] − M[σ_terrain² + σ_track² − 2 cov])
                 / M[σ_terrain²]

    with M a mean over the fixes that have both, the differences clipped at five robust
    standard deviations (an outlier the rejection missed must not set the scale), and
    the excess at most the pitch's own mean square as the profile sees it,
    M[p_track² − σ_track²] (missed detail is tilt). Its root, √excess
    (``tilt_missed_detail_deg``), is tilt of the terrain the model does not see:
    :func:`error_left` adds it in quadrature to what each axis leaves (the model misses
    detail across the track as along it; it is terrain, so it does not grow with an
    axis's noise).

    Parameters
    ----------
    terrain_pitch, terrain_sd : numpy.ndarray
        The terrain model's pitch and its stated standard deviation (degrees) per fix.
    track_pitch, track_sd : numpy.ndarray
        The elevation profile's pitch and its standard deviation (degrees) per fix.
    covariance : numpy.ndarray or float
        Covariance of their errors through the shared heights (degrees²) per fix.

    Returns
    -------
    scale : float
        ``k``, never below 1 (1 when fewer than 30 fixes have both).
    missed : float
        √excess (degrees): the RMS tilt of the detail the model misses.
    record : dict
        ``tilt_error_scale``, ``tilt_error_scale_source`` (``"pitch cross-check"`` or
        ``"none"``, with ``tilt_error_scale_reason``), ``tilt_error_scale_fixes``,
        ``tilt_missed_detail_deg``, and the RMS difference and the RMS its
        stated uncertainties allow (``tilt_pitch_difference_rms_deg``,
        ``tilt_pitch_difference_stated_deg``).

    Examples
    --------
    Pitches differing by 1° RMS where 0.5° RMS is stated, 0.3° of it the terrain's:

    >>> rng = np.random.default_rng(0)
    >>> track = rng.normal(0, 3, 5000)
    >>> terrain = track + rng.normal(0, 1.0, 5000)
    >>> k, missed, record = tilt_error_scale(terrain, np.full(5000, 0.3), track, np.full(5000, 0.4))
    >>> round(k, 1), round(missed, 1), record["tilt_error_scale_source"]  # √(1 + 0.75 / 0.09)
    (3.1, 0.9, 'pitch cross-check')
    """
    d = np.asarray(terrain_pitch, float) - np.asarray(track_pitch, float)
    own = np.broadcast_to(np.asarray(terrain_sd, float) ** 2, d.shape)
    stated = own + np.asarray(track_sd, float) ** 2 - 2 * np.asarray(covariance, float)
    ok = np.isfinite(d) & np.isfinite(stated)
    none = {
        "tilt_error_scale": 1.0,
        "tilt_error_scale_source": "none",
        "tilt_error_scale_fixes": int(ok.sum()),
        "tilt_missed_detail_deg": 0.0,
        "tilt_pitch_difference_rms_deg": None,
        "tilt_pitch_difference_stated_deg": None,
        "tilt_error_scale_reason": f"fewer than {_MIN_FIXES} fixes carry both pitches",
    }
    if ok.sum() < _MIN_FIXES:
        return 1.0, 0.0, none
    profile = np.asarray(track_pitch, float)[ok] ** 2 - np.asarray(track_sd, float)[ok] ** 2
    d, stated, own = d[ok], np.maximum(stated[ok], 0.0), own[ok]
    spread = 1.4826 * np.median(np.abs(d - np.median(d)))
    d = np.clip(d, -_CLIP * spread, _CLIP * spread) if spread > 0 else d
    excess = max(float(np.mean(d**2) - np.mean(stated)), 0.0)
    # missed detail is tilt: no more than the tilt the profile sees (its unbiased mean
    # square); a larger excess is something else (a mis-timed track, say)
    excess = min(excess, max(float(np.mean(profile)), 0.0))
    scale = float(np.sqrt(1 + excess / np.mean(own))) if np.mean(own) > 0 else 1.0
    return (
        scale,
        float(np.sqrt(excess)),
        {
            **none,
            "tilt_error_scale": round(scale, 4),
            "tilt_missed_detail_deg": round(float(np.sqrt(excess)), 4),
            "tilt_error_scale_source": "pitch cross-check",
            "tilt_error_scale_reason": None,
            "tilt_pitch_difference_rms_deg": round(float(np.sqrt(np.mean(d**2))), 4),
            "tilt_pitch_difference_stated_deg": round(float(np.sqrt(np.mean(stated))), 4),
        },
    )


def error_left(applied, seen, sd, missed):
    """RMS tilt error (degrees) an axis leaves, the terrain detail the model misses included.

    Applied: the estimate's stated error ``sd`` and the missed detail ``missed`` (of
    :func:`tilt_error_scale`) in quadrature. Not applied: the tilt itself, the part the
    estimate sees (``seen``) and the missed detail, in quadrature.

    >>> round(error_left(True, 2.0, 0.5, 1.2), 3), round(error_left(False, 2.0, 0.5, 1.2), 3)
    (1.3, 2.332)
    """
    return float(np.hypot(sd if applied else seen, missed))
