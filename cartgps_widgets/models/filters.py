"""The filters step: correct the positions with several methods, compare, choose one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from traitlets import Any, Dict, Float, List, Unicode, observe

from processing.errors import SurveyError

from .base import PanelModel

__all__ = ["FiltersModel", "latency_text", "truth_path_for", "read_truth"]


def latency_text(record):
    """One line on the receiver latency a correction applied (its ``latency_*`` entries).

    Parameters
    ----------
    record : dict
        A correction's parameters, or their ``latency_*`` entries.

    Returns
    -------
    str

    Examples
    --------
    >>> latency_text({"latency_s": 0.2, "latency_source": "given"})
    '0.200 s, given'
    >>> latency_text({"latency_s": 0.21, "latency_interval_s": [0.19, 0.23],
    ...               "latency_source": "estimated"})
    '0.210 s, estimated (95 % interval 0.190 to 0.230 s)'
    >>> latency_text({"latency_source": "none", "latency_reason": "no time stamps"})
    'none applied (no time stamps)'
    """
    source = record.get("latency_source", "none")
    if source == "none":
        return f"none applied ({record.get('latency_reason') or 'none given'})"
    if record.get("latency_s") is None:
        value, unit = record.get("latency_distance_m"), "m along track"
        interval = record.get("latency_distance_interval_m")
    else:
        value, unit, interval = record["latency_s"], "s", record.get("latency_interval_s")
    text = f"{value:.3f} {unit}, {source}"
    if interval:
        level = record.get("latency_confidence", 0.95)
        text += f" ({100 * level:g} % interval {interval[0]:.3f} to {interval[1]:.3f} {unit[0]})"
    return text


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
    lag : float or None
        Receiver latency (s, positive when the receiver reports late; ``docs/conventions.md``,
        "Time") applied to every method's positions; ``0`` turns it off. None (with
        ``lag_distance`` None): estimated when correcting, as ``cartgps process`` does,
        and applied only when significant.
    lag_distance : float or None
        The latency in metres along track, for distance-triggered files without time.
    lag_estimate : processing.positioning.LagEstimate or None
        The estimate of :meth:`estimate_lag` (or of the last correction with no lag set).
    lag_interval : tuple of float or None
        The interval of the estimate that filled in ``lag`` (or ``lag_distance``).
    latency : dict
        The ``latency_*`` record of the last correction applied (what the export writes).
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

    parameters = ("method", "antenna_height", "lag", "lag_distance")
    depends_on = ("survey",)

    methods = List(Unicode(), default_value=["raw", "lpf", "hmm", "smoother", "imu"])
    method = Unicode("auto")
    antenna_height = Float(None, allow_none=True)
    lag = Float(None, allow_none=True)
    lag_distance = Float(None, allow_none=True)
    lag_estimate = Any(None, allow_none=True)
    lag_interval = Any(None, allow_none=True)
    latency = Dict()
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

    def __init__(self, shared=None, **kwargs):
        super().__init__(shared, **kwargs)
        # the (lag, lag_distance) the last estimate filled in: those values stand for it
        self._filled = None
        self.shared.observe(self._survey_changed, names="survey")

    def _survey_changed(self, change):
        # another survey's estimate is none of this one's; a lag it filled in goes with it
        if self._filled is not None and (self.lag, self.lag_distance) == self._filled:
            self.lag = self.lag_distance = None
        self._filled, self.lag_estimate, self.latency = None, None, {}

    @observe("lag", "lag_distance")
    def _lag_changed(self, change):
        if (self.lag, self.lag_distance) != self._filled:
            self.lag_interval = None

    def lag_channels(self):
        """The channels whose anomalies the estimate lines up: the EMI and magnetic ones.

        Guessed from the survey's channel names, as the report and the dipoles panel
        guess them (:func:`processing.anomalies.guess_channels`).
        """
        from processing.anomalies import guess_channels

        found = guess_channels(self.shared.require_survey().channels)
        return [c for c in (found.emi, found.mag) if c is not None]

    def estimate_lag(self):
        """Estimate the latency from the herringbone and fill in ``lag`` and its interval.

        In seconds when the survey has time stamps, else in metres along track
        (``lag_distance``). An estimate whose interval holds 0, or none at all, fills in
        0 (off), with the reason in ``status``; the correction then records the
        estimate as ``cartgps process`` does (source ``"estimated"`` or ``"none"``).

        Returns
        -------
        processing.positioning.LagEstimate
        """
        from processing.workflow import correct_with_latency, estimate_record, survey_lag_estimate

        with self.task("estimating the receiver latency"):
            survey = self.shared.require_survey()
            estimate = survey_lag_estimate(survey, self.lag_channels())
            record, shift = estimate_record(estimate)
            seconds = estimate.unit == "s"
            value = float(next(iter(shift.values()), 0.0))
            interval = tuple(estimate.interval) if estimate.estimated else None
            if seconds and shift:
                # the lag cartgps process applies: this estimate refined on the corrected track
                _, record = correct_with_latency(
                    survey,
                    self.method,
                    self.lag_channels(),
                    estimate=estimate,
                    antenna_height=self.antenna_height,
                )
                value = float(record["latency_s"] or 0.0)
                interval = record.get("latency_interval_s")
                interval = tuple(interval) if interval is not None else None
            self._filled = (value, None) if seconds else (None, value)
            self.lag_estimate = estimate
            self.lag, self.lag_distance = self._filled
            self.lag_interval = interval
            self.status = f"receiver latency: {latency_text(record)}"
        return estimate

    def _correct(self, method):
        from processing.workflow import correct_with_latency, survey_lag_estimate

        survey = self.shared.require_survey()
        # The motion model's defaults, as the report runs it (its parameters are not
        # report parameters; the segmentation panel only explores them).
        mast = {"antenna_height": self.antenna_height}
        lag = {"lag": self.lag, "lag_distance": self.lag_distance}
        if self.lag is None and self.lag_distance is None:
            # as the report: estimated now (once per survey), applied when significant
            if self.lag_estimate is None:
                self.lag_estimate = survey_lag_estimate(survey, self.lag_channels())
            lag = {"estimate": self.lag_estimate}
        elif (self.lag, self.lag_distance) == self._filled:
            lag = {"estimate": self.lag_estimate}
        # the channels too: the estimate is refined on them, as cartgps process does
        return correct_with_latency(survey, method, self.lag_channels(), **lag, **mast)[0]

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
            self.latency = {
                k: v for k, v in correction.parameters.items() if k.startswith("latency_")
            }
            self.shared.correction = correction
            self.status = (
                f"using {self.method} (ran {correction.method}); "
                f"receiver latency: {latency_text(self.latency)}"
            )
        return correction

    def run(self):
        """Compare the methods, then apply ``method``; returns the applied correction."""
        self.compare()
        return self.apply()
