"""The gridding step: one channel at the corrected positions onto a masked grid."""

from __future__ import annotations

import numpy as np
from traitlets import Any, Float, List, Unicode, observe, validate

from processing.anomalies import DEFAULT_MAX_DISTANCE, AnomalySettings
from processing.errors import SurveyError

from .base import PanelModel

__all__ = ["GriddingModel"]


class GriddingModel(PanelModel):
    """Grid a channel as :func:`processing.workflow.process_survey` does.

    The readings are levelled by :func:`processing.anomalies.levelled_readings` and
    gridded by :func:`processing.anomalies.grid_channel`, so with the same settings
    the grid is the one the report picks and fits on.

    Traits
    ------
    channel : str
        The channel (a column of the survey); the first channel when empty.
    channels : list of str
        The survey's channels.
    spacing : float
        Cell size (m): the :class:`processing.anomalies.AnomalySettings` field of that
        name (:attr:`settings`); a value out of range raises its ValueRangeError.
    method : str
        Interpolation (:data:`processing.anomalies.GRID_METHODS`).
    max_distance : float or None
        Mask cells farther than this (m) from every datum; None masks only
        outside the data's hull.
    grid : processing.anomalies.Grid or None
        The last grid made (also ``shared.grids[channel]``).

    Examples
    --------
    >>> from cartgps_widgets.models import LoaderModel
    >>> loader = LoaderModel(path="example_surveys/realistic_survey.csv", crs="EPSG:32616")
    >>> _ = loader.load()
    >>> loader.shared.correction = __import__("processing").correct(loader.shared.survey, "lpf")
    >>> GriddingModel(loader.shared, channel="EM61", spacing=0.2).run().spacing
    0.2
    """

    parameters = ("spacing",)
    depends_on = ("survey", "correction")

    channel = Unicode("")
    channels = List(Unicode())
    spacing = Float(AnomalySettings().spacing)
    method = Unicode("linear")
    max_distance = Float(DEFAULT_MAX_DISTANCE, allow_none=True)
    grid = Any(None, allow_none=True)

    def __init__(self, shared=None, **kwargs):
        super().__init__(shared, **kwargs)
        self.shared.observe(self._survey_changed, names="survey")
        self._survey_changed(None)

    def _survey_changed(self, change):
        survey = self.shared.survey
        self.channels = [] if survey is None else [str(c) for c in survey.channels]
        if self.channels and self.channel not in self.channels:
            self.channel = self.channels[0]
        self.grid = None

    @property
    def settings(self):
        """The :class:`processing.anomalies.AnomalySettings` of this panel's traits."""
        return AnomalySettings(spacing=self.spacing)

    @validate("spacing")
    def _check_spacing(self, proposal):
        AnomalySettings(spacing=proposal["value"])  # its own check, as process_survey's
        return proposal["value"]

    @observe("method")
    def _check_method(self, change):
        from processing.anomalies import GRID_METHODS

        if change["new"] not in GRID_METHODS:
            self.method = change["old"]
            raise SurveyError(
                f"unknown gridding method {change['new']!r}", fix=f"choose one of {GRID_METHODS}"
            )

    def grid_channel(self, channel):
        """Grid ``channel`` with this panel's settings into ``shared.grids``; return the grid."""
        from processing.anomalies import grid_channel, levelled_readings

        survey = self.shared.require_survey()
        correction = self.shared.require_correction()
        east, north = correction.easting, correction.northing
        clean, _ = levelled_readings(survey, east, north, channel)
        result = grid_channel(
            east,
            north,
            clean,
            settings=self.settings,
            method=self.method,
            max_distance=self.max_distance,
            crs=survey.crs,
            channel=channel,
        )
        self.shared.grids = {**self.shared.grids, channel: result}
        return result

    def run(self):
        """Grid ``channel``.

        Returns
        -------
        processing.anomalies.Grid
        """
        with self.task(f"gridding {self.channel}"):
            if not self.channel:
                raise SurveyError("no channel chosen", fix="choose a channel to grid")
            self.report(0.3, f"gridding {self.channel}")
            self.grid = self.grid_channel(self.channel)
            finite = np.isfinite(self.grid.values)
            self.status = (
                f"{self.channel}: {self.grid.shape[1]} × {self.grid.shape[0]} cells of "
                f"{self.spacing:g} m, {100 * finite.mean():.0f} % unmasked"
            )
        return self.grid
