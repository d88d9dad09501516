"""Entry point of the ``cartgps`` command, kept outside :mod:`processing` on purpose.

QGIS ships its own top-level ``processing`` package (its Processing plugin). In a
Python where QGIS's plugins folder comes first on ``sys.path`` (QGIS's own Python,
or a ``PYTHONPATH`` set for QGIS scripts), ``import processing`` finds QGIS's, and
``processing.cli`` cannot even be imported. So this module, which is not inside
``processing``, finds where ``processing`` resolves (without running it) and stops
with one message and exit status 2 when that is not cartgps's package.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

__all__ = ["foreign_processing", "main"]

#: cartgps's ``processing`` package: installed beside this module by the same wheel.
OURS = Path(__file__).resolve().parent / "processing"


def foreign_processing():
    """Folder of the ``processing`` package Python resolves, when it is not cartgps's.

    Returns
    -------
    Path or None
        The other package's folder (QGIS's Processing plugin, typically), or
        None when ``processing`` is cartgps's or cannot be found at all (then the
        import itself reports the broken install).
    """
    loaded = sys.modules.get("processing")
    if loaded is not None:
        origin = getattr(loaded, "__file__", None)
    else:
        spec = importlib.util.find_spec("processing")
        origin = None if spec is None else spec.origin
    if origin is None:
        return None
    folder = Path(origin).resolve().parent
    return None if folder == OURS else folder


def main(argv=None):
    """Run the ``cartgps`` command, after checking that ``processing`` is cartgps's.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 2 when ``processing`` is another package, else that of
        :func:`processing.cli.main`.
    """
    other = foreign_processing()
    if other is not None:
        whose = "QGIS's Processing plugin" if "qgis" in str(other).lower() else "another package"
        print(
            f"cartgps: error: the Python package 'processing' resolves to {other} ({whose}), "
            "not cartgps's, so cartgps cannot run in this Python. Fix: run cartgps from its own "
            f"environment, without {other.parent} on PYTHONPATH or sys.path, and open the "
            "GeoPackage it writes in QGIS.",
            file=sys.stderr,
        )
        return 2
    from processing.cli import main as run

    return run(argv)


if __name__ == "__main__":
    sys.exit(main())
