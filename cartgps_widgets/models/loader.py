"""The loader step: a survey file (or an upload), its CRS and its column roles."""

from __future__ import annotations

import tempfile
from pathlib import Path

from traitlets import Dict, Int, List, Unicode

from processing.errors import SurveyError
from processing.survey import ROLES

from .base import PanelModel

__all__ = ["LoaderModel", "COLUMN_ROLES", "AUTO"]

#: Roles the loader lets the analyst assign: the survey's canonical roles.
COLUMN_ROLES = ROLES
#: The column choice that leaves a role to the reader's aliases.
AUTO = ""


class LoaderModel(PanelModel):
    """Read a survey into the shared state.

    Traits
    ------
    path : str
        Survey file (any format :func:`processing.read_survey` sniffs).
    crs : str
        CRS of the coordinates, e.g. ``"EPSG:32616"``; empty for the reader's default.
    columns : dict of str to str
        Role -> input column, overriding the reader's aliases (empty values ignored).
    available_columns : list of str
        Input column names of the file (filled on load, or sniffed from a text header).
    previews : dict of str to str
        First values of each input column, for choosing roles.
    summary : str
        One line on the loaded survey.
    n_rows : int
        Rows of the loaded survey.

    Examples
    --------
    >>> m = LoaderModel(path="example_surveys/realistic_survey.csv", crs="EPSG:32616")
    >>> m.load().n_fixes
    1417
    """

    parameters = ("survey_path", "crs")

    path = Unicode("")
    crs = Unicode("")
    columns = Dict()
    available_columns = List(Unicode())
    previews = Dict()
    summary = Unicode("")
    n_rows = Int(0)

    @property
    def survey_path(self):
        """The report parameter name of ``path``."""
        return self.path

    @survey_path.setter
    def survey_path(self, value):
        self.path = "" if value is None else str(value)

    def get_state(self):
        """Report parameters ``survey_path`` and ``crs`` (None when left to the reader)."""
        return {"survey_path": self.path, "crs": self.crs or None}

    def set_state(self, **params):
        """Set ``survey_path`` and/or ``crs``."""
        if "crs" in params:
            params["crs"] = params["crs"] or ""
        super().set_state(**params)

    def set_upload(self, name, content):
        """Take an uploaded file: write it to a private temporary folder and point ``path`` at it.

        Parameters
        ----------
        name : str
            The uploaded file's name (its suffix helps format sniffing).
        content : bytes
            The file's bytes.

        Returns
        -------
        Path
            Where the upload was written.
        """
        folder = Path(tempfile.mkdtemp(prefix="cartgps-upload-"))
        target = folder / Path(name).name
        target.write_bytes(bytes(content))
        self.path = str(target)
        self.status = f"uploaded {target.name} ({len(content):,} bytes)"
        return target

    def sniff_columns(self):
        """Fill ``available_columns`` and ``previews`` from a delimited text header.

        Used when a file does not read as a survey, so the analyst can still
        assign roles. Files pandas cannot parse leave both empty.
        """
        import pandas as pd

        try:
            head = pd.read_csv(self.path, nrows=5, sep=None, engine="python")
        except Exception:  # any unparsable file: nothing to offer, the reader's error stands
            return
        self.available_columns = [str(c) for c in head.columns]
        self.previews = {str(c): ", ".join(map(str, head[c].tolist()[:3])) for c in head.columns}

    def load(self):
        """Read ``path`` into ``shared.survey``.

        Returns
        -------
        processing.Survey

        Raises
        ------
        processing.errors.SurveyError
            No path, or whatever the reader finds wrong (also put on ``error``).
        """
        from processing import read_survey

        with self.task("reading"):
            if not self.path:
                raise SurveyError("no survey file given", fix="type a path or upload a file")
            if not Path(self.path).is_file():
                raise SurveyError("no such file", path=self.path, fix="check the path")
            columns = {role: col for role, col in self.columns.items() if col}
            try:
                survey = read_survey(
                    self.path,
                    crs=self.crs or None,
                    columns=columns or None,
                    progress=lambda fraction, message: self.report(0.9 * fraction, "reading"),
                )
            except SurveyError:
                self.sniff_columns()
                raise
            self.available_columns = [str(c) for c in survey.table.columns]
            self.previews = {
                str(c): ", ".join(map(str, survey.table[c].head(3).tolist()))
                for c in survey.table.columns
            }
            self.columns = {role: survey.roles.get(role, AUTO) for role in COLUMN_ROLES}
            self.n_rows = len(survey)
            self.shared.survey = survey
            epsg = survey.crs.to_epsg()
            self.summary = (
                f"{Path(self.path).name}: {len(survey):,} rows, {survey.n_fixes:,} fixes, "
                f"{f'EPSG:{epsg}' if epsg else survey.crs.name}; channels "
                f"{', '.join(map(str, survey.channels)) or '(none)'}; attitude "
                f"{'yes' if survey.has_attitude else 'no'}"
            )
            self.report(1.0, "loaded")
        return survey
