"""The cart tilt implied by the ground surface under its wheels: :func:`terrain_tilt`.

Without an IMU the cart's roll is invisible to the track (``_track_frames``), but not to
the heights: all passes together sample the ground surface
(:mod:`processing.positioning._terrain_model`, fitted jointly and robustly, with the GPS
height's slow wander), and its slopes under the wheels are the cart's pitch and roll.
:func:`terrain_tilt` returns them at each fix with their uncertainties;
:func:`tilt_for_correction` weighs its pitch against the along-track pitch
(:func:`processing.positioning.pitch_from_track`) by inverse variance and decides, from
the uncertainties, whether the tilt correction would remove more error than it adds.

Frames, angles and signs: ``docs/conventions.md`` ("Terrain tilt"): roll positive right
side down, pitch positive nose up, exactly as
``processing/simulation/_terrain.py:cart_attitude`` puts a four-wheeled cart on the
ground (the wheels ``wheelbase`` apart along the heading, ``track_width`` apart across).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.sparse as sp

from .._validation import check_float_array, check_number
from ..errors import SurveyError, TooFewFixesError
from ._terrain_model import BLOCK_LENGTH, CURVATURE, WANDER, check_wander, fit_terrain, white_noise
from ._tilt_calibration import error_left, profile_covariance, tilt_error_scale

__all__ = [
    "TRACK_WIDTH",
    "WHEELBASE",
    "TerrainTilt",
    "TiltChoice",
    "lever_arm_error",
    "terrain_tilt",
    "tilt_for_correction",
]

#: Front-to-rear wheel distance (m) of the default cart: the EM61-MK2's coil assembly is
#: 1.0 m × 0.5 m (Geonics; e.g. the EPA/ERT SOP 2057 for the EM61-MK2), towed on the
#: wheels of its trailer with the long side across the track, so the frame resting on the
#: ground is about 0.5 m long.
WHEELBASE = 0.5
#: Left-to-right wheel distance (m) of the default cart: the wheels sit at the ends of the
#: EM61-MK2's 1.0 m coil (same source).
TRACK_WIDTH = 1.0
#: Most sample fixes at which the posterior variance is computed exactly (the others take
#: that of the nearest sample in fix order).
_VARIANCE_SAMPLES = 64
#: Fewest fixes with a height for a terrain model.
_MIN_FIXES = 30


@dataclass(eq=False)
class TerrainTilt:
    """Roll and pitch of the cart at each fix from the fitted ground surface.

    Attributes
    ----------
    roll_deg, pitch_deg : numpy.ndarray
        Roll (degrees, positive right side down) and pitch (degrees, positive nose up),
        shape (n,); NaN where the fix has no position or heading.
    roll_sigma_deg, pitch_sigma_deg : numpy.ndarray
        Their standard deviations (degrees) from the model's fit (posterior covariance
        of the surface and the wander, scaled by the residual noise).
    upward : numpy.ndarray
        The fitted surface (without the wander) under each fix (m): the antenna's height
        on still ground.
    rejected : numpy.ndarray of bool
        Fixes whose height the model rejected as outliers.
    noise_m : float
        White height noise per fix (m), robust, from second differences along the track.
    residual_m : float
        Robust standard deviation (m) per fix of the heights about the model (wander
        included when modelled): above ``noise_m`` when the model misses something.
    wander : tuple of float or None
        The wander prior used (m, s), None when not modelled.
    wander_reason : str or None
        Why the wander was not modelled.
    spacing_m : float
        Knot spacing of the spline (m).
    wheelbase_m, track_width_m : float
        The cart's footprint (m).
    pitch_profile_cov : numpy.ndarray or None
        Covariance (degrees²) of the pitch's error with that of the elevation profile
        over the wheelbase, through the heights they share, for white height noise of
        the scale the fit assumed
        (:func:`processing.positioning._tilt_calibration.profile_covariance`).
    """

    roll_deg: np.ndarray
    pitch_deg: np.ndarray
    roll_sigma_deg: np.ndarray
    pitch_sigma_deg: np.ndarray
    upward: np.ndarray
    rejected: np.ndarray
    noise_m: float
    residual_m: float
    wander: tuple | None
    wander_reason: str | None
    spacing_m: float
    wheelbase_m: float
    track_width_m: float
    pitch_profile_cov: np.ndarray | None = None

    def parameters(self):
        """The model's provenance, as plain numbers and text (for ``Correction.parameters``)."""
        return {
            "terrain_noise_m": round(self.noise_m, 5),
            "terrain_residual_m": round(self.residual_m, 5),
            "terrain_rejected_fixes": int(self.rejected.sum()),
            "terrain_spacing_m": round(self.spacing_m, 4),
            "terrain_curvature_per_m": CURVATURE,
            "terrain_wander": None if self.wander is None else [float(v) for v in self.wander],
            "terrain_wander_reason": self.wander_reason,
            "wheelbase_m": self.wheelbase_m,
            "track_width_m": self.track_width_m,
        }


