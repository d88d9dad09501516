"""Where cartgps puts its output files: atomically, exclusively, and after killed runs too.

Every output is first written under a partial name in its own folder,
``.<stem>.partial-<pid><suffix>``, then moved into place in one step. Without
``overwrite`` the move never replaces a file: it is a hard link, which fails when
another run got there first, so two runs racing for one output cannot both succeed.
A run that is killed leaves its partial files behind; the next run writing into that
folder removes those whose process no longer runs.

Failures of the folder itself (read-only, full, a folder where a file is wanted) become
one :class:`OutputLocationError` naming the path the user gave, never the partial name.
"""

from __future__ import annotations

import errno
import os
import re
from contextlib import contextmanager
from pathlib import Path

from ..errors import OutputError, SurveyError

__all__ = [
    "OutputLocationError",
    "check_folder_writable",
    "location_error",
    "partial_path",
    "remove_stale_partials",
    "user_path",
    "write_csv_tables",
    "writing",
]

# `.<name>.partial-<pid>` then anything that starts with a dot (suffixes, -journal, .aux.xml)
_PARTIAL = re.compile(r"^\..+\.partial-(\d+)(\..*)?$")
# Siblings that SQLite and GDAL may create next to a partial file while writing it.
_COMPANIONS = ("-journal", "-wal", "-shm", ".aux.xml")
# errno values that say "this folder cannot take the file", with the rule and the fix.
_FOLDER_ERRORS = {
    errno.ENOSPC: ("the disk is full", "free space on that disk or choose another folder"),
    errno.EDQUOT: ("the disk quota is used up", "free space or choose another folder"),
    errno.EROFS: ("the output folder is read-only", "choose a folder you can write to"),
    errno.EACCES: ("the output folder may not be written", "choose a folder you can write to"),
    errno.EPERM: ("the output folder may not be written", "choose a folder you can write to"),
    errno.EISDIR: ("the output is a folder", "give a file name inside it"),
}
# What the libraries that write for us say instead of an errno (GDAL, SQLite).
_FULL_WORDS = ("no space left", "disk is full", "disk full")


class OutputLocationError(OutputError):
    """The output folder cannot take the file: read-only, full, or a folder given as a file.

    Unlike other bad input this concerns the place, not one survey, so a campaign stops.
    """


def partial_path(path, pid=None):
    """The partial name an output is written under before it is moved into place.

    Examples
    --------
    >>> partial_path("out/survey.gpkg", pid=42).as_posix()
    'out/.survey.partial-42.gpkg'
    """
    path = Path(path)
    return path.with_name(
        f".{path.stem}.partial-{os.getpid() if pid is None else pid}{path.suffix}"
    )


def user_path(path):
    """The output a partial file stands for; any other path unchanged.

    Examples
    --------
    >>> user_path("out/.survey.partial-42.gpkg").as_posix()
    'out/survey.gpkg'
    >>> user_path("out/survey.gpkg").as_posix()
    'out/survey.gpkg'
    """
    path = Path(path)
    match = _PARTIAL.match(path.name)
    if not match:
        return path
    stem = path.name[1 : path.name.rindex(f".partial-{match.group(1)}")]
    return path.with_name(stem + (match.group(2) or ""))


def _running(pid):
    """Whether a process of that id runs on this machine (a reused id counts as running)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def remove_stale_partials(folder):
    """Remove the partial files of cartgps runs that no longer run; return them.

    A partial file is named ``.<name>.partial-<pid>...``; it is stale when no process
    of that id runs on this machine (an id reused since keeps the file: the safe side).

    Parameters
    ----------
    folder : str or Path
        An output folder.

    Returns
    -------
    list of Path
        The files removed.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / ".s.partial-999999999.gpkg").write_text("killed")
    >>> _ = (d / partial_path(d / "s.gpkg").name).write_text("mine, running")
    >>> [p.name for p in remove_stale_partials(d)]
    ['.s.partial-999999999.gpkg']
    """
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:  # a folder we cannot list: the write will say why
        return removed
    for entry in entries:
        match = _PARTIAL.match(entry.name)
        if not match or not entry.is_file(follow_symlinks=False):
            continue
        if _running(int(match.group(1))):
            continue
        try:
            os.unlink(entry.path)
        except FileNotFoundError:  # another run cleaned it meanwhile
            continue
        except OSError:  # not ours to remove: leave it
            continue
        removed.append(Path(entry.path))
    return removed


def check_folder_writable(path):
    """Refuse an output whose folder cannot be written (read-only disk, no permission).

    Checked before the work, so a run does not compute for minutes and then fail.

    Parameters
    ----------
    path : str or Path
        The output file.

    Raises
    ------
    OutputLocationError
    """
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        raise OutputLocationError(
            "the output is a folder, not a file",
            path=path,
            fix=f"give a file name, e.g. {path / ('survey' + (path.suffix or '.out'))}",
        )
    if folder.is_dir() and not os.access(folder, os.W_OK | os.X_OK):
        read_only = os.statvfs(folder).f_flag & os.ST_RDONLY
        rule = (
            f"the output folder {folder} is on a read-only disk"
            if read_only
            else f"the output folder {folder} may not be written"
        )
        raise OutputLocationError(rule, path=path, fix="choose a folder you can write to")


def _errno_in(exc):
    """The first errno in the exception and its causes, or the one its text implies."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, OSError) and exc.errno in _FOLDER_ERRORS:
            return exc.errno
        text = str(exc).lower()
        if any(word in text for word in _FULL_WORDS):
            return errno.ENOSPC
        if "read-only file system" in text:
            return errno.EROFS
        exc = exc.__cause__ or exc.__context__
    return None


