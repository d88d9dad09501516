"""The whole job on one survey: correct, grid each channel, pick, fit, ready to export.

:func:`process_survey` is what ``cartgps process``, the report notebook and the
panels all run; it holds no science of its own, only the order of the steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .._progress import as_progress
from .._validation import check_grid_area, check_process_options
from ..anomalies._gridding import DEFAULT_MAX_DISTANCE, Grid
from ..anomalies._targets import background_level

__all__ = [
    "CLOSE_DISTANCE",
    "CLOSE_MAX",
    "DEDUPE_DISTANCE",
    "DEFAULT_SPACING",
    "FIT_RADIUS",
    "GROUP_DISTANCE",
    "EMI_SEPARATION",
    "MIN_COHERENCE",
    "MODEL_REACH",
    "MIN_SIGNAL",
    "PICK_N_SIGMA",
    "POSITION_ERROR",
    "REFINE_KINDS",
    "WEIGHTED_KINDS",
    "AnomalyFits",
    "ProcessResult",
    "SWEEPS",
    "data_errors",
    "fit_anomalies",
    "fit_radius_of",
    "fits_table",
    "grid_channel",
    "levelled_readings",
    "pick_anomalies",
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
#: Two fits of one channel closer than this (m) are one target (the stronger is kept).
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
#: Position error (m, per axis) left after the correction, per channel kind, for
#: :func:`data_errors`: the corrected tracks of the simulator's carts are off by
#: 1-3 cm, and over a strong shallow target that misfits the data far beyond the
#: instrument noise. Residual peaks are picked in units of those errors, so that such
#: misfits are not taken for missed targets.
POSITION_ERROR = {"emi": 0.01, "mag": 0.02}
#: Channel kinds whose fits are weighted by :func:`data_errors` ("effective
#: variance"). They make the EMI fits closer to the truth; the magnetic fits are not
#: weighted, since the weights also blind a fit to the steep flanks that fix a 1/r³
#: anomaly's depth.
WEIGHTED_KINDS = ("emi",)
#: Sweeps of :func:`_fit_channel`: each group refitted with its neighbours' model removed.
SWEEPS = 2
#: Picks closer than this many fit radii are fitted jointly (a group); farther ones
#: only through the sweeps, which keeps each joint fit small.
GROUP_DISTANCE = 1.2
#: Fits closer than this (m) are refitted together by the joint position search.
CLOSE_DISTANCE = 1.2
#: Most fits refitted together that way.
CLOSE_MAX = 3
#: Channel kinds whose close fits are refitted so. Magnetic groups keep their fits:
#: there the refit makes them worse, since a 1/r³ window also holds tails of farther
#: targets and extra dipoles, and a deep dipole soaking those up fits the window better
#: (by more than 30 % of the residual, so no acceptance threshold separates it) than
#: the true pair.
REFINE_KINDS = ("emi",)
#: Each dipole's model is evaluated this far (m) from it when removed from other
#: groups' data: a 1 m deep EMI target still gives a quarter of its peak 1.5 m away.
MODEL_REACH = 4.0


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


def _groups(easting, northing, radius):
    """Label picks whose fit windows overlap (closer than 2 radius) with one group id.

    The groups are the connected components of the graph of such pairs; they are
    numbered in the order of their first pick.

    Examples
    --------
    >>> _groups(np.array([0.0, 5.0, 0.5, 1.2]), np.zeros(4), 0.4).tolist()
    [0, 1, 0, 0]
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    east, north = np.asarray(easting, float), np.asarray(northing, float)
    n = east.size
    if n == 0:
        return np.zeros(0, int)
    # a hair wider than the rule, which the exact distances below then apply strictly
    pairs = cKDTree(np.column_stack([east, north])).query_pairs(
        2 * radius * (1 + 1e-9), output_type="ndarray"
    )
    i, j = pairs[:, 0], pairs[:, 1]
    close = np.hypot(east[i] - east[j], north[i] - north[j]) < 2 * radius
    graph = coo_matrix((np.ones(int(close.sum())), (i[close], j[close])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.astype(int)


def _link(found, distance):
    """Group ids of picks chained by gaps under ``distance`` (m)."""
    return _groups(found.easting.to_numpy(), found.northing.to_numpy(), 0.5 * distance)


def _join(found, more, distance):
    """Group ids of new picks: their nearest old pick's if closer than ``distance``, else new.

    Old groups are never merged: a residual pick between two groups would otherwise
    chain them into one large joint fit.
    """
    pe, pn = found.easting.to_numpy(float), found.northing.to_numpy(float)
    fresh = _link(more, distance) + (int(found.group_id.max()) + 1 if len(found) else 0)
    out = fresh.copy()
    for k, (e0, n0) in enumerate(zip(more.easting, more.northing, strict=True)):
        gap = np.hypot(pe - e0, pn - n0)
        if gap.size and gap.min() < distance:
            out[k] = int(found.group_id.iloc[int(np.argmin(gap))])
    return out


def fits_table(rows):
    """Tidy one row per dipole from a list of (meta, DipoleFit, n_dipoles) tuples.

    Columns: ``kind``, ``channel``, ``group_id``, ``n_dipoles``, ``target_easting``,
    ``target_northing``, ``depth`` (m), the model parameters and their 1-σ
    uncertainties (``<name>_sd``) — the axis as ``axis_inclination`` and
    ``axis_azimuth`` (degrees, ``docs/conventions.md``) —, ``misfit``, ``coherence``, ``n_points``,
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

    The level is :func:`processing.anomalies.background_level` (sigma-clipped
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


def _acceptable(fit):
    """Whether a fit is physical: depth off its bounds, position and depth constrained."""
    p, sd = fit.parameters, fit.uncertainties
    low, high = FIT_DEPTH_BOUNDS
    at_bound = not (low + 0.01 * low < p["depth"] < high - 0.01 * high)
    finite = all(np.isfinite(sd[k]) for k in ("target_easting", "target_northing", "depth"))
    return finite and not at_bound


def _window(east, north, ok, centres, radius):
    """Indices of the usable data within ``radius`` of any of ``centres``."""
    near = np.zeros(east.shape, bool)
    for e0, n0 in centres:
        near |= np.hypot(east - e0, north - n0) <= radius
    return np.flatnonzero(near & ok)


def _position(fit):
    return fit.parameters["target_easting"], fit.parameters["target_northing"]


def _distances(points, fit):
    """Distances (m) from a fit's position to points (rows of easting, northing)."""
    return np.hypot(*(np.asarray(points, float) - np.array(_position(fit))).T)


def _nearest(points, fit):
    """Index of the point (rows of easting, northing) nearest a fit's position."""
    return int(np.argmin(_distances(points, fit)))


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


def data_errors(grid, easting, northing, noise, position_error=0.02):
    """Standard deviation per datum: instrument noise and the position error's effect.

    A position off by δ misreads a datum by about |∇d|·δ ("effective variance"), so
    ``σ² = noise² + (position_error · |∇d|)²`` with the gradient taken from the
    channel's grid. On a strong anomaly's steep flanks a centimetre of position
    error misfits the data by many noise levels; in units of this error such a
    misfit is not a missed target.

    Parameters
    ----------
    grid : Grid
        The gridded channel.
    easting, northing : ndarray
        Data positions (m).
    noise : float
        Instrument noise standard deviation (data units).
    position_error : float
        Position standard deviation per axis (m).

    Returns
    -------
    ndarray
        Standard deviations (data units), finite and positive.

    Examples
    --------
    >>> from processing.anomalies import Grid
    >>> g = Grid(np.tile(np.arange(5.0), (5, 1)), np.arange(5.0), np.arange(4.0, -1, -1), 1.0)
    >>> data_errors(g, np.array([2.0]), np.array([2.0]), 0.03, position_error=0.04).round(3)
    array([0.05])
    """
    values = np.where(np.isfinite(grid.values), grid.values, 0.0)
    d_north, d_east = np.gradient(values, grid.spacing)
    slope = Grid(np.hypot(d_east, d_north), grid.easting, grid.northing, grid.spacing)
    gradient = np.nan_to_num(slope.sample(easting, northing))
    base = noise if np.isfinite(noise) and noise > 0 else 1e-12
    return np.sqrt(base**2 + (position_error * gradient) ** 2)


def _pick_options(kind):
    return {"min_separation": EMI_SEPARATION} if kind == "emi" else {}


def _fit_group(
    kind, east, north, height, data, index, seeds, *, radius, seed, fit_kwargs, noise, sd, max_extra
):
    """Fit one group's window jointly: a dipole seeded at each seed, then BIC prunes or adds.

    ``sd`` (per datum, all data) weights the fit of :data:`WEIGHTED_KINDS`. Returns
    the physical, clearly-above-noise dipoles within the window.
    """
    from ..dipoles import fit_seeded

    if index.size < 30:
        return []
    e, n = east[index], north[index]
    result = fit_seeded(
        kind,
        e,
        n,
        np.full(index.size, float(height)),
        data,
        seeds,
        max_extra=max_extra,
        seed=seed,
        noise=sd[index] if kind in WEIGHTED_KINDS else None,
        **fit_kwargs,
    )
    # one drifted off to the window's edge fits a neighbour's tail
    inside = [fit for fit in result.dipoles if _distances(seeds, fit).min() <= radius]
    return _keep_strong(inside, e, n, height, noise)


def _model_near(fits, east, north, height, index, reach=MODEL_REACH):
    """Sum of the fits' predictions at the points ``index`` (each within ``reach`` m of it)."""
    total = np.zeros(index.size)
    e, n = east[index], north[index]
    for fit in fits:
        fe, fn = _position(fit)
        near = np.hypot(e - fe, n - fn) <= reach
        if near.any():
            total[near] += fit.predict(e[near], n[near], float(height))
    return total


def _fit_channel(
    kind,
    east,
    north,
    height,
    clean,
    found,
    *,
    radius,
    noise,
    sd,
    fit_kwargs,
    sweeps,
    max_extra=1,
    line=None,
    start=((), 0.0),
):
    """Fit every pick group, backfitting the groups and the background level in turn.

    A group is a chain of picks whose windows (data within ``radius`` of a pick)
    overlap; its picks seed one joint fit (:func:`processing.dipoles.fit_seeded`:
    two targets under one pick get a dipole each, a pick the data do not need is
    pruned, both by BIC). Deep targets reach past their group's window, so each
    sweep refits every group on its data minus the other groups' current model,
    seeded at its current dipoles, then re-estimates the background level from
    what all the fits leave (the level first removed is lifted by dense anomalies).

    The level is re-estimated per line when ``line`` labels are given (drift between
    lines), from the residual: over dense anomalies a line's raw readings hold too
    little background for its level, its residual does not.

    ``start`` is (fits, level) of an earlier call: its fits join the group of their
    nearest pick and seed it.

    Returns
    -------
    (list of DipoleFit, ndarray)
        The fits and the level (per datum) removed on top of ``clean``.
    """
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    labels = found.group_id.to_numpy(int)
    picks = np.column_stack([found.easting.to_numpy(float), found.northing.to_numpy(float)])
    fits = {int(g): [] for g in np.unique(labels)}
    earlier, level = start
    level = np.zeros(east.shape) + level
    for fit in earlier:
        fits[int(labels[_nearest(picks, fit)])].append(fit)
    for sweep in range(sweeps):
        for g in fits:
            seeds = picks[labels == g]
            index = _window(east, north, ok, seeds, radius)
            others = [f for h, group in fits.items() if h != g for f in group]
            data = clean[index] - level[index] - _model_near(others, east, north, height, index)
            if fits[g]:
                # the dipoles found, and any pick none of them explains
                current = np.array([_position(f) for f in fits[g]])
                far = [p for p in seeds if np.hypot(*(current - p).T).min() > DEDUPE_DISTANCE]
                seeds = np.vstack([current, *far]) if far else current
            fits[g] = _fit_group(
                kind,
                east,
                north,
                height,
                data,
                index,
                seeds,
                radius=radius,
                seed=1000 * sweep + g,
                fit_kwargs=fit_kwargs,
                noise=noise,
                sd=sd,
                max_extra=max_extra,
            )
            # a dipole nearer another group's pick is that group's target seen from
            # the edge of this window: the other group fits it
            fits[g] = [f for f in fits[g] if labels[_nearest(picks, f)] == g]
        index = np.flatnonzero(ok)
        everything = [f for group in fits.values() for f in group]
        residual = clean[index] - level[index] - _model_near(everything, east, north, height, index)
        labels_of_line = None if line is None else np.asarray(line)[index]
        level[index] += residual - remove_level(residual, line=labels_of_line)
    return [f for group in fits.values() for f in group], level


def _refine_close(kind, east, north, height, clean, level, fits, *, radius, sd, fit_kwargs):
    """Refit fits closer than :data:`CLOSE_DISTANCE` together, with the joint position search.

    A close pair fitted within its group often ends with the stronger target's
    dipole between the two and the weaker one off to the side; the search of
    :func:`processing.dipoles.refine_joint` (``search=True``) moves both over
    position grids with their linear parts solved jointly. Chains of more than
    :data:`CLOSE_MAX` fits are left as they are (the search grows as their square).
    """
    from ..dipoles import cancelling, refine_joint

    if len(fits) < 2:
        return list(fits)
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    points = np.array([_position(f) for f in fits])
    labels = _groups(points[:, 0], points[:, 1], 0.5 * CLOSE_DISTANCE)
    out = list(fits)
    for g in np.unique(labels):
        members = np.flatnonzero(labels == g)
        if not 2 <= members.size <= CLOSE_MAX:
            continue
        index = _window(east, north, ok, points[members], radius)
        if index.size < 30:
            continue
        others = [f for j, f in enumerate(fits) if j not in members]
        data = clean[index] - level[index] - _model_near(others, east, north, height, index)
        flat = (east[index], north[index], np.full(index.size, float(height)))
        before = [fits[j] for j in members]
        joint = refine_joint(
            kind,
            *flat,
            data,
            before,
            noise=sd[index] if kind in WEIGHTED_KINDS else None,
            search=True,
            **fit_kwargs,
        )
        if cancelling(joint, *flat, data) and not cancelling(before, *flat, data):
            continue  # two dipoles with large opposite moments: keep the separate fits
        for j, fit in zip(members, joint, strict=True):
            out[j] = fit
    return out


def _peak_signal(fit, height):
    """Largest |predicted datum| (mV or nT) within half a metre of the fit's position."""
    e0, n0 = _position(fit)
    de, dn = np.meshgrid(np.linspace(-0.5, 0.5, 5), np.linspace(-0.5, 0.5, 5))
    values = fit.predict(e0 + de.ravel(), n0 + dn.ravel(), np.full(de.size, float(height)))
    return float(np.max(np.abs(values)))


def _dedupe(fits, height, distance=DEDUPE_DISTANCE):
    """Drop fits within ``distance`` of a stronger fit of the same channel.

    Two groups may both fit one target, and a joint fit may put a weak dipole next to
    a strong one to soak up a position-error misfit: the stronger is the target.
    The kept fits stay in their given order.
    """
    order = sorted(range(len(fits)), key=lambda k: -_peak_signal(fits[k], height))
    kept = []
    for k in order:
        if all(_distances([_position(fits[j])], fits[k])[0] > distance for j in kept):
            kept.append(k)
    return [fits[k] for k in sorted(kept)]


def levelled_readings(survey, easting, northing, channel):
    """A channel's readings with the survey-wide background level removed, and its noise.

    The first step of every channel in :func:`process_survey` and in the gridding
    and dipole panels. The level is the sigma-clipped one of :func:`remove_level`
    over the whole survey; a level per line is only taken later, from the fits'
    residual (see :func:`fit_anomalies`), since over dense anomalies a line's raw
    readings hold too little background.

    Parameters
    ----------
    survey : Survey
        The survey.
    easting, northing : ndarray
        Corrected positions (m), one per row of the survey.
    channel : str
        Column of the readings (mV or nT).

    Returns
    -------
    clean : ndarray
        Readings minus the level (mV or nT), NaN where the reading or position is missing.
    noise : float
        Instrument noise standard deviation (mV or nT), from along-track second
        differences of the usable readings (:func:`processing.anomalies.noise_level`).
    """
    from ..anomalies._targets import noise_level

    values = survey.readings(channel)
    ok = np.isfinite(easting) & np.isfinite(northing) & np.isfinite(values)
    clean = np.full(values.shape, np.nan)
    clean[ok] = remove_level(values[ok])
    return clean, noise_level(values[ok])


def grid_channel(
    easting,
    northing,
    clean,
    *,
    spacing=DEFAULT_SPACING,
    method="linear",
    max_distance=DEFAULT_MAX_DISTANCE,
    crs=None,
    channel="values",
):
    """Grid a channel's levelled readings (:func:`levelled_readings`) as the pipeline does.

    Parameters
    ----------
    easting, northing : ndarray
        Corrected positions (m).
    clean : ndarray
        Levelled readings from :func:`levelled_readings`; NaN rows are left out.
    spacing : float
        Cell size (m).
    method : str
        Interpolation (:data:`processing.anomalies.GRID_METHODS`).
    max_distance : float or None
        Mask cells farther than this (m) from every datum.
    crs : pyproj.CRS, optional
        Carried to the grid.
    channel : str
        Channel name, carried to the grid.

    Returns
    -------
    Grid
    """
    from ..anomalies._gridding import grid

    ok = np.isfinite(easting) & np.isfinite(northing) & np.isfinite(clean)
    return grid(
        easting[ok],
        northing[ok],
        clean[ok],
        spacing=spacing,
        method=method,
        max_distance=max_distance,
        crs=crs,
        channel=channel,
    )


def fit_radius_of(kind, fit_radius=FIT_RADIUS):
    """Window radius (m) of a channel kind: a quarter larger for magnetics (1/r³ is wider)."""
    return fit_radius * (1.25 if kind == "mag" else 1.0)


def pick_anomalies(kind, channel, grid, noise, *, n_sigma=PICK_N_SIGMA, fit_radius=FIT_RADIUS):
    """Pick a channel's grid and group the picks whose fit windows overlap.

    Parameters
    ----------
    kind : {"emi", "mag"}
        Channel kind.
    channel : str
        Channel name (a column of the result).
    grid : Grid
        The channel's grid (:func:`grid_channel`).
    noise : float
        Instrument noise standard deviation (data units).
    n_sigma : float
        Picking threshold in noise standard deviations.
    fit_radius : float
        Fit window radius (m) before :func:`fit_radius_of`; picks closer than
        :data:`GROUP_DISTANCE` windows are one group.

    Returns
    -------
    pandas.DataFrame
        ``kind``, ``channel``, then the columns of :func:`processing.anomalies.pick`
        and ``group_id``.
    """
    from ..anomalies._targets import pick

    found = pick(grid, kind=kind, noise=noise, n_sigma=n_sigma, **_pick_options(kind))
    found["group_id"] = _link(found, GROUP_DISTANCE * fit_radius_of(kind, fit_radius))
    found.insert(0, "channel", channel)
    found.insert(0, "kind", kind)
    return found


@dataclass(eq=False)
class AnomalyFits:
    """What :func:`fit_anomalies` made of one channel.

    Attributes
    ----------
    picks : pandas.DataFrame
        Every pick (:func:`pick_anomalies`), those of the residual rounds included.
    rows : list of tuple
        ``(meta, DipoleFit, n_dipoles)`` per kept dipole, for :func:`fits_table`.
    level : ndarray
        Level (data units, per datum) removed on top of the levelled readings.
    radius : float
        The fit window radius (m).
    """

    picks: pd.DataFrame
    rows: list
    level: np.ndarray
    radius: float

    @property
    def fits(self):
        """The fits as a table (:func:`fits_table`)."""
        return fits_table(self.rows)


def fit_anomalies(
    kind,
    channel,
    easting,
    northing,
    clean,
    noise,
    grid,
    *,
    height,
    line=None,
    field_inclination=None,
    field_declination=None,
    fit_radius=FIT_RADIUS,
    max_extra=1,
    n_sigma=PICK_N_SIGMA,
    residual_rounds=RESIDUAL_ROUNDS,
    sweeps=SWEEPS,
    picks=None,
    progress=None,
):
    """Pick one channel and fit its anomalies with dipoles: the fitting of :func:`process_survey`.

    The picks are grouped (windows that overlap); each datum is weighted by
    :func:`data_errors` (:data:`WEIGHTED_KINDS`); every group is fitted jointly and
    backfitted ``sweeps`` times with the background level re-estimated per line
    (:func:`_fit_channel`); ``residual_rounds`` times the residual is picked for missed
    targets, which join their nearest group; fits at a depth bound or within
    :data:`DEDUPE_DISTANCE` of a stronger one are dropped; last, close fits of
    :data:`REFINE_KINDS` are refitted together (:func:`_refine_close`).

    Parameters
    ----------
    kind : {"emi", "mag"}
        Channel kind.
    channel : str
        Channel name.
    easting, northing : ndarray
        Corrected positions (m), one per survey row.
    clean, noise
        From :func:`levelled_readings`.
    grid : Grid
        The channel's grid (:func:`grid_channel`); its spacing is the residual grids'.
    height : float
        Sensor height above the ground (m).
    line : array_like, optional
        Line label per row, for the per-line level.
    field_inclination, field_declination : float, optional
        Earth's field direction (degrees), for a magnetic channel.
    fit_radius, max_extra, n_sigma, residual_rounds, sweeps
        As in :func:`process_survey`.
    picks : pandas.DataFrame, optional
        :func:`pick_anomalies` of this grid, when already made.
    progress : callable, optional
        Called as ``progress(fraction, message)``.

    Returns
    -------
    AnomalyFits
    """
    from ..anomalies._gridding import grid as make_grid
    from ..anomalies._targets import pick

    report = progress if callable(progress) else (lambda fraction, message: None)
    east, north = easting, northing
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    if picks is None:
        picks = pick_anomalies(kind, channel, grid, noise, n_sigma=n_sigma, fit_radius=fit_radius)
    found = picks
    radius = fit_radius_of(kind, fit_radius)
    report(0.0, f"fitting {len(found)} {channel} anomalies")
    fit_kwargs = {"bounds": {"depth": FIT_DEPTH_BOUNDS}}
    if kind == "mag":
        fit_kwargs.update(field_inclination=field_inclination, field_declination=field_declination)
    sd = np.full(clean.shape, np.nan)
    sd[ok] = data_errors(grid, east[ok], north[ok], noise, POSITION_ERROR[kind])
    state = ((), 0.0)
    for round_ in range(1 + residual_rounds):
        state = _fit_channel(
            kind,
            east,
            north,
            height,
            clean,
            found,
            radius=radius,
            noise=noise,
            sd=sd,
            fit_kwargs=fit_kwargs,
            sweeps=sweeps if round_ == 0 else 1,
            max_extra=max_extra,
            line=line,
            start=state,
        )
        if round_ == residual_rounds:
            break
        # anomalies the fits leave unexplained: unresolved neighbours, missed picks
        index = np.flatnonzero(ok)
        residual = clean[index] - state[1][index]
        residual -= _model_near(state[0], east, north, height, index)
        # in units of each datum's error: position-error misfits are not targets
        zg = make_grid(east[index], north[index], residual / sd[index], spacing=grid.spacing)
        more = pick(zg, kind=kind, noise=1.0, n_sigma=n_sigma, **_pick_options(kind))
        if more.empty:
            break
        more["anomaly_id"] += int(found.anomaly_id.max()) + 1 if len(found) else 0
        more["group_id"] = _join(found, more, GROUP_DISTANCE * radius)
        found = pd.concat([found, more[found.columns.intersection(more.columns)]])
        found = found.reset_index(drop=True)
    points = found[["easting", "northing"]].to_numpy(float)
    kept = _dedupe([f for f in state[0] if _acceptable(f)], height)
    if kind in REFINE_KINDS:
        kept = _refine_close(
            kind,
            east,
            north,
            height,
            clean,
            state[1],
            kept,
            radius=radius,
            sd=sd,
            fit_kwargs=fit_kwargs,
        )
        kept = [f for f in kept if _acceptable(f)]
    nearest = [_nearest(points, fit) for fit in kept]
    groups = found.group_id.to_numpy(int)[nearest] if kept else np.zeros(0, int)
    rows = []
    for fit, pick_index, group in zip(kept, nearest, groups, strict=True):
        meta = {
            "kind": kind,
            "channel": channel,
            "anomaly_id": int(found.anomaly_id.iloc[pick_index]),
            "group_id": int(group),
            "offset": float(_distances(points[pick_index : pick_index + 1], fit)[0]),
            "reliable": bool(fit.coherence >= MIN_COHERENCE and fit.converged),
        }
        rows.append((meta, fit, int(np.sum(groups == group))))
    return AnomalyFits(found, rows, np.asarray(state[1], float), radius)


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
    max_extra=1,
    progress=None,
    n_sigma=PICK_N_SIGMA,
    residual_rounds=RESIDUAL_ROUNDS,
    sweeps=SWEEPS,
    antenna_height=None,
    antenna_offset=None,
):
    """Correct a survey, grid its channels, pick anomalies and fit dipoles.

    Per channel: the background level is removed (sigma-clipped); the
    instrument noise is measured from along-track second differences of the
    readings; the grid is picked at ``n_sigma`` times that noise (magnetic lobes
    of one dipole merged into one pick); then for every pick the scattered data
    within ``fit_radius`` of it, at the corrected positions, are fitted. Picks whose
    windows overlap form a group, fitted jointly with one dipole seeded at each
    pick (plus up to ``max_extra`` more if the data support them, and fewer if
    they do not, by BIC); every group is refitted ``sweeps`` times on its data
    minus the other groups' model, and the background level is re-estimated, per
    line, from what all fits leave. ``residual_rounds`` times, the residual is gridded and
    picked for targets the fits missed, and their groups refitted. Fits whose
    depth sits at a bound or is unconstrained are dropped, as are fits within
    :data:`DEDUPE_DISTANCE` of a stronger one. Last, EMI fits closer than
    :data:`CLOSE_DISTANCE` are refitted together from a joint position search
    (:func:`processing.dipoles.refine_joint` with ``search=True``).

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
    max_extra : int
        Most dipoles one group's fit may add beyond its picks (targets under one pick).
    antenna_height, antenna_offset : optional
        Mast geometry for the tilt correction (see :func:`processing.correct`).
    progress : None, bool or callable
        None silent, True a ``tqdm.auto`` bar, or ``progress(fraction, message)`` (conventions).
    n_sigma : float
        Picking threshold in noise standard deviations.
    residual_rounds : int
        Rounds of picking and fitting what the fits leave unexplained.
    sweeps : int
        Backfitting sweeps over the groups (1: each group fitted once, alone).

    Returns
    -------
    ProcessResult
        ``fits`` also has ``anomaly_id`` (the pick whose window fitted it),
        ``offset`` (m from that pick) and ``reliable`` (coherence at least
        :data:`MIN_COHERENCE` and converged).

    Raises
    ------
    processing.errors.SurveyError
        Before any work, for options the survey cannot take
        (:func:`processing._validation.check_process_options`): a channel that is
        missing, not numeric, a coordinate, time, line or attitude column, or both
        channels at once; heights, field angles or antenna geometry outside their
        plausible ranges; a spacing the survey's extent cannot take; fixes that cover
        no area (at one point or along one line), which no grid can be made of.
    """
    from ..positioning._correction import correct

    report = as_progress(progress, desc="cartgps process")
    # everything that can be checked is checked before the work starts
    check_process_options(
        survey,
        emi_channel=emi_channel,
        emi_height=emi_height,
        mag_channel=mag_channel,
        mag_height=mag_height,
        field_inclination=field_inclination,
        field_declination=field_declination,
        spacing=spacing,
        method=method,
        antenna_height=antenna_height,
        antenna_offset=antenna_offset,
    )
    report(0.0, "correcting positions")
    correction = correct(
        survey, method, antenna_height=antenna_height, antenna_offset=antenna_offset
    )
    east, north = correction.easting, correction.northing
    # the correction may straighten one noisy pass into a line: no grid then either
    check_grid_area(east, north, spacing, path=survey.source)
    line = survey.get("line")
    channels = [
        (kind, ch, height)
        for kind, ch, height in (("emi", emi_channel, emi_height), ("mag", mag_channel, mag_height))
        if ch is not None
    ]
    grids, picks, fit_rows = {}, [], []
    for k, (kind, channel, height) in enumerate(channels):
        clean, noise = levelled_readings(survey, east, north, channel)
        report(0.2 + 0.8 * k / len(channels), f"gridding {channel}")
        g = grid_channel(east, north, clean, spacing=spacing, crs=survey.crs, channel=channel)
        grids[channel] = g
        fitted = fit_anomalies(
            kind,
            channel,
            east,
            north,
            clean,
            noise,
            g,
            height=height,
            line=line,
            field_inclination=field_inclination,
            field_declination=field_declination,
            fit_radius=fit_radius,
            max_extra=max_extra,
            n_sigma=n_sigma,
            residual_rounds=residual_rounds,
            sweeps=sweeps,
            progress=lambda fraction, message, k=k: report(
                0.2 + 0.8 * (k + 0.5 + 0.5 * fraction) / len(channels), message
            ),
        )
        picks.append(fitted.picks)
        fit_rows.extend(fitted.rows)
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
        "max_extra": max_extra,
        "n_sigma": n_sigma,
        "residual_rounds": residual_rounds,
        "sweeps": sweeps,
    }
    return ProcessResult(survey, correction, grids, anomalies, fits_table(fit_rows), parameters)