# --------------------------------------------------------------------------- the model


def _footprint(e, n, heading, wheelbase, track_width):
    """Wheel positions (front/rear × right/left), as cart_attitude places them."""
    h = np.radians(heading)
    fwd = np.stack([np.sin(h), np.cos(h)])
    right = np.stack([np.cos(h), -np.sin(h)])
    wheels = {}
    for fb, sf in (("front", 0.5), ("rear", -0.5)):
        for lr, sr in (("right", 0.5), ("left", -0.5)):
            off = sf * wheelbase * fwd + sr * track_width * right
            wheels[fb, lr] = (e + off[0], n + off[1])
    return wheels


def _slope_functionals(fit, e, n, heading, wheelbase, track_width):
    """Sparse rows g_f = (front − rear)/wheelbase and g_r = (right − left)/track_width."""
    wheels = _footprint(e, n, heading, wheelbase, track_width)
    d = {k: fit.grid.design(*v, fit.n_surface) for k, v in wheels.items()}
    front = (d["front", "right"] + d["front", "left"]) / 2
    rear = (d["rear", "right"] + d["rear", "left"]) / 2
    right = (d["front", "right"] + d["rear", "right"]) / 2
    left = (d["front", "left"] + d["rear", "left"]) / 2
    return (front - rear) / wheelbase, (right - left) / track_width


def _check_inputs(easting, northing, upward, heading, time, segment):
    arrays = [
        check_float_array(k, v)
        for k, v in (
            ("easting", easting),
            ("northing", northing),
            ("upward", upward),
            ("heading", heading),
        )
    ]
    if time is not None:
        arrays.append(check_float_array("time", time))
    if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1:
        raise SurveyError(
            "easting, northing, upward, heading (and time) differ in shape "
            f"({', '.join(str(a.shape) for a in arrays)})",
            fix="pass one value of each per fix",
        )
    seg = (
        np.zeros(arrays[0].size, np.int64)
        if segment is None
        else pd.factorize(np.asarray(segment))[0]
    )
    if seg.size != arrays[0].size:
        raise SurveyError(
            f"segment has {seg.size} values for {arrays[0].size} fixes",
            fix="pass one segment label per fix",
        )
    return (*arrays[:4], arrays[4] if time is not None else None, seg)


