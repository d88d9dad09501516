"""Run the survey report notebook unattended: papermill, then an HTML page without code.

:func:`run_report` is what ``cartgps report SURVEY --out DIR`` calls. It executes
the package's ``processing/workflow/notebooks/survey_report.ipynb`` (:data:`REPORT_NOTEBOOK`,
found through :mod:`importlib.resources`, so it runs from any install) with papermill on
a named Jupyter kernel, the notebook writes the GeoPackage, PNG figures and a JSON
summary into the output folder, and nbconvert turns the executed notebook into a
self-contained HTML report with the input cells hidden (figures are static PNGs, so
it reads offline).

The report runs on any survey: :func:`plan_report` decides what the notebook
processes from what was given. Channels left to :data:`AUTO` are guessed from their
names (:func:`processing.anomalies.guess_channels`, as the panels guess them); with none
the report shows positions and motion only. Unset sensor heights take
:func:`processing.workflow.process_survey`'s defaults, and a magnetic channel without
the Earth's field direction is gridded but not fitted; each such choice is one
sentence in the report.
"""

from __future__ import annotations

import ast
import inspect
import os
from contextlib import nullcontext
from dataclasses import dataclass, replace
from importlib.resources import as_file, files
from pathlib import Path

import numpy as np
import pandas as pd

from .._validation import check_report_options, emi_gates
from ..errors import OutputError, SurveyError

__all__ = [
    "AUTO",
    "REPORT_NOTEBOOK",
    "REPORT_PARAMETERS",
    "ReportPlan",
    "plan_report",
    "process",
    "report_parameters",
    "run_report",
]

#: The report notebook, package data of ``processing.workflow`` (an importlib.resources path).
REPORT_NOTEBOOK = files("processing.workflow") / "notebooks" / "survey_report.ipynb"

#: Channel parameter value: guess the channel from the survey's channel names.
AUTO = "auto"

#: A guessed channel needs this many numeric readings (as many as process_survey asks).
MIN_READINGS = 10

#: Parameters the report notebook takes besides ``survey_path`` and ``out_dir``.
REPORT_PARAMETERS = (
    "crs",
    "method",
    "emi_channel",
    "emi_height",
    "mag_channel",
    "mag_height",
    "field_inclination",
    "field_declination",
    "antenna_height",
    "spacing",
    "lag",
    "lag_distance",
    "qc_settings",
    "footprint",
    "boundary",
    "min_gap_area",
)
#: Report parameters that name files: made absolute before the notebook runs in ``out_dir``.
FILE_PARAMETERS = ("qc_settings", "boundary")


@dataclass(frozen=True)
class ReportPlan:
    """What the report processes, every parameter resolved (see :func:`plan_report`).

    Attributes
    ----------
    method : str
        Position correction method.
    emi_channel, mag_channel : str or None
        Channels gridded and fitted with dipoles; None for none. With EMI time gates,
        ``emi_channel`` is the first gate, gridded and picked.
    emi_gates : tuple of str
        EMI time gates fitted together (``"Ch1..Ch4"`` or ``"Ch1,Ch2"`` given): every
        target fitted on every gate with one position (:func:`processing.anomalies.
        refit_gates`); ``()`` for one EMI channel.
    emi_height, mag_height : float
        Sensor heights above the ground (m).
    field_inclination, field_declination : float or None
        Earth's field direction (degrees).
    spacing : float
        Grid cell size (m).
    antenna_height : float or None
        GPS antenna height above the ground point (m); None: estimated from the data.
    lag, lag_distance : float or None
        Receiver latency given (s, or m along track; 0: off); both None: estimated from
        the fitted channels' herringbone (:func:`processing.workflow.process_survey`).
    qc_settings : processing.anomalies.QCSettings or None
        The field-QC thresholds (read from the ``qc_settings`` file); None: the defaults.
    footprint : float or None
        The sensor's swath width across track (m); None: the instrument's.
    boundary : str or None
        The survey boundary's polygon file; None: the concave hull of the swath.
    min_gap_area : float or None
        Smallest coverage gap kept (m²); None: the footprint squared.
    grid_only : tuple of str
        Channels gridded (level removed) but not fitted.
    notes : tuple of str
        One sentence per choice made for the user (a guessed channel, a default, a skip).
    """

    method: str
    emi_channel: str | None
    emi_height: float
    mag_channel: str | None
    mag_height: float
    field_inclination: float | None
    field_declination: float | None
    spacing: float
    antenna_height: float | None = None
    lag: float | None = None
    lag_distance: float | None = None
    qc_settings: object = None
    footprint: float | None = None
    boundary: str | None = None
    min_gap_area: float | None = None
    grid_only: tuple = ()
    notes: tuple = ()
    emi_gates: tuple = ()

    def process_arguments(self):
        """Keyword arguments of :func:`processing.workflow.process_survey` for this plan."""
        # every report parameter but the CRS, which the survey already carries
        out = {name: getattr(self, name) for name in REPORT_PARAMETERS if name != "crs"}
        if self.emi_gates:  # the gates as process takes them (gate times: their default)
            out["emi_channel"] = ",".join(self.emi_gates)
        return out


