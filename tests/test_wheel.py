"""The report works from any install: the built wheel, in a fresh venv, runs ``cartgps report``.

The wheel is built from a copy of the working tree (so no stale ``build/`` folder can leak
into it), installed with its ``widgets`` extra into a new virtual environment (dependencies
from PyPI; pip's cache makes this quick after ``make install``), given its own kernelspec,
and its ``cartgps report`` is run outside the repository on the example survey.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from _helpers import ROOT

pytestmark = pytest.mark.slow

EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"
KERNEL = "cartgps-wheel-test"  # a name no other install provides


def _run(command, **kwargs):
    done = subprocess.run(command, capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, f"{command}\n{done.stdout}\n{done.stderr}"
    return done


def test_installed_wheel_runs_the_report(tmp_path):
    source = tmp_path / "source"
    shutil.copytree(
        ROOT,
        source,
        ignore=shutil.ignore_patterns(
            ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", "artifacts"
        ),
    )
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(dist), str(source)])
    (wheel,) = dist.glob("cartgps-*.whl")

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)])
    python = venv / "bin" / "python"
    _run([str(python), "-m", "pip", "install", "-q", f"{wheel}[widgets]"], timeout=1800)
    _run([str(python), "-m", "ipykernel", "install", "--sys-prefix", "--name", KERNEL])

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["TQDM_DISABLE"] = "1"
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run([str(python), "-c", "import processing; print(processing.__file__)"], cwd=work)
    assert Path(where.stdout.strip()).is_relative_to(venv)  # the installed package, not the tree

    out = work / "report"
    done = _run(
        [
            str(venv / "bin" / "cartgps"),
            "report",
            str(EXAMPLE),
            "--out",
            str(out),
            "--crs",
            "EPSG:32616",
            "--emi-channel",
            "EM61",
            "--spacing",
            "0.2",
            "--kernel",
            KERNEL,
        ],
        cwd=work,
        env=env,
        timeout=900,
    )
    html = out / "survey_report.html"
    assert done.stdout.strip() == f"report: {html}"
    assert html.stat().st_size > 10_000 and "data:image/png;base64" in html.read_text()
    assert (out / "realistic_survey.gpkg").is_file() and (out / "summary.json").is_file()