def terrain_tilt(
    easting,
    northing,
    upward,
    heading,
    *,
    time=None,
    segment=None,
    wheelbase=WHEELBASE,
    track_width=TRACK_WIDTH,
    wander=WANDER,
    spacing=None,
):
    """Cart roll and pitch at each fix from a ground surface fitted to all GPS heights.

    The heights of every pass are fitted together (module docstring: a bicubic spline of
    the ground, plus the GPS height's slow wander when ``time`` is given, robust to
    outliers). The cart rests on four wheels ``wheelbase`` apart along ``heading`` and
    ``track_width`` apart across it, as ``processing/simulation/_terrain.py:cart_attitude``
    places them; with g_f = (front − rear)/wheelbase and g_r = (right − left)/track_width
    from the surface's heights under them (each side the mean of its two wheels),
    ``pitch = atan(g_f)`` and ``roll = atan2(−g_r, √(1 + g_f²))``. On a plane this is the
    exact attitude of the plane's slope, at any heading.

    The cost is linear in the fixes (block reduction along the track, a sparse system
    whose size grows with the surveyed area over the knot spacing squared; beyond
    60 000 coefficients the knots grow coarser, and ``spacing_m`` says so).

    Parameters
    ----------
    easting, northing : array_like
        Positions of the fixes (m), shape (n,), in recorded order (the antenna's, or a
        smoothed track of it). Non-finite: no estimate there.
    upward : array_like
        GPS (antenna) height of each fix (m); NaN for none.
    heading : array_like
        Heading of the cart at each fix (degrees clockwise from grid north).
    time : array_like, optional
        Time of each fix (s). Needed to model the wander; without it the wander is left in
        the residual (and inflates the sigmas).
    segment : array_like, optional
        Line or segment label per fix: blocks and second differences do not cross a change.
    wheelbase, track_width : float
        Front-to-rear and left-to-right wheel distances (m); defaults :data:`WHEELBASE`,
        :data:`TRACK_WIDTH` (an EM61-MK2 trailer; see their docstrings).
    wander : (float, float) or None
        Prior of the height wander, (standard deviation m, correlation time s); None: not
        modelled. Default :data:`WANDER`.
    spacing : float, optional
        Knot spacing of the surface (m); default half the smaller of wheelbase and track
        width, at least :data:`BLOCK_LENGTH`.

    Returns
    -------
    TerrainTilt

    Raises
    ------
    processing.errors.TooFewFixesError
        Fewer than 30 fixes with a position and a height.

    Examples
    --------
    A plane rising 5 cm per metre northwards, driven east: the right (south) side is down.

    >>> e, n = np.meshgrid(np.arange(0, 4, 0.05), np.arange(0, 3, 0.5))
    >>> e, n = e.ravel(), n.ravel()
    >>> tilt = terrain_tilt(e, n, 0.05 * n, np.full(e.size, 90.0), wander=None)
    >>> print(f"{np.median(tilt.roll_deg):.3f} {np.median(tilt.pitch_deg):.3f}")
    2.862 0.000
    """
    e, n, u, heading, t, seg = _check_inputs(easting, northing, upward, heading, time, segment)
    wheelbase = check_number("wheelbase", wheelbase, low=0, low_open=True)
    track_width = check_number("track_width", track_width, low=0, low_open=True)
    wander = check_wander(wander)
    wander_reason = None
    if wander is not None and t is None:
        wander, wander_reason = None, "no time stamps: the wander is not modelled"
    elif wander is None:
        wander_reason = "not asked for (wander=None)"
    use = np.isfinite(e) & np.isfinite(n) & np.isfinite(u)
    if t is not None:
        use &= np.isfinite(t)
    if use.sum() < _MIN_FIXES:
        raise TooFewFixesError(
            f"only {int(use.sum())} fixes carry a position and a height; a terrain model "
            f"needs at least {_MIN_FIXES}",
            fix="check the elevation column, or correct without the terrain tilt",
        )
    # a local origin: UTM coordinates would cost the spline its precision
    origin = np.array([np.median(e[use]), np.median(n[use])])
    e, n = e - origin[0], n - origin[1]
    spacing = max(min(wheelbase, track_width) / 2, BLOCK_LENGTH) if spacing is None else spacing
    spacing = check_number("spacing", spacing, low=0, low_open=True)
    reach = np.hypot(wheelbase, track_width) / 2
    fit, rejected, noise = fit_terrain(
        e, n, u, t, seg, use, reach=reach, spacing=spacing, wander=wander
    )
    return _tilt_at_fixes(
        fit,
        e,
        n,
        heading,
        wheelbase,
        track_width,
        rejected,
        noise,
        wander,
        wander_reason,
        fit.spacing,
    )