def plan_report(
    survey,
    *,
    method=None,
    emi_channel=AUTO,
    emi_height=None,
    mag_channel=AUTO,
    mag_height=None,
    field_inclination=None,
    field_declination=None,
    spacing=None,
    antenna_height=None,
    lag=None,
    lag_distance=None,
    qc_settings=None,
    footprint=None,
    boundary=None,
    min_gap_area=None,
):
    """Resolve the report's parameters on one survey, so that none left unset fails it.

    Parameters
    ----------
    survey : processing.Survey
    method : str, optional
        Correction method; None: ``"auto"``.
    emi_channel, mag_channel : str or None
        A channel name, :data:`AUTO` to guess it from the survey's channel names
        (:func:`processing.anomalies.guess_channels`), or None for none. A named channel
        is used as given (processing checks it); EMI time gates as ``process`` takes
        them, a range ``"Ch1..Ch4"`` or a list ``"Ch1,Ch2"`` (their times the EM61-MK2's).
    emi_height, mag_height : float, optional
        Sensor heights above the ground (m); None: process_survey's defaults
        (0.4 m EMI, 0.3 m magnetometer).
    field_inclination, field_declination : float, optional
        Earth's field direction (degrees). Without both, the magnetic channel is
        gridded but not fitted.
    spacing : float, optional
        Grid cell size (m); None: process_survey's default (``AnomalySettings().spacing``).
    antenna_height : float, optional
        GPS antenna height above the ground point (m); None: estimated from the data.
    lag, lag_distance : float, optional
        Receiver latency (s, or m along track for files without time; 0 turns it off);
        with neither, process_survey estimates it from the fitted channels.
    qc_settings : str or Path, optional
        A QC settings file (TOML, :func:`processing.anomalies.read_qc_settings`), read
        here; None: the usual UXO objectives (README, "Field QC").
    footprint, boundary, min_gap_area : float, path, float, optional
        Coverage, as ``cartgps process --footprint --boundary --min-gap-area`` takes them
        (checked, and the boundary read, by the same ``coverage_inputs``).

    Returns
    -------
    ReportPlan

    Raises
    ------
    processing.errors.SurveyError
        A QC settings file or coverage option that ``cartgps process`` refuses, with its
        message.

    Examples
    --------
    >>> import processing
    >>> survey = processing.read_survey("example_surveys/realistic_survey.csv")
    >>> plan = plan_report(survey)
    >>> plan.emi_channel, plan.mag_channel, plan.grid_only
    ('EM61', None, ('MAG',))
    >>> print(plan.notes[2])  # doctest: +ELLIPSIS
    The magnetic channel `MAG` is gridded but not fitted: ...
    """
    from ..anomalies import guess_channels, read_qc_settings
    from ._coverage_step import coverage_inputs
    from ._pipeline import process_survey

    defaults = inspect.signature(process_survey).parameters
    notes, dropped = [], []
    # process's own checks and messages, before any work
    settings = None if qc_settings is None else read_qc_settings(qc_settings)
    coverage_inputs(survey, footprint, boundary, min_gap_area)

    def choose(label, given, taken):
        if given is None or given != AUTO:
            return given
        others = [str(c) for c in survey.channels if str(c) not in taken]
        found = guess_channels(others)
        guess = found.emi if label == "EMI" else found.mag
        if guess is None:
            return None
        values = survey.readings(guess)
        if np.isfinite(values).sum() < MIN_READINGS:
            notes.append(
                f"The {label} channel `{guess}` (guessed from its name) has fewer than "
                f"{MIN_READINGS} numeric readings and is left out."
            )
            dropped.append(guess)
            return None
        notes.append(
            f"{label[0].upper()}{label[1:]} channel not given: `{guess}`, chosen by its name "
            f"(name another with `{'emi' if label == 'EMI' else 'mag'}_channel`)."
        )
        return guess

    emi = choose("EMI", emi_channel, ())
    gates = emi_gates(emi, None, path=survey.source)[0] if emi is not None else ()
    gates = tuple(gates) if len(gates) > 1 else ()
    if gates:
        emi = gates[0]
        notes.append(
            f"EMI time gates {', '.join(f'`{g}`' for g in gates)}: `{emi}` is gridded and "
            "picked, and every target is fitted on every gate with one position and axis "
            "(m1 and m2 per gate, and their decay rate)."
        )
    mag = choose("magnetic", mag_channel, gates or (emi,))
    grid_only = ()
    if mag is not None and (field_inclination is None or field_declination is None):
        notes.append(
            f"The magnetic channel `{mag}` is gridded but not fitted: dipole fits need the "
            "Earth's field direction; give `field_inclination` and `field_declination` "
            "(degrees) to fit it."
        )
        grid_only, mag = (mag,), None
    if emi is not None and emi_height is None:
        emi_height = defaults["emi_height"].default
        notes.append(f"EMI sensor height not given: {emi_height} m above the ground assumed.")
    if mag is not None and mag_height is None:
        mag_height = defaults["mag_height"].default
        notes.append(f"Magnetometer height not given: {mag_height} m above the ground assumed.")
    if emi is None and mag is None and not grid_only:
        if emi_channel is None and mag_channel is None:
            notes.append("No channel chosen: the report shows positions and motion only.")
        elif dropped:
            notes.append("No channel left to grid: the report shows positions and motion only.")
        else:
            listed = ", ".join(f"`{c}`" for c in survey.channels) or "none"
            notes.append(
                f"The survey has no EMI or magnetic channel that its names reveal (its "
                f"numeric columns: {listed}): the report shows positions and motion only. "
                "Name a channel with `emi_channel` or `mag_channel` to grid and fit it."
            )
    if antenna_height is None:
        notes.append(
            "No antenna height given: it is estimated from the tilt the data show, "
            "and the positions are corrected for the mast's tilt only if the estimate holds."
        )
    if qc_settings is not None:
        notes.append(f"QC thresholds from `{Path(qc_settings).name}` (others: the defaults).")
    if boundary is not None:
        notes.append(f"Survey boundary from `{Path(boundary).name}`.")
    return ReportPlan(
        method=defaults["method"].default if method is None else method,
        emi_channel=emi,
        emi_height=defaults["emi_height"].default if emi_height is None else emi_height,
        mag_channel=mag,
        mag_height=defaults["mag_height"].default if mag_height is None else mag_height,
        field_inclination=field_inclination,
        field_declination=field_declination,
        spacing=defaults["spacing"].default if spacing is None else spacing,
        antenna_height=antenna_height,
        lag=lag,
        lag_distance=lag_distance,
        qc_settings=settings,
        footprint=footprint,
        boundary=None if boundary is None else str(boundary),
        min_gap_area=min_gap_area,
        grid_only=grid_only,
        notes=tuple(notes),
        emi_gates=gates,
    )


