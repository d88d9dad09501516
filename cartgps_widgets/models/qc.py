"""The QC step: the survey's field-QC figures against their objectives."""

from __future__ import annotations

from traitlets import Any, Float, List, Unicode, validate

from processing.anomalies import DEFAULT_FOOTPRINT

from .base import PanelModel

__all__ = ["QCModel"]


class QCModel(PanelModel):
    """Field QC of the shared survey and correction (:func:`processing.anomalies.survey_qc`).

    The figures are those ``cartgps process`` records in the GeoPackage's ``qc`` record,
    with the channels the shared grids hold measured for noise as ``process`` measures it.

    Traits
    ------
    footprint : float
        The sensor's swath width across track (m): the line-spacing threshold; it starts
        at :data:`processing.anomalies.DEFAULT_FOOTPRINT` (a text box holds a number).
    settings_path : str
        A QC settings file (TOML, :func:`processing.anomalies.read_qc_settings`); empty: the
        default objectives.
    qc : processing.anomalies.SurveyQC or None
        The last QC made.
    table : pandas.DataFrame or None
        Its figures (``qc.table``).
    failures : list of str
        One line per failed check.

    Examples
    --------
    >>> from cartgps_widgets.models import LoaderModel
    >>> loader = LoaderModel(path="example_surveys/realistic_survey.csv", crs="EPSG:32616")
    >>> _ = loader.load()
    >>> loader.shared.correction = __import__("processing").correct(loader.shared.survey, "lpf")
    >>> model = QCModel(loader.shared)
    >>> model.run().table.loc[0, "check"], model.status.split(":")[0]
    ('along-track spacing median', 'QC')
    """

    depends_on = ("survey", "correction", "grids")

    footprint = Float(DEFAULT_FOOTPRINT)
    settings_path = Unicode("")
    qc = Any(None, allow_none=True)
    table = Any(None, allow_none=True)
    failures = List(Unicode())

    @validate("footprint")
    def _check_footprint(self, proposal):
        from processing.errors import ValueRangeError

        value = proposal["value"]
        if not value > 0:
            raise ValueRangeError(
                f"footprint must be > 0 m, got {value!r}",
                fix="give the sensor's swath width across track in metres (e.g. 1.0)",
            )
        return value

    def run(self):
        """Compute the QC of the shared survey and correction.

        Returns
        -------
        processing.anomalies.SurveyQC
        """
        from processing.anomalies import read_qc_settings, survey_qc

        with self.task("field QC"):
            survey = self.shared.require_survey()
            correction = self.shared.require_correction()
            settings = read_qc_settings(self.settings_path) if self.settings_path else None
            self.report(0.3, "field QC")
            channels = {c: "" for c in self.shared.grids}
            qc = survey_qc(
                survey, correction, channels=channels, footprint=self.footprint, settings=settings
            )
            self.qc, self.table, self.failures = qc, qc.table, qc.failure_lines()
            counts = qc.table["status"].value_counts()
            self.status = "QC: " + ", ".join(
                f"{int(counts.get(s, 0))} {s}" for s in ("pass", "fail", "not measured")
            )
        return qc
