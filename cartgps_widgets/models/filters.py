"""The filters step: correct the positions with several methods, compare, choose one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from traitlets import Any, Dict, Float, List, Unicode, observe

from processing.errors import SurveyError

from .base import PanelModel

__all__ = ["FiltersModel", "truth_path_for", "read_truth"]


def truth_path_for(survey_path):
    """The truth file that may sit beside a survey: ``<stem>_truth.csv``.

    Examples
    --------
    >>> truth_path_for("surveys/a.csv").name
    'a_truth.csv'
    """
    p = Path(survey_path)
    return p.with_name(f"{p.stem}_truth.csv")


def read_truth(path, n_rows):
    """True sensor positions, row for row with the survey, or None.

    Parameters
    ----------
    path : str or Path
        A CSV with ``true_easting`` and ``true_northing`` (m).
    n_rows : int
        Rows of the survey; a truth file of another length is not this survey's.

    Returns
    -------
    tuple of numpy.ndarray or None
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        return None
    table = pd.read_csv(path)
    if not {"true_easting", "true_northing"} <= set(table.columns):
        raise SurveyError(
            "a truth file needs columns true_easting and true_northing",
            path=path,
            fix="rename the columns, or move the file away",
        )
    if len(table) != n_rows:
        raise SurveyError(
            f"the truth file has {len(table)} rows, the survey {n_rows}",
            path=path,
            fix="use the truth file made with this survey",
        )
    return table["true_easting"].to_numpy(float), table["true_northing"].to_numpy(float)


class FiltersModel(PanelModel):
    """Run :func:`processing.correct` with several methods side by side.

    Traits
    ------
    methods : list of str
        Methods to compare (from :data:`processing.positioning.METHODS`).
    method : str
        The method whose result the later steps use (``shared.correction``).
    antenna_height : float or None
        GPS antenna height above the ground point (m), needed by ``imu``.
    truth_path : str
        A truth CSV (see :func:`read_truth`); found beside the survey when empty.
    results : dict of str to processing.Correction
        Corrections of the compared methods.
    method_errors : dict of str to str
        Methods that failed, with why.
    rms_errors : dict of str to float
        RMS horizontal error against the truth (m), when a truth file exists.

    Examples
    --------
    >>> from cartgps_widgets.models import LoaderModel
    >>> loader = LoaderModel(path="example_surveys/realistic_survey.csv", crs="EPSG:32616")
    >>> _ = loader.load()
    >>> f = FiltersModel(loader.shared, methods=["raw", "lpf"], method="lpf")
    >>> sorted(f.compare())
    ['lpf', 'raw']
    """

    parameters = ("method", "antenna_height")
    depends_on = ("survey",)

    methods = List(Unicode(), default_value=["raw", "lpf", "hmm", "smoother", "imu"])
    method = Unicode("auto")
    antenna_height = Float(None, allow_none=True)
    truth_path = Unicode("")
    results = Dict()
    method_errors = Dict()
    rms_errors = Dict()
    truth = Any(None, allow_none=True)

    @observe("method")
    def _check_method(self, change):
        from processing.positioning import METHODS

        if change["new"] not in METHODS:
            self.method = change["old"]
            raise SurveyError(
                f"unknown correction method {change['new']!r}", fix=f"choose one of {METHODS}"
            )

    def _correct(self, method):
        from processing import correct

        survey = self.shared.require_survey()
        # The motion model's defaults, as the report runs it (its parameters are not
        # report parameters; the segmentation panel only explores them).
        return correct(survey, method, antenna_height=self.antenna_height)

    def load_truth(self):
        """Read the truth file (given, or beside the survey); None when there is none."""
        survey = self.shared.require_survey()
        path = self.truth_path
        if not path and survey.source is not None:
            path = str(truth_path_for(survey.source))
        self.truth = read_truth(path, len(survey)) if path else None
        return self.truth

    def compare(self):
        """Correct with every method of ``methods``; errors against the truth when known.

        A method that cannot run on this survey (``imu`` without attitude or
        antenna height) is left out and listed in ``method_errors``.

        Returns
        -------
        dict of str to processing.Correction
        """
        with self.task("comparing methods"):
            self.shared.require_survey()
            truth = self.load_truth()
            results, failed, rms = {}, {}, {}
            for k, method in enumerate(self.methods):
                self.report(k / max(len(self.methods), 1), f"correcting with {method}")
                try:
                    results[method] = self._correct(method)
                except SurveyError as err:
                    failed[method] = str(err)
                    continue
                if truth is not None:
                    c = results[method]
                    err = np.hypot(c.easting - truth[0], c.northing - truth[1])
                    rms[method] = float(np.sqrt(np.nanmean(err**2)))
            self.results, self.method_errors, self.rms_errors = results, failed, rms
            summary = ", ".join(
                f"{m} {100 * v:.2f} cm" for m, v in sorted(rms.items(), key=lambda kv: kv[1])
            )
            self.status = (
                f"compared {len(results)} methods"
                + (f"; RMS error vs truth: {summary}" if rms else "; no truth file")
                + (f"; failed: {', '.join(failed)}" if failed else "")
            )
        return self.results

    def horizontal_errors(self):
        """Per-fix horizontal error (m) of each compared method against the truth."""
        if self.truth is None:
            return {}
        return {
            m: np.hypot(c.easting - self.truth[0], c.northing - self.truth[1])
            for m, c in self.results.items()
        }

    def apply(self):
        """Correct with ``method`` and hand the result on as ``shared.correction``.

        Returns
        -------
        processing.Correction
        """
        with self.task(f"correcting with {self.method}"):
            correction = self._correct(self.method)
            self.shared.correction = correction
            self.status = f"using {self.method} (ran {correction.method})"
        return correction

    def run(self):
        """Compare the methods, then apply ``method``; returns the applied correction."""
        self.compare()
        return self.apply()
