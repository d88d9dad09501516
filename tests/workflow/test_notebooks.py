"""Every notebook runs under papermill on a real kernel, on small parameters."""

import json
import os
from pathlib import Path

import nbformat
import pandas as pd
import papermill
import pyogrio
import pytest
from _helpers import KERNEL, ROOT, ensure_kernel

from processing.errors import SurveyError
from processing.workflow import REPORT_NOTEBOOK, run_report

NOTEBOOKS = ROOT / "notebooks"  # the notebooks an analyst opens
PACKAGE_NOTEBOOKS = ROOT / "processing" / "workflow" / "notebooks"  # run by the package (data)
EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"


@pytest.fixture(scope="module", autouse=True)
def kernel():
    ensure_kernel()
    os.environ["TQDM_DISABLE"] = "1"


def _errors(path):
    book = nbformat.read(path, as_version=4)
    return [
        output
        for cell in book.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
        if output.get("output_type") == "error"
    ]


@pytest.mark.parametrize(
    "path",
    sorted([*NOTEBOOKS.glob("*.ipynb"), *PACKAGE_NOTEBOOKS.glob("*.ipynb")]),
    ids=lambda p: p.name,
)
def test_notebooks_stored_without_outputs(path):
    book = nbformat.read(path, as_version=4)
    nbformat.validate(book)
    for cell in book.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, path.name
    tagged = [c for c in book.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, f"{path.name} needs one cell tagged 'parameters'"


def test_report_notebook_is_package_data_kept_once():
    assert Path(str(REPORT_NOTEBOOK)) == PACKAGE_NOTEBOOKS / "survey_report.ipynb"
    names = [p.name for p in [*NOTEBOOKS.glob("*.ipynb"), *PACKAGE_NOTEBOOKS.glob("*.ipynb")]]
    assert len(names) == len(set(names)) >= 5  # one copy of each notebook


@pytest.mark.slow
def test_survey_report(tmp_path):
    out = tmp_path / "report"
    html = run_report(
        EXAMPLE,
        out,
        kernel_name=KERNEL,
        crs="EPSG:32616",
        antenna_height=1.2,
        mag_channel=None,  # small: EMI only, coarser grid
        spacing=0.2,
    )
    assert html == out / "survey_report.html" and html.stat().st_size > 10_000
    assert not _errors(out / "survey_report.ipynb")
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) >= 3 and {"tracks.png", "segmentation.png", "grid_EM61.png"} <= set(pngs)
    assert (out / "realistic_survey.gpkg").is_file()
    summary = json.loads((out / "summary.json").read_text())
    # the field QC: a figure, the table in the summary and the GeoPackage's qc record
    assert "qc_spacing.png" in pngs
    figures = {f["check"]: f for f in summary["qc"]["figures"]}
    assert figures["along-track spacing median"]["status"] == "pass"
    assert figures["mast height"]["value"] == 1.2 and figures["noise EM61"]["unit"] == "mV"
    assert summary["parameters"]["spacing"] == 0.2 and summary["parameters"]["mag_channel"] is None
    assert summary["parameters"]["antenna_height_source"] == "given"  # a given mast height
    # the sensor offsets used (none given: the EMI sensor at the ground point)
    assert summary["parameters"]["sensor_offsets"] == {"EM61": {"forward": 0.0, "left": 0.0}}
    assert summary["fits"] and summary["files"]["figures"] == sorted(
        summary["files"]["figures"], key=summary["files"]["figures"].index
    )
    text = html.read_text()
    assert "data:image/png;base64" in text  # static figures, readable offline
    assert "read_survey(" not in text  # no input cells
    assert "target_easting" in text and "antenna_height" in text  # fits and parameters
    # the dig list: its map with the radius_95 circles and the top of the list
    assert "diglist.png" in pngs and "radius_95_m" in text and "T0001" in text
    # the example's lag estimate is not significant: no herringbone figure, and why
    assert "No before/after herringbone: no lag was applied" in text
    assert "herringbone.png" not in pngs
    # the coverage section: its figure, its parameters, the gaps layer in the GeoPackage
    assert "coverage.png" in pngs and "Coverage and its gaps" in text
    assert 0.5 < summary["parameters"]["coverage_fraction"] <= 1.0
    assert summary["parameters"]["footprint_source"] == "instrument default"
    layers = [name for name, _ in pyogrio.list_layers(out / "realistic_survey.gpkg")]
    assert "coverage_gaps" in layers


