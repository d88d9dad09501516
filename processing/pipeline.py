"""The whole job on one survey: correct, grid each channel, pick, fit, ready to export.

:func:`process_survey` is what ``cartgps process``, the report notebook and the
panels all run; it holds no science of its own, only the order of the steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .errors import ColumnError, SurveyError

__all__ = [
    "DEDUPE_DISTANCE",
    "DEFAULT_SPACING",
    "FIT_RADIUS",
    "EMI_SEPARATION",
    "MIN_COHERENCE",
    "MIN_SIGNAL",
    "PICK_N_SIGMA",
    "ProcessResult",
    "fits_table",
    "process_survey",
    "remove_level",
]

#: Grid cell size (m) when none is given: a fifth of a typical 0.5 m pass spacing.
DEFAULT_SPACING = 0.1
#: Data within this distance (m) of a pick are fitted, with one dipole seeded at every
#: pick inside the window (magnetic windows are a quarter larger: 1/r³ anomalies are wider).
FIT_RADIUS = 1.0
#: Picking threshold of :func:`process_survey`, in instrument-noise standard deviations.
PICK_N_SIGMA = 6.0
#: Two fits of one channel closer than this (m) are one target (the better-centred is kept).
DEDUPE_DISTANCE = 0.3
#: Depth bounds (m) of the fits; a fit at a bound is dropped (nothing a cart sees).
FIT_DEPTH_BOUNDS = (0.05, 3.0)
#: Rounds of picking the fits' residual for targets the first picks missed.
RESIDUAL_ROUNDS = 1
#: Fits explaining less than this share of their window's variance are flagged unreliable.
MIN_COHERENCE = 0.8
#: EMI picking separation (m): close pairs (0.6 m apart) keep a peak each; BIC drops extras.
EMI_SEPARATION = 0.5
#: Dipoles whose largest predicted signal in their window is below this many noise
#: standard deviations are dropped (they fit wiggles, not targets).
MIN_SIGNAL = 3.0
#: Data error besides the instrument noise, as a fraction of the reading: position
#: errors of a few centimetres misfit a strong, shallow anomaly by several per cent,
#: far more than the noise. Used by the group refinement's weights; 0 (off) because
#: 0.05 for EMI gained nothing on benchmarks/bench_targets.py.
RELATIVE_ERROR = {"emi": 0.0, "mag": 0.0}
#: Channels whose window fits are refined jointly in groups (magnetic window fits left
#: unrefined scored 0.70 on benchmarks/bench_targets.py, group-refined 0.58).
REFINE_KINDS = ("emi",)


@dataclass(eq=False)
class ProcessResult:
    """Everything :func:`process_survey` made.

    Attributes
    ----------
    survey : Survey
    correction : Correction
    grids : dict of str to Grid
        One grid per processed channel (background removed).
    anomalies : pandas.DataFrame
        One row per pick: ``kind`` (``emi``/``mag``), ``channel``, ``anomaly_id``,
        ``group_id`` (picks fitted together), ``easting``, ``northing`` (m), ``value``.
    fits : pandas.DataFrame
        One row per fitted dipole (see :func:`fits_table`).
    parameters : dict
        Every parameter used, for provenance.
    """

    survey: object
    correction: object
    grids: dict = field(default_factory=dict)
    anomalies: pd.DataFrame = field(default_factory=pd.DataFrame)
    fits: pd.DataFrame = field(default_factory=pd.DataFrame)
    parameters: dict = field(default_factory=dict)


def _channel_values(survey, channel):
    if channel not in survey.table.columns:
        raise ColumnError(
            f"the survey has no channel '{channel}'",
            path=survey.source,
            column=channel,
            fix=f"choose one of: {', '.join(map(str, survey.channels)) or '(no numeric channel)'}",
        )
    values = pd.to_numeric(survey.table[channel], errors="coerce").to_numpy(float)
    if np.isfinite(values).sum() < 10:
        raise ColumnError(
            f"channel '{channel}' has fewer than 10 numeric readings",
            path=survey.source,
            column=channel,
            fix="check the channel name",
        )
    return values


def _groups(easting, northing, radius):
    """Label picks whose fit windows overlap (closer than 2 radius) with one group id."""
    n = len(easting)
    group = np.arange(n)
    for i in range(n):
        for j in range(i + 1, n):
            if np.hypot(easting[i] - easting[j], northing[i] - northing[j]) < 2 * radius:
                old, new = group[j], group[i]
                group[group == old] = new
    _, labels = np.unique(group, return_inverse=True)
    return labels


def fits_table(rows):
    """Tidy one row per dipole from a list of (meta, DipoleFit, n_dipoles) tuples.

    Columns: ``kind``, ``channel``, ``group_id``, ``n_dipoles``, ``target_easting``,
    ``target_northing``, ``depth`` (m), the model parameters and their 1-σ
    uncertainties (``<name>_sd``), ``misfit``, ``coherence``, ``n_points``,
    ``m2_m1`` (EMI) and ``converged``; any other key of ``meta`` (e.g.
    ``anomaly_id``, ``reliable``) becomes a column too.
    """
    records = []
    for meta, fit, n_dipoles in rows:
        rec = dict(meta)
        rec["n_dipoles"] = n_dipoles
        for name, value in fit.parameters.items():
            rec[name] = float(value)
        for name, value in fit.uncertainties.items():
            rec[f"{name}_sd"] = float(value)
        rec.update(
            misfit=float(fit.misfit),
            coherence=float(fit.coherence),
            n_points=int(fit.n_points),
            m2_m1=float(fit.m2_m1) if fit.m2_m1 is not None else np.nan,
            converged=bool(fit.converged),
        )
        records.append(rec)
    return pd.DataFrame.from_records(records)


def remove_level(values, *, line=None, min_per_line=50):
    """Subtract the anomaly-free background level, per line when lines are given.

    The level is :func:`processing.targets.background_level` (sigma-clipped
    median), so anomalies covering much of a line or survey do not lift it as they
    lift a plain median. Lines with fewer than ``min_per_line`` readings take the
    survey-wide level.

    Parameters
    ----------
    values : array_like
        Readings (mV or nT); NaN stay NaN.
    line : array_like, optional
        Line label per reading.
    min_per_line : int
        Fewest readings for a line of its own level.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> v = np.r_[np.full(60, 50000.0), 50000.0 + np.linspace(0, 300, 40)]
    >>> float(np.median(remove_level(v)[:60]))
    0.0
    """
    from .targets import background_level

    v = np.asarray(values, float)
    out = np.full(v.shape, np.nan)
    ok = np.isfinite(v)
    level, _ = background_level(v[ok])
    out[ok] = v[ok] - level
    if line is None:
        return out
    labels = np.asarray(line)
    for label in pd.unique(labels[ok]):
        member = ok & (labels == label)
        if member.sum() >= min_per_line:
            out[member] = v[member] - background_level(v[member])[0]
    return out


def _fit_windows(
    kind, east, north, height, clean, found, *, radius, max_dipoles, fit_kwargs, sweeps=1
):
    """One joint fit per pick: data within ``radius``, a dipole seeded at each pick there.

    Each window keeps the dipoles whose nearest pick is its own (or that no pick
    is near). Windows overlap anomalies of picks outside them, so the fits are
    repeated (``sweeps``) with the current dipoles of the other windows
    subtracted from the data first (backfitting). Returns (meta, DipoleFit,
    n_dipoles) rows, one per target.
    """
    from .dipole_fit import fit_seeded

    pe, pn = found.easting.to_numpy(float), found.northing.to_numpy(float)
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    owned = [[] for _ in range(len(found))]
    for sweep in range(sweeps):
        for i in range(len(found)):
            distance = np.hypot(east - pe[i], north - pn[i])
            near = np.flatnonzero(ok & (distance <= radius))
            if near.size < 30:
                owned[i] = []
                continue
            between = np.hypot(pe - pe[i], pn - pn[i])
            inside = np.flatnonzero(between <= radius)
            inside = inside[np.argsort(between[inside])][:max_dipoles]
            data = clean[near].copy()
            if sweep:
                others = np.flatnonzero(between <= 3.0 * radius + 1.0)
                for j in set(others.tolist()) - set(inside.tolist()):
                    for _, fit, _ in owned[j]:
                        data -= fit.predict(east[near], north[near], float(height))
            multi = fit_seeded(
                kind,
                east[near],
                north[near],
                np.full(near.size, float(height)),
                data,
                np.column_stack([pe[inside], pn[inside]]),
                max_extra=1 if len(inside) < max_dipoles else 0,
                seed=i + 1000 * sweep,
                **fit_kwargs,
            )
            kept = []
            for fit in multi.dipoles:
                p = fit.parameters
                fe, fn = p["target_easting"], p["target_northing"]
                to_picks = np.hypot(pe - fe, pn - fn)
                owner = int(np.argmin(to_picks))
                offset = float(to_picks[i])
                if offset > radius or (owner != i and to_picks[owner] <= 0.5 * radius):
                    continue  # outside, or another window centres on it
                if not _acceptable(fit):
                    continue  # unphysical: the data do not hold the target
                meta = {
                    "anomaly_id": int(found.anomaly_id.iloc[i]),
                    "group_id": int(found.group_id.iloc[i]),
                    "offset": offset,
                    "reliable": bool(fit.coherence >= MIN_COHERENCE and fit.converged),
                }
                kept.append((meta, fit, multi.n_dipoles))
            owned[i] = kept
    return _dedupe([row for rows in owned for row in rows])


def _acceptable(fit):
    """Whether a fit is physical: depth off its bounds, position and depth constrained."""
    p, sd = fit.parameters, fit.uncertainties
    low, high = FIT_DEPTH_BOUNDS
    at_bound = not (low + 0.01 * low < p["depth"] < high - 0.01 * high)
    finite = all(np.isfinite(sd[k]) for k in ("target_easting", "target_northing", "depth"))
    return finite and not at_bound


def _refine(kind, east, north, height, clean, rows, radius, fit_kwargs):
    """Refine every window's dipoles jointly over the data near any of them."""
    from .dipole_fit import refine_joint

    if not rows:
        return rows
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    near = np.zeros(east.shape, bool)
    for _, fit, _ in rows:
        p = fit.parameters
        near |= np.hypot(east - p["target_easting"], north - p["target_northing"]) <= radius
    near &= ok
    if near.sum() <= 10 * len(rows):
        return rows
    joint = refine_joint(
        kind,
        east[near],
        north[near],
        np.full(near.sum(), float(height)),
        clean[near],
        [fit for _, fit, _ in rows],
        **fit_kwargs,
    )
    out = []
    for (meta, old, n_dipoles), fit in zip(rows, joint, strict=True):
        moved = np.hypot(
            fit.parameters["target_easting"] - old.parameters["target_easting"],
            fit.parameters["target_northing"] - old.parameters["target_northing"],
        )
        if not _acceptable(fit) or moved > 0.5 * radius:
            fit = old  # the joint fit lost it: keep the window's
        meta = dict(meta, reliable=bool(fit.coherence >= MIN_COHERENCE and fit.converged))
        out.append((meta, fit, n_dipoles))
    return out


