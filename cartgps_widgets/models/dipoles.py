"""The dipole step: pick anomalies on the grids, fit one or all, data against model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from traitlets import Any, Dict, Float, Int, Unicode, observe, validate

from processing.anomalies import AnomalySettings, guess_channels
from processing.errors import SurveyError

from .base import PanelModel

__all__ = ["DipolesModel", "ALL", "FIT_SETTINGS"]

#: ``selection`` value that fits every anomaly.
ALL = -1
#: The :class:`processing.anomalies.AnomalySettings` fields this panel tunes, as traits
#: of the same names (those ``process_survey`` takes as arguments, but the spacing,
#: which is the gridding panel's).
FIT_SETTINGS = ("fit_radius", "max_extra", "n_sigma", "residual_rounds", "sweeps")
# the fields that change the picks, not only the fits
_PICK_SETTINGS = ("fit_radius", "n_sigma")
_DEFAULTS = AnomalySettings()


class DipolesModel(PanelModel):
    """Pick anomalies and fit dipoles with :func:`processing.anomalies.fit_anomalies`.

    The step of :func:`processing.workflow.process_survey`, on the grids the
    gridding panel made: picks by :func:`processing.anomalies.pick_anomalies` on the
    level-removed grid, then the pipeline's grouped, weighted, backfitted joint fits
    with their residual rounds, dedupe and close-fit refit. The panel holds no
    science of its own: with the same parameters it gives the report's fits. Fitting
    one anomaly (``selection``) fits its channel so and keeps the dipoles of the
    anomaly's group.

    Traits
    ------
    emi_channel, mag_channel : str
        Channels of EMI (mV) and total-field (nT) readings; empty for none.
    emi_height, mag_height : float
        Sensor heights above ground (m).
    field_inclination, field_declination : float or None
        Earth's field direction (degrees), for the magnetic channel.
    fit_radius, max_extra, n_sigma, residual_rounds, sweeps
        The :class:`processing.anomalies.AnomalySettings` fields of those names
        (:attr:`settings`); a value out of range raises its ValueRangeError. A change
        clears the fits (and, for ``fit_radius`` and ``n_sigma``, the picks).
    selection : int
        Row of ``anomalies`` to fit, or :data:`ALL`.
    anomalies : pandas.DataFrame or None
        The picks: ``kind``, ``channel``, ``anomaly_id``, ``easting``, ``northing``, ``value``.
    fits : pandas.DataFrame or None
        One row per fitted dipole (:func:`processing.anomalies.fits_table`).
    windows : dict
        Per fitted anomaly row: ``(easting, northing, data, model)`` of its window.

    Examples
    --------
    >>> m = DipolesModel(emi_channel="EM61")
    >>> m.get_state()["emi_height"]
    0.4
    >>> DipolesModel(fit_radius=1.2).settings.window_radius("mag")
    1.5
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
    fit_radius = Float(_DEFAULTS.fit_radius)
    max_extra = Int(_DEFAULTS.max_extra)
    n_sigma = Float(_DEFAULTS.n_sigma)
    residual_rounds = Int(_DEFAULTS.residual_rounds)
    sweeps = Int(_DEFAULTS.sweeps)
    selection = Int(ALL)
    anomalies = Any(None, allow_none=True)
    fits = Any(None, allow_none=True)
    windows = Dict()

    def __init__(self, shared=None, **kwargs):
        super().__init__(shared, **kwargs)
        self.shared.observe(self._survey_changed, names="survey")
        self._survey_changed(None)

    @property
    def settings(self):
        """The :class:`processing.anomalies.AnomalySettings` of this panel's traits."""
        return AnomalySettings(**{name: getattr(self, name) for name in FIT_SETTINGS})

    @validate(*FIT_SETTINGS)
    def _check_setting(self, proposal):
        # the settings object's own check, so the panel refuses what process_survey refuses
        replace(self.settings, **{proposal["trait"].name: proposal["value"]})
        return proposal["value"]

    @observe(*FIT_SETTINGS)
    def _setting_changed(self, change):
        if change["name"] in _PICK_SETTINGS:
            self._picks = {}
            self.anomalies = None
        self.fits, self.windows = None, {}

    def _survey_changed(self, change):
        # the full pick tables of find(), by channel, for fit_anomalies
        self._picks = {}
        survey = self.shared.survey
        if survey is None:
            return
        # the report's guess (processing.anomalies), so a panel and the report choose alike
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

        from processing.anomalies import levelled_readings, pick_anomalies

        with self.task("picking anomalies"):
            survey = self.shared.require_survey()
            picks, self._picks = [], {}
            for kind, channel, _ in self._channels():
                grid = self.shared.require_grid(channel)
                correction = self.shared.require_correction()
                _, noise = levelled_readings(
                    survey, correction.easting, correction.northing, channel
                )
                found = pick_anomalies(kind, channel, grid, noise, settings=self.settings)
                self._picks[channel] = found
                picks.append(
                    found[["kind", "channel", "anomaly_id", "easting", "northing", "value"]]
                )
            self.anomalies = pd.concat(picks, ignore_index=True)
            self.selection = ALL
            self.fits, self.windows = None, {}
            self.status = f"{len(self.anomalies)} anomalies picked"
        return self.anomalies

    def _fit_channel(self, kind, channel, height, survey, correction, progress):
        """:func:`processing.anomalies.fit_anomalies` of one channel with this panel's values."""
        from processing.anomalies import fit_anomalies, levelled_readings

        east, north = correction.easting, correction.northing
        clean, noise = levelled_readings(survey, east, north, channel)
        fitted = fit_anomalies(
            kind,
            channel,
            east,
            north,
            clean,
            noise,
            self.shared.require_grid(channel),
            height=height,
            line=survey.get("line"),
            field_inclination=self.field_inclination,
            field_declination=self.field_declination,
            # as process_survey: the position error the correction says it left counts
            settings=self._used(correction),
            picks=self._picks[channel],
            progress=progress,
        )
        return fitted, clean

    def _dig_list(self, survey, correction, evidence, fits):
        """The dig list of the fits of every anomaly, as process_survey makes it."""
        from processing.workflow import survey_targets

        heights = {"emi_height": self.emi_height, "mag_height": self.mag_height}
        return survey_targets(survey, correction, evidence, fits, self._used(correction), heights)

    def _used(self, correction):
        """The settings the fits use: the position error the correction says it left counts."""
        return self.settings.with_position_error(correction.parameters.get("position_error_m"))

    @staticmethod
    def _window(row, fitted, clean, correction, height):
        """(easting, northing, data, model) within the fit radius of a pick, or None."""
        east, north = correction.easting, correction.northing
        near = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
        near &= np.hypot(east - row.easting, north - row.northing) <= fitted.radius
        index = np.flatnonzero(near)
        if index.size == 0:
            return None
        e, n = east[index], north[index]
        model = np.zeros(index.size)
        for _, fit, _ in fitted.rows:
            model += fit.predict(e, n, float(height))
        return e, n, clean[index] - fitted.level[index], model

    def run(self):
        """Fit the selected anomaly (or all of them), picking first if needed.

        Returns
        -------
        pandas.DataFrame
            ``fits``, also handed on as ``shared.fits``. Fitting every anomaly also makes
            the dig list, ``shared.targets`` (:func:`processing.workflow.survey_targets`,
            as ``process`` makes it); one anomaly's fits make none.
        """
        import pandas as pd

        from processing.anomalies import fits_table
        from processing.workflow import fitted_channel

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
            heights = {channel: (kind, height) for kind, channel, height in self._channels()}
            wanted = list(dict.fromkeys(self.anomalies.channel.iloc[chosen]))
            if self.selection == ALL:
                wanted = list(heights)
            # channels picked by find() and still chosen
            wanted = [c for c in wanted if c in heights and c in self._picks]
            rows, windows, picks, evidence = [], {}, [], []
            for k, channel in enumerate(wanted):
                kind, height = heights[channel]
                fitted, clean = self._fit_channel(
                    kind,
                    channel,
                    height,
                    survey,
                    correction,
                    lambda fraction, message, k=k: self.report(
                        (k + fraction) / len(wanted), message
                    ),
                )
                got = fitted.rows
                if self.selection != ALL:
                    row = self.anomalies.iloc[self.selection]
                    own = self._picks[channel]
                    group = int(own.group_id[own.anomaly_id == row.anomaly_id].iloc[0])
                    got = [r for r in got if r[0]["group_id"] == group]
                rows.extend(got)
                picks.append(fitted.picks)
                # what the dig list propagates the position error through, as process does
                error = self._used(correction).position_error(kind)
                east, north = correction.easting, correction.northing
                evidence.append(fitted_channel(channel, east, north, clean, fitted, height, error))
                for i in chosen:
                    row = self.anomalies.iloc[i]
                    if row.channel == channel:
                        window = self._window(row, fitted, clean, correction, height)
                        if window is not None:
                            windows[i] = window
            self.windows = windows
            self.fits = fits_table(rows)
            # every pick, those of the residual rounds too, as process_survey gives them
            self.shared.anomalies = pd.concat(picks, ignore_index=True) if picks else None
            self.shared.fits = self.fits
            if self.selection == ALL:  # after the fits: new fits clear the old list
                self.shared.targets = self._dig_list(survey, correction, evidence, self.fits)
            self.status = f"{len(self.fits)} dipoles fitted to {len(chosen)} anomalies"
        return self.fits
