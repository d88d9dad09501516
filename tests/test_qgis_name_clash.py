"""QGIS's own top-level ``processing`` package shadows cartgps's: ``cartgps`` says so, exit 2.

Run for real with Debian's QGIS (python3-qgis): its Processing plugin is the package
``processing`` in /usr/share/qgis/python/plugins.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from _helpers import ROOT

PLUGINS = Path("/usr/share/qgis/python/plugins")
DEBIAN_PYTHON = "/usr/bin/python3"
MESSAGE = (
    f"cartgps: error: the Python package 'processing' resolves to {PLUGINS / 'processing'} "
    "(QGIS's Processing plugin), not cartgps's"
)

pytestmark = pytest.mark.skipif(
    not (PLUGINS / "processing" / "__init__.py").is_file(), reason="QGIS is not installed"
)


def _run(command, **env):
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", **env}
    return subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)


def _assert_refused(run, stderr=None):
    stderr = run.stderr if stderr is None else stderr
    assert run.returncode == 2, run.stderr
    assert run.stdout == ""
    assert stderr.startswith(MESSAGE) and "Traceback" not in stderr, run.stderr
    assert f"Fix: run cartgps from its own environment, without {PLUGINS} on" in stderr
    assert stderr.count("\n") == 1  # one message


def test_entry_point_refuses_qgis_processing_in_debian_python():
    """QGIS's Python: its plugins folder first, cartgps's tree after it."""
    code = (
        "import sys, importlib.util; "
        f"sys.path[:0] = [{str(PLUGINS)!r}, {str(ROOT)!r}]; "
        "print(importlib.util.find_spec('processing').origin, file=sys.stderr); "
        "from _cartgps_cli import main; sys.exit(main(['--help']))"
    )
    run = _run([DEBIAN_PYTHON, "-c", code])
    origin, _, rest = run.stderr.partition("\n")
    assert origin == str(PLUGINS / "processing" / "__init__.py")  # QGIS's shadows ours
    _assert_refused(run, rest)


def test_entry_point_refuses_qgis_processing_already_imported():
    """Inside QGIS, its ``processing`` is already loaded when anything imports ours."""
    code = (
        "import sys; "
        f"sys.path[:0] = [{str(PLUGINS)!r}, {str(ROOT)!r}]; "
        "import processing, _cartgps_cli; "
        "print(processing.__file__, file=sys.stderr); "
        "sys.exit(_cartgps_cli.main(['--help']))"
    )
    run = _run([DEBIAN_PYTHON, "-c", code])
    # QGIS's processing prints its own notes on import; ours comes after its path
    _, loaded, rest = run.stderr.partition(str(PLUGINS / "processing" / "__init__.py") + "\n")
    assert loaded, run.stderr
    _assert_refused(run, rest)


def test_console_script_with_qgis_scripting_pythonpath():
    """QGIS's scripting recipe puts its plugins folder on PYTHONPATH; ``cartgps`` then stops."""
    cartgps = Path(sys.executable).with_name("cartgps")
    _assert_refused(_run([str(cartgps), "process", "survey.csv"], PYTHONPATH=str(PLUGINS)))
    works = _run([str(cartgps), "--help"])
    assert works.returncode == 0 and works.stdout.startswith("usage: cartgps"), works.stderr