def process(survey, plan, *, progress=None):
    """Process a survey as the report notebook does: :func:`process_survey` on ``plan``.

    With no channel to fit, only the positions are corrected (no grids, picks or
    fits), and their coverage and QC made. The ``plan.grid_only`` channels are then
    gridded as process_survey grids (levelled by
    :func:`processing.anomalies.levelled_readings`, linear interpolation), without
    picks or fits.

    Parameters
    ----------
    survey : processing.Survey
    plan : ReportPlan
        From :func:`plan_report`.
    progress : callable, optional
        ``progress(fraction, message)``.

    Returns
    -------
    processing.workflow.ProcessResult
        ``parameters`` also holds ``antenna_height``, ``grid_only`` and ``notes``; ``qc``
        the field QC (:func:`processing.workflow.field_qc`) and ``coverage`` the coverage,
        also without a channel.
    """
    from ..anomalies import grid, levelled_readings
    from ..positioning import correct
    from ._coverage_step import coverage_inputs, run_coverage
    from ._pipeline import ProcessResult, field_qc, process_survey

    arguments = plan.process_arguments()
    if plan.emi_channel is not None or plan.mag_channel is not None:
        result = process_survey(survey, progress=progress, **arguments)
    else:
        correction = correct(
            survey,
            plan.method,
            antenna_height=plan.antenna_height,
            lag=plan.lag,
            lag_distance=plan.lag_distance,
        )
        parameters = {**arguments, "method": correction.method}
        for name in ("antenna_height", "lag", "lag_distance"):
            parameters.pop(name)
        for name in ("qc_settings", "footprint", "boundary", "min_gap_area"):
            parameters.pop(name)
        swept = coverage_inputs(survey, plan.footprint, plan.boundary, plan.min_gap_area)
        cover = run_coverage(survey, correction, {}, swept)
        parameters.update(cover.parameters)
        # the positions' QC, with no channel to measure; the footprint the line spacing's goal
        qc = field_qc(survey, correction, {}, plan.qc_settings, cover.parameters["footprint_m"])
        result = ProcessResult(
            survey, correction, {}, pd.DataFrame(), pd.DataFrame(), parameters, qc, cover
        )
    east, north = result.correction.easting, result.correction.northing
    grids = dict(result.grids)
    for channel in plan.grid_only:
        clean, _ = levelled_readings(survey, east, north, channel)
        ok = np.isfinite(clean)
        grids[channel] = grid(
            east[ok],
            north[ok],
            clean[ok],
            spacing=plan.spacing,
            crs=survey.crs,
            channel=channel,
        )
    parameters = {
        **result.parameters,
        "antenna_height": plan.antenna_height,
        "grid_only": list(plan.grid_only),
        "notes": list(plan.notes),
    }
    return replace(result, grids=grids, parameters=parameters)