def _window(east, north, ok, centres, radius):
    """Indices of the usable data within ``radius`` of any of ``centres``."""
    near = np.zeros(east.shape, bool)
    for e0, n0 in centres:
        near |= np.hypot(east - e0, north - n0) <= radius
    return np.flatnonzero(near & ok)


def _model_at(fits, east, north, height):
    total = np.zeros(east.shape)
    for fit in fits:
        total += fit.predict(east, north, np.full(east.shape, float(height)))
    return total


def _position(fit):
    return fit.parameters["target_easting"], fit.parameters["target_northing"]


def _errors(data, noise, relative=0.0):
    """Per-datum standard deviation: instrument noise and a relative (position) error."""
    base = noise if np.isfinite(noise) and noise > 0 else max(1e-3 * np.abs(data).max(), 1e-12)
    return np.sqrt(base**2 + (relative * np.abs(data)) ** 2)


def _keep_strong(fits, east, north, height, noise):
    """The physical fits whose predicted signal somewhere in the window is clearly above noise."""
    kept = []
    for fit in fits:
        if not _acceptable(fit):
            continue
        peak = np.max(np.abs(fit.predict(east, north, np.full(east.shape, float(height)))))
        if np.isfinite(noise) and peak < MIN_SIGNAL * noise:
            continue
        kept.append(fit)
    return kept


