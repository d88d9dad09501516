"""The one family of bad-input errors.

Every check on user input raises a subclass of :class:`SurveyError`, itself a
``ValueError``. The message always names the file, the row or column, the rule
that was broken and the fix, so that the command line can print it alone (no
traceback) and exit with status 2.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "SurveyError",
    "FormatError",
    "ColumnError",
    "ValueRangeError",
    "TooFewFixesError",
    "OutputError",
]


class SurveyError(ValueError):
    """Bad input: a file, a column, a row or a parameter that cannot be used.

    Parameters
    ----------
    rule : str
        What is wrong, stated as the rule that was broken.
    path : str or Path, optional
        The file concerned.
    row : int, optional
        The 1-based line number in the file (as an editor shows it) or, for
        tables, the 0-based data row; say which in ``rule`` when it matters.
    column : str, optional
        The column concerned.
    fix : str, optional
        What the user can do about it.

    Examples
    --------
    >>> err = SurveyError("text in a numeric column", path="a.csv", row=3,
    ...                   column="Easting", fix="correct or delete that row")
    >>> str(err)
    "a.csv: line 3, column 'Easting': text in a numeric column. Fix: correct or delete that row."
    """

    def __init__(self, rule, *, path=None, row=None, column=None, fix=None):
        self.rule = rule
        self.path = None if path is None else Path(path)
        self.row = row
        self.column = column
        self.fix = fix
        super().__init__(self._format())

    def _format(self):
        where = []
        if self.row is not None:
            where.append(f"line {self.row}")
        if self.column is not None:
            where.append(f"column '{self.column}'")
        head = "" if self.path is None else f"{self.path}"
        if where:
            head = f"{head}: {', '.join(where)}" if head else ", ".join(where)
        message = f"{head}: {self.rule}" if head else self.rule
        if self.fix:
            message += f". Fix: {self.fix.rstrip('.')}."
        return message


class FormatError(SurveyError):
    """The file is empty, binary, or in no format the readers know."""


class ColumnError(SurveyError):
    """A column is missing, duplicated, or holds values of the wrong kind."""


class ValueRangeError(SurveyError):
    """A value is infinite or outside its valid range (latitude beyond ±90°, ...)."""


class TooFewFixesError(SurveyError):
    """Fewer than two rows carry a usable position fix."""


class OutputError(SurveyError):
    """An output path that must not be written: the input itself, or an existing file."""