def _notebook_file(notebook):
    """A context giving the notebook as a file path (the packaged one by default)."""
    if notebook is None:
        return as_file(REPORT_NOTEBOOK)
    return nullcontext(Path(notebook))


def report_parameters(notebook=None):
    """Names and defaults of the notebook's ``parameters`` cell, as papermill reads them.

    Parameters
    ----------
    notebook : str or Path, optional
        The notebook (default :data:`REPORT_NOTEBOOK`).

    Returns
    -------
    dict of str to str
        Parameter name -> its default, as source text.
    """
    import papermill

    with _notebook_file(notebook) as path:
        found = papermill.inspect_notebook(str(path))
    return {name: spec["default"] for name, spec in found.items()}


def _default(notebook, name):
    """A parameter's default in the notebook, as a Python value (None if not a literal)."""
    try:
        return ast.literal_eval(report_parameters(notebook).get(name, "None"))
    except (ValueError, SyntaxError):
        return None


def _check(survey_path, params, notebook):
    if not Path(survey_path).is_file():
        raise SurveyError(
            "no such survey file", path=survey_path, fix="give the path of an existing survey"
        )
    known = set(report_parameters(notebook)) - {"survey_path", "out_dir"}
    unknown = sorted(set(params) - known)
    if unknown:
        raise SurveyError(
            f"the report takes no parameter {', '.join(map(repr, unknown))}",
            path=notebook,
            fix=f"use only: {', '.join(sorted(known))}",
        )
    for name, value in params.items():
        if value is not None and not isinstance(value, (str, int, float, bool)):
            raise SurveyError(
                f"report parameter {name!r} must be a number, a string or None, "
                f"got {type(value).__name__}",
                fix=f"pass {name} as a plain value",
            )
    # lengths, angles and the method: the command's own checks (processing._validation)
    check_report_options(None, **_named_options(params))


def _file_parameters(params):
    """The file parameters as absolute paths: the notebook runs with ``out_dir`` as its folder."""
    out = dict(params)
    for name in FILE_PARAMETERS:
        if isinstance(out.get(name), (str, os.PathLike)):
            out[name] = str(Path(out[name]).resolve())
    return out


def _check_deliverables(survey, params):
    """The QC settings file and the coverage options, as ``process`` checks them (its messages)."""
    from ..anomalies import read_qc_settings
    from ._coverage_step import coverage_inputs

    if params.get("qc_settings") is not None:
        read_qc_settings(params["qc_settings"])
    coverage_inputs(
        survey, *(params.get(name) for name in ("footprint", "boundary", "min_gap_area"))
    )


def _named_options(params):
    """The options given, without channels left to AUTO (the notebook's to guess)."""
    return {k: v for k, v in params.items() if not (k.endswith("_channel") and v == AUTO)}


