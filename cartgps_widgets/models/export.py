"""The export step: one GeoPackage for QGIS with the chosen layers, as ``process`` writes it."""

from __future__ import annotations

from pathlib import Path

from traitlets import Bool, List, Unicode, observe

from processing.errors import SurveyError

from .base import PanelModel
from .filters import latency_text

__all__ = ["ExportModel", "OPTIONAL_LAYERS"]

#: Layers the analyst may leave out; ``fixes``, the tracks and the segments are always written,
#: and so are the QC record and the embedded QGIS project. ``targets`` also writes
#: ``<stem>_diglist.csv`` beside the GeoPackage.
OPTIONAL_LAYERS = ("grids", "anomalies", "dipole_fits", "targets", "coverage_gaps")


class ExportModel(PanelModel):
    """Write the shared results with :func:`processing.write_geopackage`, as ``process`` does.

    The file holds what ``cartgps process`` writes: the layers chosen, the dig list
    (``targets`` and ``<stem>_diglist.csv``, from the dipole step's fits of every
    anomaly), the ``coverage_gaps`` and the ``qc`` record (the QC step's, made with its
    settings when it has not run), the parameters with the coverage's, and the QGIS
    project embedded in the GeoPackage.

    Traits
    ------
    path : str
        Output ``.gpkg``; by default ``<survey stem>.gpkg`` in the current folder.
    layers : list of str
        Optional layers to include (:data:`OPTIONAL_LAYERS`).
    overwrite : bool
        Replace an existing file.
    written : str
        The file last written.
    diglist : str
        The dig list CSV last written beside it; empty when none was.
    latency : str
        The receiver latency the shared correction applied, as the file records it
        (``latency_*`` parameters); empty without a correction.

    Examples
    --------
    >>> ExportModel(path="out/s.gpkg").get_state()
    {'out_dir': 'out'}
    """

    parameters = ("out_dir",)
    depends_on = ("survey", "correction", "grids", "fits", "qc", "coverage", "targets")

    path = Unicode("")
    layers = List(Unicode(), default_value=list(OPTIONAL_LAYERS))
    overwrite = Bool(False)
    written = Unicode("")
    diglist = Unicode("")
    latency = Unicode("")

    def __init__(self, shared=None, **kwargs):
        super().__init__(shared, **kwargs)
        self.shared.observe(self._survey_changed, names="survey")
        self.shared.observe(self._correction_changed, names="correction")

    def _correction_changed(self, change):
        correction = self.shared.correction
        self.latency = "" if correction is None else latency_text(correction.parameters)

    def _survey_changed(self, change):
        survey = self.shared.survey
        if survey is not None and survey.source is not None and not self.path:
            self.path = str(Path.cwd() / f"{Path(survey.source).stem}.gpkg")

    @observe("layers")
    def _check_layers(self, change):
        unknown = sorted(set(change["new"]) - set(OPTIONAL_LAYERS))
        if unknown:
            self.layers = change["old"]
            raise SurveyError(
                f"unknown layers {unknown}", fix=f"choose from {', '.join(OPTIONAL_LAYERS)}"
            )

    @property
    def out_dir(self):
        """The folder of ``path`` (the report parameter ``out_dir``)."""
        return str(Path(self.path).parent) if self.path else ""

    @out_dir.setter
    def out_dir(self, value):
        name = Path(self.path).name if self.path else "survey.gpkg"
        self.path = str(Path(value) / name)

    def run(self):
        """Write the GeoPackage.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        processing.errors.SurveyError
            No path, survey or correction; ``targets`` chosen with fits of one anomaly
            only (fit all of them first); an output that exists, without ``overwrite``.
        """
        from processing import write_geopackage

        with self.task("writing the GeoPackage"):
            if not self.path:
                raise SurveyError("no output path", fix="type the .gpkg to write")
            survey = self.shared.require_survey()
            correction = self.shared.require_correction()
            shared = self.shared
            grids = shared.grids if "grids" in self.layers and shared.grids else None
            fits = shared.fits if "dipole_fits" in self.layers else None
            anomalies = shared.anomalies if "anomalies" in self.layers else None
            targets = self._targets()
            self.report(0.1, "field QC and coverage")
            qc, coverage = shared.require_qc()  # the QC panel's, made now if it has not run
            gaps = coverage.gaps if "coverage_gaps" in self.layers else None
            Path(self.path).parent.mkdir(parents=True, exist_ok=True)
            self.report(0.4, "writing the GeoPackage")
            out = write_geopackage(
                self.path,
                survey,
                correction,
                grids,
                fits,
                anomalies=anomalies,
                parameters={"command": "workbench", **coverage.parameters},
                overwrite=self.overwrite,
                qc=qc,
                coverage_gaps=gaps,
                targets=targets,
            )
            self.written = str(out)
            self.diglist = "" if targets is None else str(out.with_name(f"{out.stem}_diglist.csv"))
            listed = "" if targets is None else f", {len(targets)} targets"
            self.status = f"wrote {out}{listed}; receiver latency {self.latency}"
        return out

    def _targets(self):
        """The dig list to write: None without fits, or with ``targets`` left out."""
        shared = self.shared
        if "targets" not in self.layers or shared.fits is None:
            return None
        if shared.targets is None:
            raise SurveyError(
                "the dipole fits are of one anomaly only, so there is no dig list",
                fix="fit every anomaly in the dipoles panel, or leave the targets layer out",
            )
        return shared.targets
