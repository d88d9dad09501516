"""The whole job on one survey: correct, grid each channel, pick, fit, ready to export.

:func:`process_survey` is what ``cartgps process``, the report notebook and the
panels all run; it holds no science of its own, only the order of the steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .errors import ColumnError, SurveyError

__all__ = ["DEFAULT_SPACING", "FIT_RADIUS", "ProcessResult", "process_survey", "fits_table"]

#: Grid cell size (m) when none is given: a fifth of a typical 0.5 m pass spacing.
DEFAULT_SPACING = 0.1
#: Data within this distance (m) of a pick are fitted; picks whose windows overlap
#: (closer than twice this) are fitted jointly.
FIT_RADIUS = 1.0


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
    ``m2_m1`` (EMI) and ``converged``.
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
):
    """Correct a survey, grid its channels, pick anomalies and fit dipoles.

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
        Data within this distance (m) of a pick are fitted.
    max_dipoles : int
        Most dipoles fitted jointly to one group of overlapping anomalies.
    progress : callable, optional
        Called as ``progress(fraction, message)``.

    Returns
    -------
    ProcessResult
    """
    from .correction import correct
    from .dipole_fit import fit_multi, remove_background
    from .gridding import grid
    from .targets import pick

    report = progress if callable(progress) else (lambda fraction, message: None)
    if emi_channel is None and mag_channel is None:
        raise SurveyError(
            "no channel to process", path=survey.source,
            fix="name --emi-channel and/or --mag-channel",
        )
    if mag_channel is not None and (field_inclination is None or field_declination is None):
        raise SurveyError(
            "a magnetic channel needs the Earth's field direction",
            path=survey.source,
            fix="give --field-inclination DEG and --field-declination DEG",
        )
    report(0.0, "correcting positions")
    correction = correct(survey, method)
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
        clean[ok] = remove_background(
            values[ok], kind=kind, line=None if line is None else np.asarray(line)[ok]
        )
        report(0.2 + 0.8 * k / len(channels), f"gridding {channel}")
        g = grid(east[ok], north[ok], clean[ok], spacing=spacing, crs=survey.crs, channel=channel)
        grids[channel] = g
        found = pick(g, absolute=(kind == "mag"))
        found["group_id"] = _groups(found.easting.to_numpy(), found.northing.to_numpy(), fit_radius)
        found.insert(0, "channel", channel)
        found.insert(0, "kind", kind)
        picks.append(found)
        for gid, members in found.groupby("group_id"):
            report(
                0.2 + 0.8 * (k + (gid + 1) / max(1, found.group_id.nunique())) / len(channels),
                f"fitting {channel} anomaly group {gid}",
            )
            near = np.zeros(values.shape, bool)
            for row in members.itertuples():
                near |= np.hypot(east - row.easting, north - row.northing) <= fit_radius
            near &= ok
            if near.sum() < 20:
                continue
            kwargs = {}
            if kind == "mag":
                kwargs = dict(field_inclination=field_inclination,
                              field_declination=field_declination)
            multi = fit_multi(
                kind,
                east[near],
                north[near],
                np.full(near.sum(), float(height)),
                clean[near],
                max_dipoles=min(max_dipoles, len(members) + 1),
                seed=int(gid),
                **kwargs,
            )
            meta = {"kind": kind, "channel": channel, "group_id": int(gid)}
            fit_rows.extend((meta, fit, multi.n_dipoles) for fit in multi.dipoles)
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
    }
    return ProcessResult(survey, correction, grids, anomalies, fits_table(fit_rows), parameters)