def _refine_cluster(kind, east, north, height, data, index, fits, noise, fit_kwargs, noise_sd=None):
    """Refine one cluster's dipoles jointly on its window; keep the old ones if worse."""
    from .dipole_fit import refine_joint

    noise_sd = noise if noise_sd is None else noise_sd
    if not fits or index.size <= 10 * len(fits):
        return fits
    e, n = east[index], north[index]
    sd = _errors(data, noise_sd, RELATIVE_ERROR[kind])
    before = (data - _model_at(fits, e, n, height)) / sd
    try:
        joint = refine_joint(
            kind,
            e,
            n,
            np.full(index.size, float(height)),
            data,
            fits,
            noise=sd,
            **fit_kwargs,
        )
    except (ValueError, np.linalg.LinAlgError):
        return fits
    after = (data - _model_at(joint, e, n, height)) / sd
    if not float(after @ after) < float(before @ before):
        return fits
    out = []
    for old, fit in zip(fits, joint, strict=True):
        moved = np.hypot(*(np.subtract(_position(fit), _position(old))))
        out.append(fit if _acceptable(fit) and moved < 0.5 else old)
    return _keep_strong(out, e, n, height, noise)


def _pick_options(kind):
    return {"min_separation": EMI_SEPARATION} if kind == "emi" else {}