def _tilt_at_fixes(
    fit, e, n, heading, wheelbase, track_width, rejected, noise, wander, reason, spacing
):
    m = e.size
    ok = np.isfinite(e) & np.isfinite(n) & np.isfinite(heading)
    roll = np.full(m, np.nan)
    pitch = np.full(m, np.nan)
    roll_sd = np.full(m, np.nan)
    pitch_sd = np.full(m, np.nan)
    up = np.full(m, np.nan)
    cov = np.full(m, np.nan)
    idx = np.flatnonzero(ok)
    if idx.size:
        # the slopes from the wheels' heights; sparse rows only where the variance is needed
        h = {
            k: fit.surface(*v)
            for k, v in _footprint(e[idx], n[idx], heading[idx], wheelbase, track_width).items()
        }
        g_f = (
            h["front", "right"] + h["front", "left"] - h["rear", "right"] - h["rear", "left"]
        ) / (2 * wheelbase)
        g_r = (
            h["front", "right"] + h["rear", "right"] - h["front", "left"] - h["rear", "left"]
        ) / (2 * track_width)
        pitch[idx] = np.degrees(np.arctan(g_f))
        roll[idx] = np.degrees(np.arctan2(-g_r, np.hypot(1.0, g_f)))
        up[idx] = fit.surface(e[idx], n[idx])
        sample = np.unique(
            np.linspace(0, idx.size - 1, min(_VARIANCE_SAMPLES, idx.size)).astype(int)
        )
        at = idx[sample]
        gf_rows, gr_rows = _slope_functionals(
            fit, e[at], n[at], heading[at], wheelbase, track_width
        )
        sd = fit.posterior_sd(sp.vstack([gf_rows, gr_rows], format="csr"))
        sd_f, sd_r = sd[: sample.size], sd[sample.size :]
        near = np.clip(
            np.round(np.interp(np.arange(idx.size), sample, np.arange(sample.size))),
            0,
            sample.size - 1,
        ).astype(int)
        pitch_sd[idx] = np.degrees(sd_f[near] / (1 + g_f**2))
        roll_sd[idx] = np.degrees(sd_r[near] / (1 + g_r**2))
        # the calibration needs only its mean: every other sample fix, filled as the sds
        few = sample[::2]
        unit = profile_covariance(fit, e[idx], n[idx], gf_rows[::2], few, wheelbase)
        fill = np.clip(np.round(np.interp(np.arange(idx.size), few, np.arange(few.size))), 0, None)
        cov[idx] = np.degrees(np.degrees(unit[fill.astype(int)])) / (1 + g_f**2) ** 2
    return TerrainTilt(
        roll,
        pitch,
        roll_sd,
        pitch_sd,
        up,
        rejected,
        float(noise),
        float(fit.sigma),
        wander,
        reason,
        float(spacing),
        float(wheelbase),
        float(track_width),
        cov,
    )


# --------------------------------------------------------------------------- for correct


@dataclass(eq=False)
class TiltChoice:
    """The attitude a tilt correction without an IMU uses, and why.

    Attributes
    ----------
    roll, pitch, heading : numpy.ndarray
        Degrees per fix (conventions); roll or pitch is 0 where that axis is not applied,
        NaN where the fix has no estimate.
    applied : bool
        Whether any tilt is applied.
    parameters : dict
        Provenance: ``tilt_source`` (``"terrain model"``, ``"elevation profile"`` or
        ``"none"``), ``tilt_reason`` (what was left out and why, else None), ``tilt`` (a
        sentence), the footprint, the terrain model's noise, residual and rejected fixes,
        the pitch weights, the RMS of each angle and of its stated uncertainty, the
        calibration of :func:`tilt_error_scale` and the error each axis leaves.
    terrain : TerrainTilt or None
        The terrain estimate, None when no terrain model could be fitted.
    """

    roll: np.ndarray
    pitch: np.ndarray
    heading: np.ndarray
    applied: bool
    parameters: dict
    terrain: TerrainTilt | None = None


def _track_pitch_sd(easting, northing, noise, baseline):
    """Standard deviation (degrees) of the along-track pitch from white height noise.

    The least-squares slope over m fixes spread evenly over an extent L has variance
    σ² / S_xx with S_xx = m (m + 1) L² / (12 (m − 1)).
    """
    s = np.r_[0.0, np.cumsum(np.hypot(np.diff(easting), np.diff(northing)))]
    lo = np.searchsorted(s, s - baseline / 2, side="left")
    hi = np.searchsorted(s, s + baseline / 2, side="right")
    m = (hi - lo).astype(float)
    extent = s[hi - 1] - s[lo]
    with np.errstate(divide="ignore", invalid="ignore"):
        sxx = m * (m + 1) * extent**2 / (12 * (m - 1))
        sd = np.where((m >= 3) & (sxx > 0), noise / np.sqrt(sxx), np.inf)
    return np.degrees(sd)


def _worth_it(angle, sd):
    """Whether correcting by ``angle`` (of uncertainty ``sd``) removes more than it adds.

    Not correcting leaves the true tilt, mean square E[angle²] − E[sd²]; correcting
    leaves the estimate's error, E[sd²]. Returns the decision and both RMS values.
    """
    ok = np.isfinite(angle) & np.isfinite(sd)
    if not ok.any():
        return False, np.nan, np.inf
    mean_square = float(np.mean(angle[ok] ** 2))
    noise = float(np.mean(sd[ok] ** 2))
    signal = max(mean_square - noise, 0.0)
    return signal > noise, float(np.sqrt(signal)), float(np.sqrt(noise))


def _finite(value):
    return round(float(value), 4) if np.isfinite(value) else None


