"""Run the survey report notebook unattended: papermill, then an HTML page without code.

:func:`run_report` is what ``cartgps report SURVEY --out DIR`` calls. It executes
``notebooks/survey_report.ipynb`` with papermill on a named Jupyter kernel, the
notebook writes the GeoPackage, PNG figures and a JSON summary into the output
folder, and nbconvert turns the executed notebook into a self-contained HTML
report with the input cells hidden (figures are static PNGs, so it reads offline).
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import OutputError, SurveyError

__all__ = [
    "REPORT_NOTEBOOK",
    "REPORT_PARAMETERS",
    "process",
    "report_parameters",
    "run_report",
]

#: The report notebook (in the repository's ``notebooks/`` folder).
REPORT_NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "survey_report.ipynb"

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
)


def process(survey, *, antenna_height=None, progress=None, **params):
    """:func:`processing.pipeline.process_survey`, as the report notebook calls it.

    Parameters
    ----------
    survey : processing.Survey
    antenna_height : float, optional
        GPS antenna height above the ground point (m), for the tilt correction.
    progress : callable, optional
        ``progress(fraction, message)``.
    **params
        Other arguments of :func:`~processing.pipeline.process_survey`.

    Returns
    -------
    processing.pipeline.ProcessResult
    """
    from .pipeline import process_survey

    return process_survey(survey, antenna_height=antenna_height, progress=progress, **params)


def report_parameters(notebook=REPORT_NOTEBOOK):
    """Names and defaults of the notebook's ``parameters`` cell, as papermill reads them.

    Parameters
    ----------
    notebook : str or Path
        The notebook.

    Returns
    -------
    dict of str to str
        Parameter name -> its default, as source text.
    """
    import papermill

    found = papermill.inspect_notebook(str(notebook))
    return {name: spec["default"] for name, spec in found.items()}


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
    for name in ("emi_height", "mag_height", "antenna_height", "spacing"):
        value = params.get(name)
        if value is not None and (
            isinstance(value, (bool, str)) or not (float(value) >= 0.0 and float(value) < 1e6)
        ):
            raise SurveyError(
                f"report parameter {name!r} must be a length in metres >= 0, got {value!r}",
                fix=f"pass e.g. {name}=0.4",
            )
    if params.get("spacing") is not None and float(params["spacing"]) <= 0:
        raise SurveyError("report parameter 'spacing' must be > 0 (m)", fix="pass e.g. spacing=0.1")
    from .correction import METHODS

    if params.get("method") is not None and params["method"] not in METHODS:
        raise SurveyError(
            f"unknown correction method {params['method']!r}", fix=f"choose one of {METHODS}"
        )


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
        (degrees), ``antenna_height`` (m), ``spacing`` (m). Those not given keep
        the notebook's defaults.

    Returns
    -------
    Path
        The HTML report.

    Raises
    ------
    processing.errors.SurveyError
        A missing survey, an unknown or ill-typed parameter (before anything
        runs), or a failure inside the notebook (its message, with the
        executed notebook's path to look at).
    """
    import nbconvert
    import nbformat
    import papermill
    from papermill.exceptions import PapermillExecutionError

    notebook = Path(notebook) if notebook is not None else REPORT_NOTEBOOK
    survey_path = Path(survey_path).resolve()
    out_dir = Path(out_dir).resolve()
    _check(survey_path, params, notebook)
    if out_dir == survey_path or out_dir.is_file():
        raise OutputError("the output folder is a file", path=out_dir, fix="give a folder")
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
        raise SurveyError(
            f"the report failed: {err.ename}: {err.evalue}",
            path=survey_path,
            fix=f"see the executed notebook {executed}",
        ) from err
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
