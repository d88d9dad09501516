"""The dipole step: pick anomalies on the grids, fit one or all, data against model."""

from __future__ import annotations

import numpy as np
from traitlets import Any, Dict, Float, Int, Unicode

from processing.channels import guess_channels
from processing.errors import SurveyError

from .base import PanelModel

__all__ = ["DipolesModel", "ALL"]

#: ``selection`` value that fits every anomaly.
ALL = -1


class DipolesModel(PanelModel):
    """Pick anomalies and fit dipoles as :func:`processing.pipeline.process_survey` does.

    Anomalies are picked on the (level-removed) grids at
    :data:`processing.pipeline.PICK_N_SIGMA` times the channel's along-track
    noise; each chosen anomaly is fitted with
    :func:`processing.dipole_fit.fit_seeded` on the data within
    :data:`processing.pipeline.FIT_RADIUS` of it (a quarter more for magnetics),
    one dipole seeded at each pick in that window, and keeps the dipoles whose
    nearest pick is its own.

    Traits
    ------
    emi_channel, mag_channel : str
        Channels of EMI (mV) and total-field (nT) readings; empty for none.
    emi_height, mag_height : float
        Sensor heights above ground (m).
    field_inclination, field_declination : float or None
        Earth's field direction (degrees), for the magnetic channel.
    selection : int
        Row of ``anomalies`` to fit, or :data:`ALL`.
    anomalies : pandas.DataFrame or None
        The picks: ``kind``, ``channel``, ``anomaly_id``, ``easting``, ``northing``, ``value``.
    fits : pandas.DataFrame or None
        One row per fitted dipole (:func:`processing.pipeline.fits_table`).
    windows : dict
        Per fitted anomaly row: ``(easting, northing, data, model)`` of its window.

    Examples
    --------
    >>> m = DipolesModel(emi_channel="EM61")
    >>> m.get_state()["emi_height"]
    0.4
    """

    parameters = (
        "emi_channel",
        "emi_height",
        "mag_channel",
        "mag_height",
        "field_inclination",
        "field_declination",
    )
    depends_on = ("survey", "correction", "grids")

    emi_channel = Unicode("")
    emi_height = Float(0.4)
    mag_channel = Unicode("")
    mag_height = Float(0.3)
    field_inclination = Float(None, allow_none=True)
    field_declination = Float(None, allow_none=True)
    selection = Int(ALL)
    anomalies = Any(None, allow_none=True)
    fits = Any(None, allow_none=True)
    windows = Dict()

    def __init__(self, shared=None, **kwargs):
        super().__init__(shared, **kwargs)
        self.shared.observe(self._survey_changed, names="survey")
        self._survey_changed(None)

    def _survey_changed(self, change):
        survey = self.shared.survey
        if survey is None:
            return
        # the report's guess (processing.channels), so a panel and the report choose alike
        channels = [str(c) for c in survey.channels]
        if self.emi_channel not in channels:
            self.emi_channel = guess_channels(channels).emi or ""
        if self.mag_channel not in channels:
            others = [c for c in channels if c != self.emi_channel]
            self.mag_channel = guess_channels(others).mag or ""
        self.anomalies = self.fits = None
        self.windows = {}

    def get_state(self):
        """Report parameters; an empty channel is None (not processed)."""
        state = super().get_state()
        state["emi_channel"] = self.emi_channel or None
        state["mag_channel"] = self.mag_channel or None
        return state

    def set_state(self, **params):
        """Set report parameters (None channels become empty)."""
        for name in ("emi_channel", "mag_channel"):
            if name in params and params[name] is None:
                params[name] = ""
        super().set_state(**params)

    def _channels(self):
        out = []
        if self.emi_channel:
            out.append(("emi", self.emi_channel, self.emi_height))
        if self.mag_channel:
            if self.field_inclination is None or self.field_declination is None:
                raise SurveyError(
                    "a magnetic channel needs the Earth's field direction",
                    fix="give the field inclination and declination (degrees), "
                    "or clear the magnetic channel",
                )
            out.append(("mag", self.mag_channel, self.mag_height))
        if not out:
            raise SurveyError("no channel to fit", fix="choose an EMI and/or a magnetic channel")
        return out

    def find(self):
        """Pick the anomalies of the chosen channels on their grids.

        Returns
        -------
        pandas.DataFrame
        """
        import pandas as pd

        from processing.pipeline import PICK_N_SIGMA
        from processing.targets import noise_level, pick

        with self.task("picking anomalies"):
            survey = self.shared.require_survey()
            picks = []
            for kind, channel, _ in self._channels():
                grid = self.shared.require_grid(channel)
                noise = noise_level(survey.readings(channel))
                found = pick(grid, kind=kind, noise=noise, n_sigma=PICK_N_SIGMA)
                found = found[["anomaly_id", "easting", "northing", "value"]].copy()
                found.insert(0, "channel", channel)
                found.insert(0, "kind", kind)
                picks.append(found)
            self.anomalies = pd.concat(picks, ignore_index=True)
            self.selection = ALL
            self.fits, self.windows = None, {}
            self.status = f"{len(self.anomalies)} anomalies picked"
        return self.anomalies

    def _fit_one(self, row, survey, correction):
        from processing.dipole_fit import fit_seeded
        from processing.pipeline import FIT_RADIUS, MIN_COHERENCE, remove_level

        kind, channel = row.kind, row.channel
        height = self.emi_height if kind == "emi" else self.mag_height
        radius = FIT_RADIUS * (1.25 if kind == "mag" else 1.0)
        east, north = correction.easting, correction.northing
        values = survey.readings(channel)
        ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(values)
        clean = np.full(values.shape, np.nan)
        line = survey.get("line")
        clean[ok] = remove_level(values[ok], line=None if line is None else np.asarray(line)[ok])
        near = np.flatnonzero(ok & (np.hypot(east - row.easting, north - row.northing) <= radius))
        if near.size < 30:
            return [], None
        same = self.anomalies[self.anomalies.channel == channel]
        pe, pn = same.easting.to_numpy(float), same.northing.to_numpy(float)
        between = np.hypot(pe - row.easting, pn - row.northing)
        inside = np.flatnonzero(between <= radius)
        inside = inside[np.argsort(between[inside])][:3]
        extra = {}
        if kind == "mag":
            extra = dict(
                field_inclination=self.field_inclination,
                field_declination=self.field_declination,
            )
        e, n, d = east[near], north[near], clean[near]
        multi = fit_seeded(
            kind,
            e,
            n,
            np.full(near.size, float(height)),
            d,
            np.column_stack([pe[inside], pn[inside]]),
            max_extra=1 if len(inside) < 3 else 0,
            seed=int(row.anomaly_id) + 1,
            **extra,
        )
        rows, model = [], np.zeros(near.size)
        for fit in multi.dipoles:
            model += fit.predict(e, n, float(height))
            p = fit.parameters
            to_picks = np.hypot(pe - p["target_easting"], pn - p["target_northing"])
            own = int(np.argmin(to_picks)) == int(
                np.flatnonzero(same.anomaly_id == row.anomaly_id)[0]
            )
            if not own:
                continue
            meta = {
                "kind": kind,
                "channel": channel,
                "anomaly_id": int(row.anomaly_id),
                "offset": float(
                    np.hypot(p["target_easting"] - row.easting, p["target_northing"] - row.northing)
                ),
                "reliable": bool(fit.coherence >= MIN_COHERENCE and fit.converged),
            }
            rows.append((meta, fit, multi.n_dipoles))
        return rows, (e, n, d, model)

    def run(self):
        """Fit the selected anomaly (or all of them), picking first if needed.

        Returns
        -------
        pandas.DataFrame
            ``fits``, also handed on as ``shared.fits``.
        """
        from processing.pipeline import fits_table

        if self.anomalies is None:
            self.find()
        with self.task("fitting dipoles"):
            survey = self.shared.require_survey()
            correction = self.shared.require_correction()
            if self.selection == ALL:
                chosen = list(range(len(self.anomalies)))
            elif 0 <= self.selection < len(self.anomalies):
                chosen = [self.selection]
            else:
                raise SurveyError(
                    f"no anomaly {self.selection} (there are {len(self.anomalies)})",
                    fix="choose one from the table, or all",
                )
            rows, windows = [], {}
            for k, i in enumerate(chosen):
                row = self.anomalies.iloc[i]
                self.report(
                    k / max(len(chosen), 1), f"fitting {row.channel} anomaly {row.anomaly_id}"
                )
                got, window = self._fit_one(row, survey, correction)
                rows.extend(got)
                if window is not None:
                    windows[i] = window
            self.windows = windows
            self.fits = fits_table(rows)
            self.shared.anomalies = self.anomalies
            self.shared.fits = self.fits
            self.status = f"{len(self.fits)} dipoles fitted to {len(chosen)} anomalies"
        return self.fits
