"""The dig list: one row per buried item, ranked, with the radius the crew should search.

:func:`dig_list` turns the dipole fits of a run into targets:

1. **Errors.** Each fit's (easting, northing, depth) covariance is the linearised one of
   :func:`processing.anomalies.target_covariance`: the instrument noise (inflated by any
   misfit beyond it) and the correction's own position-error model
   (:class:`processing.anomalies.PositionErrorModel`) propagated through the fit, the part
   common to the window's readings included; jointly with the fits its window's data also
   see (the joint fit's marginal covariance, not the one with its neighbours held fixed).
2. **Merging.** An EMI and a magnetic fit of the same item become one row. Fits are paired
   one to one (``scipy.optimize.linear_sum_assignment`` on their horizontal distances),
   a pair only when its distance is within :data:`MATCH_FLOOR` or within the 99 % circle
   of the pair's combined covariance, and never beyond :data:`MATCH_MAX`. Both fit ids stay
   (``emi_fit_id``, ``mag_fit_id``; NaN for a channel that did not see it). The merged
   position and depth weight the two fits by the inverse of their channel-specific (noise)
   covariance; the position error both channels share (one antenna) does not average out,
   so it is added to the merged covariance in full (GLS with a shared error). Two fits
   further apart than their noise allows show an error of the fits themselves (a dipole
   that fits one channel wrongly): its variance, estimated from the gap by the method of
   moments (DerSimonian-Laird, horizontally and in depth apart), is added to each fit's
   noise before they are merged, and any gap left beyond that scales the merged noise
   covariance by χ²/3 (the Particle Data Group's rule for inconsistent measurements).
3. **radius_95** (m) is the radius of the circle about the listed position holding 95 % of
   the bivariate normal of its horizontal covariance (:func:`processing.anomalies.radius_95`).
4. **Rank.** First how confidently the item is ordnance-like (``toi``): with an EMI fit,
   ``toi_probability`` = P(m2/m1 ≥ :data:`TOI_RATIO`) under a normal of the fitted ratio
   and its propagated sd (the report: UXO have 2 ≤ m2/m1 ≤ 10); ``likely`` (≥ 0.9) before
   ``uncertain`` (0.1-0.9) and ``unknown`` (magnetic only) together, before ``unlikely``
   (< 0.1); low-confidence rows (step 5) after all of them. Within a class, by
   apparent size: the peak signal-to-noise ratio carried to the
   sensor's closest approach, ``snr · ((depth + h) / h)^p`` (``p`` 6 for EMI, 3 for a
   magnetic field; ``h`` the sensor height), the larger channel's: a deep item giving
   the same signal as a shallow one is the bigger one. Ties go to the smaller target_id.
5. **status.** A row is :data:`LISTED` (the crew digs it; the rows the acceptance counts)
   unless one channel alone saw it and its fit's peak is below the pick threshold
   (``AnomalySettings.n_sigma``) in units of the RMS misfit the fit left
   (``signal_to_misfit``): such a row is :data:`LOW_CONFIDENCE`, kept for the analyst
   and ranked after every listed row (as likely the residual's own wiggle as an item).
   A row both channels saw is listed however weak.
6. **target_id** ``T0001``, ... numbers the items in the order of their first fit: those an
   EMI fit saw by ``emi_fit_id``, then magnetic-only ones by ``mag_fit_id``. The fit ids are
   the rows of the fits table (``fit_id``), which the same survey and parameters give
   alike, so a rerun gives the same ids; the id does not depend on the rank.

Lengths in metres, data in the instrument's unit (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment
from scipy.special import ndtr

from ._target_errors import radius_95, target_covariance

__all__ = [
    "DIGLIST_COLUMNS",
    "LISTED",
    "LOW_CONFIDENCE",
    "MATCH_FLOOR",
    "MATCH_MAX",
    "TOI_RATIO",
    "dig_list",
    "match_fits",
]

#: EMI and magnetic fits this close (m) are one item whatever their uncertainty: the two
#: sensors see an elongated item's centre a few centimetres apart.
MATCH_FLOOR = 0.25
#: Nor are fits farther apart than this (m) one item, however uncertain: held-out targets
#: come as close as 0.6 m, so a single gate of 1 m would merge neighbours.
MATCH_MAX = 1.0
#: ``status`` of a row the crew digs (the rows the dig list's acceptance counts).
LISTED = "listed"
#: ``status`` of a row seen by one channel only, whose peak is below the pick threshold
#: (``AnomalySettings.n_sigma``) in units of the RMS misfit its fit left: as likely the
#: misfit's own wiggle as an item. Kept, ranked after every listed row, not counted.
LOW_CONFIDENCE = "low confidence"
#: Polarisability ratio m2/m1 at and above which an EMI target is ordnance-like.
TOI_RATIO = 2.0
# the 99 % point of a chi-square with 2 degrees of freedom: the pairing gate's circle
_GATE = float(np.sqrt(-2.0 * np.log(0.01)))
_DEPTH_POWER = {"emi": 6.0, "mag": 3.0}
_TOI_ORDER = {"likely": 0, "uncertain": 1, "unknown": 1, "unlikely": 2}

#: The columns of the dig list, in order (``<out>_diglist.csv``, the ``targets`` layer).
DIGLIST_COLUMNS = (
    "rank",
    "target_id",
    "status",
    "latitude",
    "longitude",
    "easting_m",
    "northing_m",
    "crs",
    "easting_sd_m",
    "northing_sd_m",
    "depth_m",
    "depth_sd_m",
    "radius_95_m",
    "radius_95_fit_m",
    "channels",
    "toi",
    "toi_probability",
    "m2_m1",
    "decay_rate",
    "snr",
    "emi_fit_id",
    "mag_fit_id",
    "match_distance_m",
    "signal_to_misfit",
    "emi_misfit",
    "mag_misfit",
    "emi_coherence",
    "mag_coherence",
)


def match_fits(emi, mag):
    """Pair EMI and magnetic fits of the same item, one to one.

    Parameters
    ----------
    emi, mag : sequence of (position, covariance)
        Each fit's horizontal position (2,) (m) and covariance (2, 2) (m²; NaN: unknown).

    Returns
    -------
    list of (int, int)
        Index pairs (emi, mag) within :data:`MATCH_FLOOR`, or within the 99 % circle of
        their combined covariance, and within :data:`MATCH_MAX` in every case.

    Examples
    --------
    >>> c = np.eye(2) * 1e-4
    >>> match_fits([((0.0, 0.0), c), ((3.0, 0.0), c)], [((0.1, 0.0), c), ((2.0, 0.0), c)])
    [(0, 0)]
    """
    if not len(emi) or not len(mag):
        return []
    pe = np.array([p for p, _ in emi], float)
    pm = np.array([p for p, _ in mag], float)
    ce = np.array([c for _, c in emi], float)
    cm = np.array([c for _, c in mag], float)
    distance = np.hypot(pe[:, None, 0] - pm[None, :, 0], pe[:, None, 1] - pm[None, :, 1])
    combined = np.nan_to_num(ce[:, None] + cm[None, :])
    spread = np.sqrt(np.clip(np.linalg.eigvalsh(combined)[..., -1], 0, None))
    gate = np.minimum(np.maximum(MATCH_FLOOR, _GATE * spread), MATCH_MAX)
    allowed = distance <= gate
    cost = np.where(allowed, distance, 1e6)
    rows, cols = linear_sum_assignment(cost)
    return [(int(i), int(j)) for i, j in zip(rows, cols, strict=True) if allowed[i, j]]


def _fit_errors(fits, channels, model, velocity, settings):
    """Per fits-table row: (covariance, noise and fit covariance, snr, signal to misfit)."""
    n = len(fits)
    cov, noise, own = (np.full((n, 3, 3), np.nan) for _ in range(3))
    snr, peak = np.full(n, np.nan), np.full(n, np.nan)
    by_name = {c.name: c for c in channels}
    for channel_name, rows in fits.groupby("channel", sort=False).indices.items():
        channel = by_name.get(channel_name)
        if channel is None or len(channel.fits) != len(rows):
            continue  # fits without their readings: the table's sd below
        kind = str(fits["kind"].iloc[rows[0]])
        speed = velocity.get(channel_name) if velocity else None
        if speed is None:
            speed = np.full((channel.easting.size, 2), np.nan)
        for row, fit in zip(rows, channel.fits, strict=True):
            err = target_covariance(
                channel,
                fit,
                model,
                speed,
                weighted=settings.weighted(kind),
                reach=settings.model_reach,
                coupled=settings.min_signal,
            )
            cov[row], noise[row], own[row], snr[row], peak[row] = (
                err.covariance,
                err.noise_covariance,
                err.fit_covariance,
                err.snr,
                err.peak,
            )
    # rows without readings: the table's sd, with the model's whole error as common mode
    missing = ~np.all(np.isfinite(cov), axis=(1, 2))
    if missing.any():
        sd = fits.loc[missing, ["target_easting_sd", "target_northing_sd", "depth_sd"]]
        diag = np.nan_to_num(sd.to_numpy(float) ** 2, nan=0.0, posinf=0.0)
        table = np.zeros((int(missing.sum()), 3, 3))
        table[:, [0, 1, 2], [0, 1, 2]] = diag
        noise[missing] = table
        own[missing] = table
        common = np.zeros((3, 3))
        common[[0, 1], [0, 1]] = model.tilt_sd_m**2
        cov[missing] = table + common
        if "snr" in fits:  # a table that carries its own signal-to-noise ratio
            snr[missing] = fits.loc[missing, "snr"].to_numpy(float)
    # the peak in units of the RMS misfit the fit left in its window (a joint fit's)
    with np.errstate(divide="ignore", invalid="ignore"):
        contrast = peak / fits["misfit"].to_numpy(float)
    return cov, noise, own, snr, contrast


def _merge(x, noise, cov):
    """Two fits of one item merged: position and covariance (see the module's step 2)."""
    shared = [c - f for c, f in zip(cov, noise, strict=True)]
    # what the gap shows beyond the noise is channel-specific: each fit's own error
    excess = _between_channels(x, noise)
    noise = [f + excess for f in noise]
    cov = [c + excess for c in cov]
    try:
        inverse = [np.linalg.inv(f) for f in noise]
        merged_noise = np.linalg.inv(inverse[0] + inverse[1])
    except np.linalg.LinAlgError:
        inverse = [np.linalg.pinv(c) for c in cov]
        merged = np.linalg.pinv(inverse[0] + inverse[1])
        weights = [merged @ w for w in inverse]
        return _weighted(weights, x), merged
    weights = [merged_noise @ w for w in inverse]
    position = _weighted(weights, x)
    # a gap the estimate above leaves beyond the errors (one gap estimates τ² roughly):
    # the merged noise scaled by the excess (the Particle Data Group's rule)
    gap = x[0] - x[1]
    chi2 = float(gap @ np.linalg.solve(noise[0] + noise[1], gap))
    merged_noise = merged_noise * max(1.0, chi2 / len(gap))
    both = 0.5 * (shared[0] + shared[1])  # the error the two channels share
    out = merged_noise + sum(w @ s @ w.T for w, s in zip(weights, shared, strict=True))
    out = out + weights[0] @ both @ weights[1].T + weights[1] @ both @ weights[0].T
    return position, 0.5 * (out + out.T)


def _weighted(weights, x):
    """``Σ Wᵢ xᵢ`` for weights summing to the identity, taken about the first position.

    The weights sum to the identity only to their rounding (worse when a covariance is
    near singular); at UTM coordinates (4e6 m) that error times the coordinates moved a
    merged target by kilometres. About ``x₀`` it multiplies the gap only.
    """
    origin = np.asarray(x[0], float)
    return origin + sum(
        w @ (np.asarray(xi, float) - origin) for w, xi in zip(weights, x, strict=True)
    )


def _between_channels(x, noise):
    """The error the two fits' gap shows beyond their noise, per fit (3, 3) (m²).

    Two fits of one item differ by their channel-specific errors only (the position error
    they share cancels): ``E[g gᵀ] = N₁ + N₂ + 2 τ² I`` for a gap ``g`` and an error ``τ``
    each fit has beyond its noise (a dipole model that fits one channel wrongly). The
    method-of-moments (DerSimonian-Laird) estimate, horizontally and in depth apart,
    ``τ² = max(0, (|g|² − tr(N₁ + N₂)) / (2 d))`` (``d`` the axes), is added to each
    fit's noise: fits that agree are merged as before, fits that disagree are weighted
    more alike and their merged error spans the gap.
    """
    gap = np.asarray(x[0], float) - np.asarray(x[1], float)
    total = noise[0] + noise[1]
    tau2 = np.zeros(3)
    for axes in ([0, 1], [2]):
        spread = float(gap[axes] @ gap[axes]) - float(np.trace(total[np.ix_(axes, axes)]))
        tau2[axes] = max(0.0, spread / (2 * len(axes))) if np.isfinite(spread) else 0.0
    return np.diag(tau2)


def _toi(row):
    """(class, probability) of an EMI fit's m2/m1 being ordnance-like."""
    ratio = row.get("m2_m1", np.nan)
    if not np.isfinite(ratio):
        return "unknown", np.nan
    m1, m2 = row.get("m1", np.nan), row.get("m2", np.nan)
    rel = np.hypot(row.get("m1_sd", np.nan) / m1, row.get("m2_sd", np.nan) / m2)
    sd = abs(ratio) * rel if np.isfinite(rel) else np.inf
    probability = float(ndtr((ratio - TOI_RATIO) / sd)) if sd > 0 else float(ratio >= TOI_RATIO)
    if probability >= 0.9:
        return "likely", probability
    return ("unlikely" if probability < 0.1 else "uncertain"), probability


def _latlon(easting, northing, crs):
    """WGS 84 latitude and longitude (degrees) of survey-CRS points.

    NaN where the CRS has no datum to reach WGS 84 from (a local engineering grid, as a
    file without ``--crs`` in site metres gets): such a list is in site metres only.
    """
    nothing = np.full(len(easting), np.nan), np.full(len(easting), np.nan)
    if crs is None or len(easting) == 0:
        return nothing
    from pyproj import CRS, Transformer
    from pyproj.exceptions import ProjError

    if CRS.from_user_input(crs).geodetic_crs is None:
        return nothing
    try:
        to_wgs84 = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    except ProjError:
        return nothing
    lon, lat = to_wgs84.transform(np.asarray(easting, float), np.asarray(northing, float))
    return np.asarray(lat, float), np.asarray(lon, float)


def dig_list(fits, channels=(), *, model, velocity=None, crs=None, heights=None, settings=None):
    """The ranked dig list of a run's dipole fits (see the module docstring for the rules).

    Parameters
    ----------
    fits : pandas.DataFrame
        :func:`processing.anomalies.fits_table` with ``fit_id``: ``kind``, ``channel``,
        ``target_easting``, ``target_northing``, ``depth`` and their ``_sd``, ``misfit``,
        ``coherence``, ``m2_m1`` (EMI) and, with gates, ``decay_rate``.
    channels : sequence of processing.positioning.FittedChannel
        Each channel's readings and fits (its fits in the order of its rows in ``fits``).
        A channel left out has its fits' errors from the table's sd, with
        ``model.tilt_sd_m`` added as a shift common to the whole window (its upper bound).
    model : PositionErrorModel
        The position error the correction left.
    velocity : dict of str to ndarray, optional
        Per channel, each reading's (rows, 2) d(position)/d(lag unit); None: no lag term.
    crs : pyproj.CRS or str, optional
        The survey CRS (for ``latitude``/``longitude`` and the ``crs`` column).
    heights : dict of str to float, optional
        Sensor height (m) per kind (``emi``, ``mag``) for the apparent size; 0.4 and 0.3.
    settings : AnomalySettings, optional
        The fits' settings (which kinds were weighted, the model reach, ``min_signal``: a
        neighbour predicting that many noise sd in a fit's window is fitted with it, and
        ``n_sigma``: the low-confidence threshold of ``signal_to_misfit``).

    Returns
    -------
    pandas.DataFrame
        :data:`DIGLIST_COLUMNS`, one row per item, in rank order (rank 1 first).

    Examples
    --------
    >>> fits = pd.DataFrame({"fit_id": [0, 1], "kind": ["emi", "mag"], "channel": ["EM", "MAG"],
    ...     "target_easting": [10.0, 10.1], "target_northing": [5.0, 5.0], "depth": [0.5, 0.5],
    ...     "target_easting_sd": [0.02, 0.02], "target_northing_sd": [0.02, 0.02],
    ...     "depth_sd": [0.03, 0.03], "misfit": [0.1, 0.2], "coherence": [0.99, 0.98],
    ...     "m2_m1": [5.0, np.nan], "m1": [5.0, np.nan], "m2": [25.0, np.nan],
    ...     "m1_sd": [0.2, np.nan], "m2_sd": [0.5, np.nan]})
    >>> from processing.anomalies import PositionErrorModel
    >>> table = dig_list(fits, model=PositionErrorModel(0.02))
    >>> table[["target_id", "channels", "emi_fit_id", "mag_fit_id", "toi"]].values.tolist()
    [['T0001', 'emi+mag', 0, 1, 'likely']]
    """
    from ._settings import settings_or_default

    settings = settings_or_default(settings)
    heights = {"emi": 0.4, "mag": 0.3, **(heights or {})}
    fits = pd.DataFrame(fits).reset_index(drop=True)
    if fits.empty:
        return pd.DataFrame({c: pd.Series(dtype=float) for c in DIGLIST_COLUMNS})
    if "fit_id" not in fits:
        fits["fit_id"] = np.arange(len(fits))
    cov, noise, own, snr, contrast = _fit_errors(fits, channels, model, velocity, settings)
    x = fits[["target_easting", "target_northing", "depth"]].to_numpy(float)
    kinds = fits["kind"].to_numpy(str)
    emi, mag = np.flatnonzero(kinds == "emi"), np.flatnonzero(kinds == "mag")
    pairs = match_fits(
        [(x[i, :2], cov[i, :2, :2]) for i in emi], [(x[j, :2], cov[j, :2, :2]) for j in mag]
    )
    groups = [(int(emi[i]), int(mag[j])) for i, j in pairs]
    paired = {g for pair in groups for g in pair}
    groups += [(int(i), None) for i in emi if int(i) not in paired]
    groups += [(None, int(j)) for j in mag if int(j) not in paired]
    records = [_target(fits, g, x, cov, noise, own, snr, heights) for g in groups]
    table = pd.DataFrame.from_records(records)
    table["signal_to_misfit"] = [
        float(np.nanmax([contrast[i] for i in g if i is not None]))
        if np.isfinite([contrast[i] for i in g if i is not None]).any()
        else np.nan
        for g in groups
    ]
    # one channel's fit no stronger than the pick threshold over what the fits left
    weak = (table["channels"] != "emi+mag") & (table["signal_to_misfit"] < settings.n_sigma)
    table["status"] = np.where(weak, LOW_CONFIDENCE, LISTED)
    # target ids in the order of the first fit (EMI-seen by EMI fit id, then magnetic-only)
    first = np.where(
        table["emi_fit_id"].notna(), table["emi_fit_id"], 1e12 + table["mag_fit_id"].fillna(0)
    )
    table = table.iloc[np.argsort(first, kind="stable")].reset_index(drop=True)
    table["target_id"] = [f"T{k + 1:04d}" for k in range(len(table))]
    order = np.lexsort(
        (
            np.arange(len(table)),
            -table["size"].fillna(-np.inf),
            table["toi_class"],
            table["status"] != LISTED,
        )
    )
    table = table.iloc[order].reset_index(drop=True)
    table["rank"] = np.arange(1, len(table) + 1)
    table["latitude"], table["longitude"] = _latlon(table["easting_m"], table["northing_m"], crs)
    table["crs"] = "" if crs is None else _crs_name(crs)
    for col in ("emi_fit_id", "mag_fit_id"):
        table[col] = table[col].astype("Int64")
    return table[list(DIGLIST_COLUMNS)]


def _crs_name(crs):
    from pyproj import CRS

    crs = CRS.from_user_input(crs)
    code = crs.to_epsg()
    return f"EPSG:{code}" if code else crs.name


def _target(fits, group, x, cov, noise, own, snr, heights):
    """One dig-list record from an (emi row, mag row) group (either may be None)."""
    present = [i for i in group if i is not None]
    if len(present) == 2:
        position, covariance = _merge([x[i] for i in present], [noise[i] for i in present],
                                      [cov[i] for i in present])  # fmt: skip
        fit_only = np.linalg.pinv(sum(np.linalg.pinv(own[i][:2, :2]) for i in present))
        distance = float(np.hypot(*(x[present[0], :2] - x[present[1], :2])))
    else:
        (i,) = present
        position, covariance, fit_only, distance = x[i], cov[i], own[i][:2, :2], np.nan
    emi_row, mag_row = (fits.iloc[i] if i is not None else None for i in group)
    toi, probability = _toi(emi_row) if emi_row is not None else ("unknown", np.nan)
    sizes = []
    for i in present:
        kind = fits["kind"].iloc[i]
        h = heights[kind]
        sizes.append(
            np.log10(max(snr[i], 1e-12)) + _DEPTH_POWER[kind] * np.log10((x[i, 2] + h) / h)
        )
    sd = np.sqrt(np.clip(np.diag(covariance), 0, None))

    def field(row, name):
        return (
            float(row[name]) if row is not None and name in row and pd.notna(row[name]) else np.nan
        )

    return {
        "easting_m": float(position[0]),
        "northing_m": float(position[1]),
        "easting_sd_m": float(sd[0]),
        "northing_sd_m": float(sd[1]),
        "depth_m": float(position[2]),
        "depth_sd_m": float(sd[2]),
        "radius_95_m": radius_95(covariance[:2, :2]),
        "radius_95_fit_m": radius_95(fit_only),
        "channels": "+".join(
            k for k, i in zip(("emi", "mag"), group, strict=True) if i is not None
        ),
        "toi": toi,
        "toi_class": _TOI_ORDER[toi],
        "toi_probability": probability,
        "m2_m1": field(emi_row, "m2_m1"),
        "decay_rate": field(emi_row, "decay_rate"),
        "snr": float(np.nanmax([snr[i] for i in present]))
        if np.isfinite([snr[i] for i in present]).any()
        else np.nan,
        "size": float(np.nanmax(sizes)) if np.isfinite(sizes).any() else np.nan,
        "emi_fit_id": field(emi_row, "fit_id"),
        "mag_fit_id": field(mag_row, "fit_id"),
        "match_distance_m": distance,
        "emi_misfit": field(emi_row, "misfit"),
        "mag_misfit": field(mag_row, "misfit"),
        "emi_coherence": field(emi_row, "coherence"),
        "mag_coherence": field(mag_row, "coherence"),
    }
