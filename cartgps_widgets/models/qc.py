"""The QC step: the survey's field-QC figures against their objectives, and its coverage."""

from __future__ import annotations

from traitlets import Any, Float, List, Unicode, validate

from .base import PanelModel

__all__ = ["QCModel"]


class QCModel(PanelModel):
    """Field QC and coverage of the shared survey and correction, as ``cartgps process`` makes them.

    The figures are those ``cartgps process`` records in the GeoPackage's ``qc`` record
    (:func:`processing.anomalies.survey_qc`), with the channels the shared grids hold
    measured for noise as ``process`` measures it; the coverage is its ``coverage_gaps``
    (:func:`processing.workflow.coverage_inputs` and :func:`processing.workflow.run_coverage`,
    the coverage's footprint the line-spacing threshold). Both go to the shared state
    (``qc``, ``coverage``), where the export step takes them.

    Traits
    ------
    qc_settings : str or None
        A QC settings file (TOML, :func:`processing.anomalies.read_qc_settings`); None: the
        default objectives. The report parameter of that name (``settings_path`` is the
        text box's value: empty for None).
    footprint : float or None
        The sensor's swath width across track (m): the coverage's swath and the
        line-spacing threshold; None: the instrument's
        (:func:`processing.anomalies.default_footprint`).
    boundary : str or None
        The survey boundary's polygon file (:func:`processing.io.read_boundary`); None:
        the concave hull of the swath.
    min_gap_area : float or None
        Smallest coverage gap kept (m²); None: the footprint squared.
    settings_path : str
        The QC settings file as typed; empty: the default objectives.
    qc : processing.anomalies.SurveyQC or None
        The last QC made.
    coverage : processing.anomalies.Coverage or None
        The last coverage made.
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
    >>> sorted(model.get_state())
    ['boundary', 'footprint', 'min_gap_area', 'qc_settings']
    """

    parameters = ("qc_settings", "footprint", "boundary", "min_gap_area")
    depends_on = ("survey", "correction", "grids")

    footprint = Float(None, allow_none=True)
    boundary = Unicode(None, allow_none=True)
    min_gap_area = Float(None, allow_none=True)
    settings_path = Unicode("")
    qc = Any(None, allow_none=True)
    coverage = Any(None, allow_none=True)
    table = Any(None, allow_none=True)
    failures = List(Unicode())

    @validate("footprint", "min_gap_area")
    def _check_positive(self, proposal):
        import math

        from processing.errors import ValueRangeError

        value, name = proposal["value"], proposal["trait"].name
        if value is None:
            return None
        if not (math.isfinite(value) and value > 0):
            unit = "m" if name == "footprint" else "m²"
            raise ValueRangeError(
                f"{name} must be finite and > 0, got {value!r}",
                fix=f"give it in {unit} (e.g. 0.5), or leave it empty for the default",
            )
        return value

    @property
    def qc_settings(self):
        """The QC settings file (the report parameter), or None for the default objectives."""
        return self.settings_path or None

    @qc_settings.setter
    def qc_settings(self, value):
        self.settings_path = "" if value is None else str(value)

    def run(self):
        """Compute the QC and the coverage of the shared survey and correction.

        Returns
        -------
        processing.anomalies.SurveyQC
            Also ``shared.qc``; the coverage is ``coverage`` and ``shared.coverage``.
        """
        from processing.anomalies import read_qc_settings, survey_qc
        from processing.workflow import coverage_inputs, run_coverage

        with self.task("field QC"):
            survey = self.shared.require_survey()
            settings = read_qc_settings(self.settings_path) if self.settings_path else None
            swept = coverage_inputs(survey, self.footprint, self.boundary, self.min_gap_area)
            correction = self.shared.require_correction()
            self.report(0.3, "coverage")
            # the ground point's track: the panels place every channel there
            coverage = run_coverage(survey, correction, {}, swept)
            self.report(0.6, "field QC")
            channels = {c: "" for c in self.shared.grids}
            footprint = coverage.parameters["footprint_m"]  # process's line-spacing objective
            qc = survey_qc(
                survey, correction, channels=channels, footprint=footprint, settings=settings
            )
            self.qc, self.table, self.failures = qc, qc.table, qc.failure_lines()
            self.coverage = coverage
            self.shared.qc, self.shared.coverage = qc, coverage
            counts = qc.table["status"].value_counts()
            self.status = "QC: " + ", ".join(
                f"{int(counts.get(s, 0))} {s}" for s in ("pass", "fail", "not measured")
            )
        return qc