# Below this much free space (bytes) no GeoPackage fits: its empty schema alone is ~100 kB.
_ROOM_FOR_ANY_OUTPUT = 1 << 20


def _folder_full(folder, written):
    """Whether the folder has less room left than any output, or than this one took so far.

    GDAL does not always pass the disk-full error on: SQLite's journal fails, GDAL reports
    a table it could not create ("no such table: gpkg_contents") and the journal is gone
    by the time we look, so the room left is measured against what the write needed.
    """
    try:
        stats = os.statvfs(folder)
    except OSError:
        return False
    return stats.f_bavail * stats.f_frsize < max(_ROOM_FOR_ANY_OUTPUT, written)


def _size_of(paths):
    total = 0
    for path in paths:
        for candidate in (path, *(Path(f"{path}{tail}") for tail in _COMPANIONS)):
            try:
                total += candidate.stat().st_size
            except OSError:
                pass
    return total


def location_error(exc, path, written=0):
    """The :class:`OutputLocationError` behind a failed write into ``path``'s folder, or None.

    Only failures of the place are translated: their errno, the words GDAL and SQLite use
    for them, or a folder left with less room than any output (1 MiB) or than the partial
    files of this write took (``written``, bytes). Anything else is a defect and is left to
    propagate as it is.
    """
    path = Path(path)
    code = _errno_in(exc)
    if code is None and _folder_full(path.parent, written):
        code = errno.ENOSPC
    if code is None:
        return None
    rule, fix = _FOLDER_ERRORS[code]
    if code in (errno.ENOSPC, errno.EDQUOT):
        rule = f"{rule}: {path.parent} could not take the output"
    return OutputLocationError(rule, path=path, fix=fix)


def _remove(path):
    for candidate in (path, *(Path(f"{path}{tail}") for tail in _COMPANIONS)):
        try:
            candidate.unlink()
        except FileNotFoundError:
            pass


def _place(tmp, path, overwrite):
    """Move ``tmp`` to ``path``; without ``overwrite`` only if ``path`` is still free."""
    if overwrite:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)  # fails if the name is taken, unlike a rename
    except FileExistsError:
        raise OutputError(
            "the output file exists already (another run wrote it meanwhile)",
            path=path,
            fix="pass --overwrite to replace it, or choose another output name",
        ) from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
            raise
        # no hard links on this file system: claim the name exclusively, then fill it
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
        os.replace(tmp, path)
        return
    os.unlink(tmp)


@contextmanager
def writing(paths, *, overwrite=False):
    """Write outputs under partial names, then move them all into place.

    Parameters
    ----------
    paths : sequence of str or Path
        The outputs, in the order they are placed (the first one claims the job).
    overwrite : bool
        Whether existing outputs may be replaced; without it, an output that another
        run placed meanwhile makes this one fail and leave nothing.

    Yields
    ------
    list of Path
        The partial path of each output, to write to.

    Raises
    ------
    OutputError
        An output was taken meanwhile.
    OutputLocationError
        The folder cannot take the files (full, read-only).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with writing([out]) as (tmp,):
    ...     _ = tmp.write_text("done")
    >>> out.read_text(), sorted(p.name for p in out.parent.iterdir())
    ('done', ['a.txt'])
    """
    paths = [Path(p) for p in paths]
    for folder in {p.parent for p in paths}:
        remove_stale_partials(folder)
    tmps = [partial_path(p) for p in paths]
    placed = []
    try:
        yield tmps
        for tmp, path in zip(tmps, paths, strict=True):
            _place(tmp, path, overwrite)
            placed.append(path)
    except BaseException as exc:  # Ctrl-C included: nothing of this run stays behind
        if not overwrite:  # what this run placed is incomplete without the rest
            for path in placed:
                path.unlink(missing_ok=True)
        failed = paths[min(len(placed), len(paths) - 1)]
        translate = isinstance(exc, Exception) and not isinstance(exc, SurveyError)
        located = location_error(exc, failed, _size_of(tmps)) if translate else None
        if located is not None:
            raise located from None
        raise
    finally:
        for tmp in tmps:
            _remove(tmp)


def write_csv_tables(tables, *, overwrite=False):
    """Write each ``(frame, path)`` as CSV through :func:`writing`: all of them or none.

    Parameters
    ----------
    tables : sequence of (pandas.DataFrame, str or Path)
        The tables and where each goes, the first one claiming the job.
    overwrite : bool
        Whether existing files may be replaced.

    Returns
    -------
    list of Path
        The files written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import pandas as pd
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "t.csv"
    >>> [p.name for p in write_csv_tables([(pd.DataFrame({"a": [1]}), out)])]
    ['t.csv']
    """
    paths = [Path(path) for _, path in tables]
    with writing(paths, overwrite=overwrite) as tmps:
        for (frame, _), tmp in zip(tables, tmps, strict=True):
            frame.to_csv(tmp, index=False)
    return paths