def _refine_groups(kind, east, north, height, clean, rows, radius, noise, fit_kwargs):
    """Refine the dipoles jointly group by group (chains of fits closer than ``radius``).

    Small joint problems instead of one over the survey: each group's window is the
    data within ``radius`` of its dipoles (other groups' models are not subtracted:
    a spurious dipole of one group would then corrupt its neighbours' data).
    """
    if not rows or kind not in REFINE_KINDS:
        return rows
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    fe = np.array([_position(f)[0] for _, f, _ in rows])
    fn = np.array([_position(f)[1] for _, f, _ in rows])
    labels = _groups(fe, fn, 0.5 * radius)
    fits = [f for _, f, _ in rows]
    for label in np.unique(labels):
        member = np.flatnonzero(labels == label)
        index = _window(east, north, ok, list(zip(fe[member], fn[member], strict=True)), radius)
        if index.size <= 10 * member.size:
            continue
        data = clean[index]
        group = [fits[j] for j in member]
        refined = _refine_cluster(
            kind, east, north, height, data, index, group, np.nan, fit_kwargs, noise_sd=noise
        )
        if len(refined) == len(group):
            for j, fit in zip(member, refined, strict=True):
                fits[j] = fit
    out = []
    for (meta, _, n_dipoles), fit in zip(rows, fits, strict=True):
        meta = dict(meta, reliable=bool(fit.coherence >= MIN_COHERENCE and fit.converged))
        out.append((meta, fit, n_dipoles))
    return out


def _dedupe(rows, distance=DEDUPE_DISTANCE):
    """Drop fits within ``distance`` of a better-centred fit of the same channel."""
    order = sorted(
        range(len(rows)), key=lambda k: (not rows[k][0]["reliable"], rows[k][0]["offset"])
    )
    kept = []
    for k in order:
        p = rows[k][1].parameters
        if all(
            np.hypot(
                p["target_easting"] - rows[j][1].parameters["target_easting"],
                p["target_northing"] - rows[j][1].parameters["target_northing"],
            )
            > distance
            for j in kept
        ):
            kept.append(k)
    return [rows[k] for k in sorted(kept)]


