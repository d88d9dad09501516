"""Refusing an output before the work: the input itself, an existing file, a bad GeoPackage name.

:func:`check_output` guards any output file; :func:`check_geopackage_output` is what the
command runs before reading a survey, so that it refuses at once what
:func:`processing.io.write_geopackage` would refuse at the end.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import OutputError
from ._outputs import check_folder_writable
from ._rasters import grid_table_name

__all__ = [
    "check_geopackage_output",
    "check_geopackage_path",
    "check_output",
]


def check_output(path, *, overwrite=False, inputs=()):
    """Refuse an output path that must not be written; return it as a Path.

    Never the input itself, never an existing file without ``overwrite``, never
    into a missing folder.

    Parameters
    ----------
    path : str or Path
        The output file.
    overwrite : bool
        Whether an existing output may be replaced.
    inputs : sequence of str or Path
        The inputs of the run.

    Returns
    -------
    Path

    Raises
    ------
    OutputError
    """
    path = Path(path)
    for source in inputs:
        if source is not None and Path(source).exists() and path.exists():
            if os.path.samefile(source, path):
                raise OutputError(
                    "the output is the input file; cartgps never writes over its input",
                    path=path,
                    fix="choose another output name",
                )
    check_folder_writable(path)  # a folder given as the file, a read-only disk
    if path.exists() and not overwrite:
        raise OutputError(
            "the output file exists already", path=path, fix="pass --overwrite to replace it"
        )
    if not path.parent.is_dir():
        raise OutputError(
            f"the output folder {path.parent} does not exist",
            path=path,
            fix="create the folder first or choose another output path",
        )
    return path


def check_geopackage_path(path, survey, overwrite):
    path = Path(path)
    if path.suffix.lower() != ".gpkg":
        raise OutputError(
            "the output must be a GeoPackage", path=path, fix="give a file name ending in .gpkg"
        )
    return check_output(path, overwrite=overwrite, inputs=[getattr(survey, "source", None)])


def check_geopackage_output(path, channels=(), *, overwrite=False, diglist=False):
    """Refuse, before the work, an output that :func:`processing.write_geopackage` would refuse.

    The name must end in ``.gpkg``; no two channels may share a raster table name
    (:func:`processing.io.grid_table_name`); and without ``overwrite`` no grid
    GeoTIFF of the given channels (``<stem>_grid_<channel>.tif``), nor with ``diglist`` the
    dig list (``<stem>_diglist.csv``), may exist beside it.

    Parameters
    ----------
    path : str or Path
        The output GeoPackage.
    channels : sequence of str
        The channels that will be gridded.
    overwrite : bool
        Whether existing outputs may be replaced.
    diglist : bool
        Whether the run writes a dig list CSV.

    Raises
    ------
    processing.errors.OutputError

    Examples
    --------
    >>> check_geopackage_output("survey.csv")
    Traceback (most recent call last):
    ...
    processing.errors.OutputError: survey.csv: the output must be a GeoPackage. Fix: give a \
file name ending in .gpkg.
    """
    path = Path(path)
    if path.suffix.lower() != ".gpkg":
        raise OutputError(
            "the output must be a GeoPackage", path=path, fix="give a file name ending in .gpkg"
        )
    tables = [grid_table_name(channel) for channel in channels]
    for table in set(tables):
        twins = [str(c) for c, t in zip(channels, tables, strict=True) if t == table]
        if len(twins) > 1:
            raise OutputError(
                f"the channels {' and '.join(map(repr, twins))} would share the raster "
                f"table {table} (its name ignores case and punctuation): one grid would be lost",
                path=path,
                fix="rename one of the columns in the input",
            )
    for channel in channels:
        car = path.with_name(f"{path.stem}_{grid_table_name(channel)}.tif")
        if car.exists() and not overwrite:
            raise OutputError(
                "a grid GeoTIFF of this output exists already",
                path=car,
                fix="pass --overwrite to replace it",
            )
    csv = path.with_name(f"{path.stem}_diglist.csv")
    if diglist and csv.exists() and not overwrite:
        raise OutputError(
            "the dig list of this output exists already",
            path=csv,
            fix="pass --overwrite to replace it",
        )