def lever_arm_error(parameters, height):
    """The horizontal position error (m, per axis) a tilt correction leaves.

    A tilt error δ moves the ground point by ``height``·sin δ: across track for roll,
    along it for pitch. Each axis leaves ``tilt_*_error_deg`` of :func:`tilt_for_correction`
    (its uncertainty when applied, the tilt itself when not, both calibrated by
    :func:`tilt_error_scale`); the per-axis error is the
    root mean square of the two displacements over the two axes. It leaves out the GPS
    noise the smoother leaves, which is smaller wherever the tilt matters.

    Parameters
    ----------
    parameters : dict
        A :class:`TiltChoice`'s parameters.
    height : float
        Mast height (m).

    Returns
    -------
    dict
        ``position_error_m`` (None when either axis has no estimate) and
        ``position_error_source``.

    Examples
    --------
    >>> p = {"tilt_roll_error_deg": 1.0, "tilt_pitch_error_deg": 1.0}
    >>> lever_arm_error(p, 1.2)["position_error_m"]  # 1.2 m × sin 1°
    0.0209
    """
    angles = [parameters.get(f"tilt_{a}_error_deg") for a in ("roll", "pitch")]
    if any(a is None for a in angles) or height is None:
        return {"position_error_m": None, "position_error_source": "none"}
    shift = float(height) * np.sin(np.radians(angles))
    error = float(np.sqrt(np.mean(shift**2)))
    return {"position_error_m": round(error, 4), "position_error_source": "tilt uncertainty"}