def process_survey(
    survey,
    *,
    emi_channel=None,
    emi_height=0.4,
    mag_channel=None,
    mag_height=0.3,
    field_inclination=None,
    field_declination=None,
    spacing=DEFAULT_SPACING,
    method="auto",
    fit_radius=FIT_RADIUS,
    max_dipoles=3,
    progress=None,
    n_sigma=PICK_N_SIGMA,
    residual_rounds=RESIDUAL_ROUNDS,
    antenna_height=None,
    antenna_offset=None,
):
    """Correct a survey, grid its channels, pick anomalies and fit dipoles.

    Per channel: the background level is removed (sigma-clipped, per line); the
    instrument noise is measured from along-track second differences of the
    readings; the grid is picked at ``n_sigma`` times that noise (magnetic lobes
    of one dipole merged into one pick); then for every pick the scattered data
    within ``fit_radius`` of it, at the corrected positions, are fitted with one
    dipole seeded at each pick in that window (plus one more if the data support
    it, and fewer if they do not, by BIC). Each window reports the dipoles nearest
    its own pick, fits of one target from two windows are merged, and fits whose
    depth sits at a bound or is unconstrained are dropped.

    Parameters
    ----------
    survey : Survey
        As read by :func:`processing.read_survey`.
    emi_channel, mag_channel : str, optional
        Input columns of the EMI (mV) and total-field magnetic (nT) readings;
        either may be absent, not both.
    emi_height, mag_height : float
        Sensor heights above the ground (m).
    field_inclination, field_declination : float, optional
        Earth's field direction (degrees), needed for a magnetic channel.
    spacing : float
        Grid cell size (m).
    method : str
        Position correction (see :func:`processing.correct`).
    fit_radius : float
        Data within this distance (m) of a pick are fitted (magnetics: 1.25 times).
    max_dipoles : int
        Most dipoles fitted jointly in one window.
    antenna_height, antenna_offset : optional
        Mast geometry for the tilt correction (see :func:`processing.correct`).
    progress : callable, optional
        Called as ``progress(fraction, message)``.
    n_sigma : float
        Picking threshold in noise standard deviations.
    residual_rounds : int
        Rounds of picking and fitting what the fits leave unexplained.

    Returns
    -------
    ProcessResult
        ``fits`` also has ``anomaly_id`` (the pick whose window fitted it),
        ``offset`` (m from that pick) and ``reliable`` (coherence at least
        :data:`MIN_COHERENCE` and converged).
    """
    from .correction import correct
    from .gridding import grid
    from .targets import noise_level, pick

    report = progress if callable(progress) else (lambda fraction, message: None)
    if emi_channel is None and mag_channel is None:
        raise SurveyError(
            "no channel to process",
            path=survey.source,
            fix="name --emi-channel and/or --mag-channel",
        )
    if mag_channel is not None and (field_inclination is None or field_declination is None):
        raise SurveyError(
            "a magnetic channel needs the Earth's field direction",
            path=survey.source,
            fix="give --field-inclination DEG and --field-declination DEG",
        )
    report(0.0, "correcting positions")
    correction = correct(
        survey, method, antenna_height=antenna_height, antenna_offset=antenna_offset
    )
    east, north = correction.easting, correction.northing
    line = survey.get("line")
    channels = [
        (kind, ch, height)
        for kind, ch, height in (("emi", emi_channel, emi_height), ("mag", mag_channel, mag_height))
        if ch is not None
    ]
    grids, picks, fit_rows = {}, [], []
    for k, (kind, channel, height) in enumerate(channels):
        values = _channel_values(survey, channel)
        ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(values)
        clean = np.full(values.shape, np.nan)
        clean[ok] = remove_level(values[ok], line=None if line is None else np.asarray(line)[ok])
        noise = noise_level(values[ok])
        report(0.2 + 0.8 * k / len(channels), f"gridding {channel}")
        g = grid(east[ok], north[ok], clean[ok], spacing=spacing, crs=survey.crs, channel=channel)
        grids[channel] = g
        found = pick(g, kind=kind, noise=noise, n_sigma=n_sigma, **_pick_options(kind))
        found["group_id"] = _groups(found.easting.to_numpy(), found.northing.to_numpy(), fit_radius)
        found.insert(0, "channel", channel)
        found.insert(0, "kind", kind)
        picks.append(found)
        report(0.2 + 0.8 * (k + 0.5) / len(channels), f"fitting {len(found)} {channel} anomalies")
        fit_kwargs = {"bounds": {"depth": FIT_DEPTH_BOUNDS}}
        if kind == "mag":
            fit_kwargs.update(
                field_inclination=field_inclination, field_declination=field_declination
            )
        rows = _fit_windows(
            kind,
            east,
            north,
            height,
            clean,
            found,
            radius=fit_radius * (1.25 if kind == "mag" else 1.0),
            max_dipoles=max_dipoles,
            fit_kwargs=fit_kwargs,
        )
        rows = _refine_groups(kind, east, north, height, clean, rows, fit_radius, noise, fit_kwargs)
        for _ in range(residual_rounds):
            # anomalies the fits leave unexplained: unresolved neighbours, missed picks
            model = np.zeros(east.shape)
            for _, fit, _ in rows:
                model[ok] += fit.predict(east[ok], north[ok], float(height))
            residual = np.where(ok, clean - model, np.nan)
            rg = grid(east[ok], north[ok], residual[ok], spacing=spacing, channel=channel)
            more = pick(rg, kind=kind, noise=noise, n_sigma=n_sigma, **_pick_options(kind))
            if more.empty:
                break
            more["anomaly_id"] += int(found.anomaly_id.max()) + 1 if len(found) else 0
            more["group_id"] = -1
            extra = _fit_windows(
                kind,
                east,
                north,
                height,
                residual,
                more,
                radius=fit_radius * (1.25 if kind == "mag" else 1.0),
                max_dipoles=max_dipoles,
                fit_kwargs=fit_kwargs,
            )
            if not extra:
                break
            rows = _refine_groups(
                kind, east, north, height, clean, rows + extra, fit_radius, noise, fit_kwargs
            )
        rows = _dedupe([row for row in rows if _acceptable(row[1])])
        for meta, fit, n_dipoles in rows:
            fit_rows.append(({"kind": kind, "channel": channel, **meta}, fit, n_dipoles))
    report(1.0, "done")
    anomalies = pd.concat(picks, ignore_index=True) if picks else pd.DataFrame()
    parameters = {
        "method": correction.method,
        "emi_channel": emi_channel,
        "emi_height": emi_height,
        "mag_channel": mag_channel,
        "mag_height": mag_height,
        "field_inclination": field_inclination,
        "field_declination": field_declination,
        "spacing": spacing,
        "fit_radius": fit_radius,
        "max_dipoles": max_dipoles,
        "n_sigma": n_sigma,
        "residual_rounds": residual_rounds,
    }
    return ProcessResult(survey, correction, grids, anomalies, fits_table(fit_rows), parameters)