def test_run_report_rejects_bad_parameters(tmp_path):
    with pytest.raises(SurveyError, match="no such survey file"):
        run_report(tmp_path / "none.csv", tmp_path / "out")
    with pytest.raises(SurveyError, match="takes no parameter 'detours'"):
        run_report(EXAMPLE, tmp_path / "out", detours=3)
    with pytest.raises(SurveyError, match="spacing"):
        run_report(EXAMPLE, tmp_path / "out", spacing=-1)
    with pytest.raises(SurveyError, match="unknown correction method"):
        run_report(EXAMPLE, tmp_path / "out", method="kalman")
    assert not (tmp_path / "out").exists()  # nothing ran


def test_run_report_refuses_a_missing_channel_before_the_kernel(tmp_path):
    with pytest.raises(SurveyError, match="EM99") as caught:
        run_report(
            EXAMPLE,
            tmp_path / "out",
            kernel_name=KERNEL,
            crs="EPSG:32616",
            antenna_height=1.2,
            emi_channel="EM99",
            mag_channel=None,
            spacing=0.3,
        )
    assert str(caught.value).count("Fix:") == 1
    assert not (tmp_path / "out").exists()


def test_run_report_failure_inside_the_notebook(tmp_path):
    """An error raised by the notebook comes back as one message: its rule, one fix."""
    with REPORT_NOTEBOOK.open(encoding="utf-8") as stored:
        report = nbformat.read(stored, as_version=4)
    (defaults,) = [c for c in report.cells if "parameters" in c.metadata.get("tags", [])]
    failing = nbformat.v4.new_notebook(
        cells=[
            defaults,
            nbformat.v4.new_code_cell(
                "from processing.errors import ColumnError\n"
                "raise ColumnError('no usable readings', path=survey_path, column='EM61', "
                "fix='choose another channel')"
            ),
        ],
        metadata=report.metadata,  # papermill reads parameters only with a kernelspec
    )
    notebook = tmp_path / "failing.ipynb"
    nbformat.write(failing, notebook)
    out = tmp_path / "out"
    with pytest.raises(SurveyError, match="the report failed: ColumnError") as caught:
        run_report(EXAMPLE, out, kernel_name=KERNEL, notebook=notebook, crs="EPSG:32616")
    message = str(caught.value)
    assert message.count("Fix:") == 1 and "choose another channel" in message
    assert message.count(str(EXAMPLE)) == 1  # the survey named once
    assert str(out / "survey_report.ipynb") in message  # where to look


def _run(name, tmp_path, *, with_out_dir=True, **parameters):
    out = tmp_path / name
    if with_out_dir:
        parameters["out_dir"] = str(out)
    executed = tmp_path / f"{name}.ipynb"
    papermill.execute_notebook(
        str(NOTEBOOKS / f"{name}.ipynb"),
        str(executed),
        parameters=parameters,
        kernel_name=KERNEL,
        cwd=str(NOTEBOOKS),
        progress_bar=False,
    )
    assert not _errors(executed)
    return out, executed


def test_workbench_notebook(tmp_path):
    _, executed = _run("workbench", tmp_path, with_out_dir=False, survey_path=str(EXAMPLE))
    book = nbformat.read(executed, as_version=4)
    shown = [
        o
        for c in book.cells
        for o in c.get("outputs", [])
        if "application/vnd.jupyter.widget-view+json" in o.get("data", {})
    ]
    assert shown, "the Workbench was not displayed"
    assert "'survey_path'" in str(book.cells[-1].outputs)


@pytest.mark.slow
def test_gps_error_study_notebook(tmp_path):
    out, _ = _run("gps_error_study", tmp_path, realizations=2)
    assert len(list(out.glob("*.png"))) >= 3 and (out / "gps_filter_study.csv").is_file()


@pytest.mark.slow
def test_motion_study_notebook(tmp_path):
    out, _ = _run(
        "motion_study",
        tmp_path,
        realizations=1,
        sweep_realizations=1,
        lags=[0.0, 0.25],
        mast_heights=[1.2],
    )
    assert len(list(out.glob("*.png"))) >= 5 and (out / "motion_study.csv").is_file()
    for name in ("latency_study", "mast_height_study"):
        table = pd.read_csv(out / f"{name}.csv")
        assert set(table["mode"]) == {"ignored", "estimated", "known"}


@pytest.mark.slow
def test_dipole_sensitivity_notebook(tmp_path):
    out, _ = _run(
        "dipole_sensitivity",
        tmp_path,
        realizations=2,
        n_starts=2,
        emi_simulations=[1],
        mag_simulations=[1],
    )
    assert len(list(out.glob("*.png"))) >= 3 and (out / "dipole_sensitivity.csv").is_file()
