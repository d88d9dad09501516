"""All the panel models on one shared state, wired as the Workbench uses them."""

from __future__ import annotations

from processing.errors import SurveyError

from .base import WorkbenchState
from .dipoles import DipolesModel
from .export import ExportModel
from .filters import FiltersModel
from .gridding import GriddingModel
from .loader import LoaderModel
from .qc import QCModel
from .segmentation import SegmentationModel

__all__ = ["WorkbenchModel", "PANELS"]

#: Panel names, in processing order (the Workbench's tabs).
PANELS = ("loader", "segmentation", "filters", "gridding", "dipoles", "export", "qc")

_MODELS = {
    "loader": LoaderModel,
    "segmentation": SegmentationModel,
    "filters": FiltersModel,
    "gridding": GriddingModel,
    "dipoles": DipolesModel,
    "export": ExportModel,
    "qc": QCModel,
}


class WorkbenchModel:
    """The panel models on one :class:`WorkbenchState`, headless.

    A step that needs an earlier result makes it with the earlier panel's
    settings: gridding applies the filters panel's method when there is no
    correction yet, and the dipole step grids its channels with the gridding
    panel's settings.

    Parameters
    ----------
    **params
        Report parameters (those of ``processing/workflow/notebooks/survey_report.ipynb``), each
        given to the panel that owns it.

    Examples
    --------
    >>> wb = WorkbenchModel(crs="EPSG:32616", spacing=0.2)
    >>> wb.gridding.spacing, wb.get_state()["crs"]
    (0.2, 'EPSG:32616')
    """

    def __init__(self, **params):
        self.shared = WorkbenchState()
        for name in PANELS:
            setattr(self, name, _MODELS[name](self.shared))
        self.shared.correction_hook = self.filters.apply
        self.shared.grid_hook = self.gridding.grid_channel
        self.shared.qc_hook = self.qc.run  # the export writes the QC panel's QC and coverage
        self.set_state(**params)

    @property
    def models(self):
        """The panel models by panel name."""
        return {name: getattr(self, name) for name in PANELS}

    def get_state(self):
        """Every panel's report parameters in one dict (the report's parameters)."""
        state = {}
        for model in self.models.values():
            state.update(model.get_state())
        return state

    def set_state(self, **params):
        """Give each report parameter to the panel that owns it.

        Raises
        ------
        processing.errors.SurveyError
            A name no panel owns.
        """
        owners = {p: m for m in self.models.values() for p in m.parameters}
        unknown = sorted(set(params) - set(owners))
        if unknown:
            raise SurveyError(
                f"unknown parameters {', '.join(unknown)}",
                fix=f"use report parameters: {', '.join(sorted(owners))}",
            )
        for name, value in params.items():
            owners[name].set_state(**{name: value})