def run_report(survey_path, out_dir, *, kernel_name="python3", notebook=None, **params):
    """Run the survey report on one survey and write everything into ``out_dir``.

    The report notebook is executed by papermill (always on the named kernel,
    with ``TQDM_DISABLE=1`` so no progress bars fill the cells) and saved as
    ``out_dir/survey_report.ipynb``; the notebook itself writes
    ``<stem>.gpkg``, the PNG figures and ``summary.json`` there. The executed
    notebook is then exported by nbconvert to ``out_dir/survey_report.html``
    without its input cells.

    Parameters
    ----------
    survey_path : str or Path
        The survey file (any format :func:`processing.read_survey` reads).
    out_dir : str or Path
        Output folder, made if missing. It must not hold the survey file.
    kernel_name : str
        Jupyter kernel to run the notebook on (``make test`` installs
        ``python3`` into the virtual environment).
    notebook : str or Path, optional
        Another report notebook with the same parameters (default
        :data:`REPORT_NOTEBOOK`).
    **params
        Report parameters, by name (see :data:`REPORT_PARAMETERS`): ``crs``,
        ``method``, ``emi_channel``, ``emi_height`` (m), ``mag_channel``,
        ``mag_height`` (m), ``field_inclination`` and ``field_declination``
        (degrees), ``antenna_height`` (m), ``spacing`` (m), ``lag`` (s) or
        ``lag_distance`` (m; 0 turns it off, unset: estimated), ``qc_settings`` (a TOML
        file of QC thresholds), ``footprint`` (m), ``boundary`` (a polygon file) and
        ``min_gap_area`` (m²), as ``cartgps process`` takes them. Those not given keep
        the notebook's defaults: channels guessed, nothing else assumed but the
        documented defaults (see :func:`plan_report`).

    Returns
    -------
    Path
        The HTML report.

    Raises
    ------
    processing.errors.SurveyError
        A missing or unreadable survey, an unknown or ill-typed parameter, a QC
        settings file or coverage option ``process`` refuses (all checked before a
        kernel starts or anything is written), or a
        failure inside the notebook (its message, with the executed
        notebook's path to look at).
    """
    try:
        import nbconvert
        import nbformat
        import papermill
        from papermill.exceptions import PapermillExecutionError
    except ImportError as err:
        raise SurveyError(
            f"the report needs papermill and nbconvert ({err.name} is not installed)",
            fix="pip install 'cartgps[widgets]'",
        ) from err
    from ..io import read_survey

    survey_path = Path(survey_path).resolve()
    out_dir = Path(out_dir).resolve()
    params = _file_parameters(params)
    with _notebook_file(notebook) as notebook:
        _check(survey_path, params, notebook)
        if out_dir == survey_path or out_dir.is_file():
            raise OutputError("the output folder is a file", path=out_dir, fix="give a folder")
        # a survey that cannot be read fails here, before a kernel starts or a file is made
        survey = read_survey(survey_path, crs=params.get("crs", _default(notebook, "crs")))
        # with the survey: the channels named exist, and the spacing fits it
        check_report_options(survey, **_named_options(params))
        # the QC settings file read, the footprint checked, the boundary read and placed
        _check_deliverables(survey, params)
        out_dir.mkdir(parents=True, exist_ok=True)
        executed = out_dir / "survey_report.ipynb"
        parameters = {"survey_path": str(survey_path), "out_dir": str(out_dir), **params}
        previous = os.environ.get("TQDM_DISABLE")
        os.environ["TQDM_DISABLE"] = "1"  # the kernel inherits it
        try:
            papermill.execute_notebook(
                str(notebook),
                str(executed),
                parameters=parameters,
                kernel_name=kernel_name,
                cwd=str(out_dir),
                progress_bar=False,
            )
        except PapermillExecutionError as err:
            raise _notebook_failure(err, survey_path, executed) from err
        finally:
            if previous is None:
                os.environ.pop("TQDM_DISABLE", None)
            else:
                os.environ["TQDM_DISABLE"] = previous
    exporter = nbconvert.HTMLExporter(exclude_input=True, exclude_input_prompt=True)
    exporter.exclude_output_prompt = True
    body, _ = exporter.from_notebook_node(nbformat.read(executed, as_version=4))
    html = out_dir / "survey_report.html"
    html.write_text(body, encoding="utf-8")
    return html


def _notebook_failure(err, survey_path, executed):
    """One message for an error raised inside the notebook: its rule, one fix."""
    rule, _, fix = str(err.evalue).partition(" Fix: ")
    rule = rule.removeprefix(f"{survey_path}: ").rstrip(".")
    look = f"the executed notebook is {executed}"
    return SurveyError(
        f"the report failed: {err.ename}: {rule}",
        path=survey_path,
        fix=f"{fix.rstrip('.')}; {look}" if fix else f"see {look}",
    )