def tilt_for_correction(
    easting,
    northing,
    upward,
    *,
    time=None,
    segment=None,
    wheelbase=WHEELBASE,
    track_width=TRACK_WIDTH,
    wander=WANDER,
):
    """Roll, pitch and heading for the lever-arm correction of a cart without an IMU.

    The heading is the direction of travel (:func:`processing.positioning.attitude_from_track`).
    Roll comes from the terrain model (:func:`terrain_tilt`); pitch is the
    inverse-variance mean of the terrain's and the along-track pitch
    (:func:`processing.positioning.pitch_from_track` over the wheelbase, on the heights
    with the terrain model's rejected fixes interpolated over). Each axis is applied only
    where it would remove more error than it adds: when the mean square of the estimate
    exceeds twice the mean square of its uncertainty (see :func:`_worth_it`); else it is
    left at 0 and ``tilt_reason`` says so. The error each axis leaves
    (``tilt_roll_error_deg``, ``tilt_pitch_error_deg``, for :func:`lever_arm_error`) is
    calibrated on the survey by :func:`tilt_error_scale` (``tilt_error_scale`` and how
    it was found are recorded); the decision compares the stated uncertainties, since the
    detail the calibration adds is left whether an axis is applied or not.

    Parameters
    ----------
    easting, northing, upward : array_like
        A (smoothed) track of the antenna (m), shape (n,), finite, in recorded order.
    time, segment : array_like, optional
        As :func:`terrain_tilt` takes them.
    wheelbase, track_width : float
        The cart's footprint (m).
    wander : (float, float) or None
        The wander prior of :func:`terrain_tilt`.

    Returns
    -------
    TiltChoice

    Examples
    --------
    >>> e, n = np.meshgrid(np.arange(0, 5, 0.05), np.arange(0, 3, 0.5))
    >>> e[1::2] = e[1::2, ::-1]  # back and forth
    >>> choice = tilt_for_correction(e.ravel(), n.ravel(), 0.08 * n.ravel(), wander=None)
    >>> choice.parameters["tilt_source"], round(float(np.median(np.abs(choice.roll))), 2)
    ('terrain model', 4.57)
    """
    from ._orientation import euler_from_attitude
    from ._track_frames import attitude_from_track, pitch_from_track

    e = check_float_array("easting", easting)
    n = check_float_array("northing", northing)
    u = check_float_array("upward", upward)
    wheelbase = check_number("wheelbase", wheelbase, low=0, low_open=True)
    track_width = check_number("track_width", track_width, low=0, low_open=True)
    _, _, heading = euler_from_attitude(attitude_from_track(e, n, u))
    params = {"wheelbase_m": wheelbase, "track_width_m": track_width}
    try:
        terrain = terrain_tilt(
            e,
            n,
            u,
            heading,
            time=time,
            segment=segment,
            wheelbase=wheelbase,
            track_width=track_width,
            wander=wander,
        )
    except TooFewFixesError as err:
        terrain, why_not = None, str(err)
    if terrain is not None:
        params.update(terrain.parameters())
        noise = terrain.noise_m if np.isfinite(terrain.noise_m) else terrain.residual_m
        idx = np.arange(u.size)
        good = ~terrain.rejected
        clean = np.interp(idx, idx[good], u[good]) if terrain.rejected.any() else u
    else:
        noise = white_noise(u, np.zeros(u.size, np.int64))
        clean = u
    track = pitch_from_track(e, n, clean, baseline=wheelbase)
    # no GNSS height is better than a few millimetres (exact simulated heights are)
    track_sd = _track_pitch_sd(e, n, max(noise, 0.002), wheelbase)
    if terrain is not None:
        w_terrain = 1 / terrain.pitch_sigma_deg**2
        w_track = 1 / track_sd**2
        total = w_terrain + w_track
        pitch = (w_terrain * terrain.pitch_deg + w_track * track) / total
        pitch_sd = 1 / np.sqrt(total)
        roll, roll_sd = terrain.roll_deg, terrain.roll_sigma_deg
        share = w_terrain / total
        params["pitch_weight_terrain"] = round(float(np.nanmedian(share)), 4)
        params["pitch_weight_track"] = round(1 - float(np.nanmedian(share)), 4)
        # the fit's last solve assumed a scale between the white noise and the final
        # residual (not recorded): take the larger, so the covariance is not overstated
        floor = max(noise, 0.002)
        shared = terrain.pitch_profile_cov * (floor / max(floor, terrain.residual_m)) ** 2
        _, missed, record = tilt_error_scale(
            terrain.pitch_deg, terrain.pitch_sigma_deg, track, track_sd, shared
        )
        params.update(record)
    else:
        pitch, pitch_sd = track, track_sd
        roll = roll_sd = np.full(u.size, np.nan)
        params.update(pitch_weight_terrain=0.0, pitch_weight_track=1.0)
        _, missed, record = tilt_error_scale(pitch, pitch_sd, np.nan, np.nan)
        record["tilt_error_scale_reason"] = "no terrain model to cross-check"
        params.update(record)
    # the gate compares the stated uncertainties: the detail the model misses is left
    # whether an axis is applied or not, so the calibration does not change the decision
    use_roll, roll_rms, roll_err = _worth_it(roll, roll_sd)
    use_pitch, pitch_rms, pitch_err = _worth_it(pitch, pitch_sd)
    params.update(
        tilt_roll_rms_deg=round(roll_rms, 4),
        tilt_roll_sigma_deg=round(roll_err, 4) if np.isfinite(roll_err) else None,
        tilt_pitch_rms_deg=round(pitch_rms, 4),
        tilt_pitch_sigma_deg=round(pitch_err, 4) if np.isfinite(pitch_err) else None,
    )
    # what each axis leaves: its uncertainty when applied, the tilt when not, and either
    # way the terrain detail the model misses
    params.update(
        tilt_roll_error_deg=_finite(error_left(use_roll, roll_rms, roll_err, missed)),
        tilt_pitch_error_deg=_finite(error_left(use_pitch, pitch_rms, pitch_err, missed)),
    )
    left_out = []
    if not use_roll:
        left_out.append(
            f"roll not applied: no terrain model ({why_not})"
            if terrain is None
            else f"roll not applied: its uncertainty ({roll_err:.2f}° RMS) is as large as "
            f"the roll it sees ({roll_rms:.2f}° RMS), so it would add more error than it removes"
        )
    if not use_pitch:
        left_out.append(
            f"pitch not applied: its uncertainty ({pitch_err:.2f}° RMS) is as large as the "
            f"pitch it sees ({pitch_rms:.2f}° RMS)"
        )
    if use_roll:
        source = "terrain model"
        sentence = "roll from the terrain model; pitch from the terrain model weighted with "
        sentence += "the elevation profile" if use_pitch else "nothing (not applied)"
    elif use_pitch:
        source = "elevation profile"
        sentence = (
            "pitch from the elevation profile weighted with the terrain model, roll 0"
            if terrain is not None
            else "pitch from the elevation profile, roll unknown (0)"
        )
    else:
        source, sentence = "none", "no tilt applied"
    params.update(
        tilt_source=source,
        tilt_reason="; ".join(left_out) or None,
        tilt=sentence,
    )
    # NaN where an applied axis has no estimate: the lever-arm step interpolates over it
    roll_out = np.where(use_roll, roll, 0.0)
    pitch_out = np.where(use_pitch, pitch, 0.0)
    return TiltChoice(roll_out, pitch_out, heading, use_roll or use_pitch, params, terrain)
