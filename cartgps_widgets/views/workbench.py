"""The Workbench: the panels in tabs over one shared state."""

from __future__ import annotations

import ipywidgets as w

from ..models.workbench import PANELS, WorkbenchModel
from .panels import (
    DipolesView,
    ExportView,
    FiltersView,
    GriddingView,
    LoaderView,
    SegmentationView,
)
from .qc import QCView

__all__ = ["Workbench", "TITLES"]

#: Tab titles, by panel.
TITLES = {
    "loader": "1 Load",
    "segmentation": "2 Segment",
    "filters": "3 Filters",
    "gridding": "4 Grid",
    "dipoles": "5 Dipoles",
    "export": "6 Export",
    "qc": "7 QC",
}

_VIEWS = {
    "loader": LoaderView,
    "segmentation": SegmentationView,
    "filters": FiltersView,
    "gridding": GriddingView,
    "dipoles": DipolesView,
    "export": ExportView,
    "qc": QCView,
}


class Workbench:
    """One tab per processing step, sharing the survey and its results.

    Parameters
    ----------
    survey_path : str or Path, optional
        A survey to load at once (errors appear in the loader panel).
    **params
        Report parameters (as ``processing/workflow/notebooks/survey_report.ipynb`` takes them:
        ``crs``, ``method``, ``antenna_height``, ``spacing``, ``emi_channel``, ...),
        each given to the panel that owns it.

    Attributes
    ----------
    loader, segmentation, filters, gridding, dipoles, export, qc : PanelView
        The panels; each has its ``model``.
    model : WorkbenchModel
        The headless models behind them.
    tabs : ipywidgets.Tab
        What is displayed.

    Examples
    --------
    >>> wb = Workbench()
    >>> wb.tabs.titles[0], wb.loader.model is wb.model.loader
    ('1 Load', True)
    """

    def __init__(self, survey_path=None, **params):
        self.model = WorkbenchModel(**params)
        for name in PANELS:
            setattr(self, name, _VIEWS[name](getattr(self.model, name)))
        self.tabs = w.Tab(
            children=[getattr(self, name) for name in PANELS],
            titles=[TITLES[name] for name in PANELS],
        )
        self.tabs.add_class("cartgps-workbench")
        if survey_path is not None:
            self.loader.model.path = str(survey_path)
            try:
                self.loader.model.load()
            except Exception:  # noqa: BLE001 - shown in the loader panel via model.error
                self.tabs.selected_index = 0

    @property
    def shared(self):
        """The :class:`~cartgps_widgets.models.WorkbenchState` of the panels."""
        return self.model.shared

    @property
    def survey(self):
        """The loaded survey (or None)."""
        return self.shared.survey

    @property
    def correction(self):
        """The correction the later steps use (or None)."""
        return self.shared.correction

    @property
    def grids(self):
        """Gridded channels by name."""
        return self.shared.grids

    @property
    def fits(self):
        """Dipole fits (or None)."""
        return self.shared.fits

    def get_state(self):
        """All report parameters of the panels (see :meth:`WorkbenchModel.get_state`)."""
        return self.model.get_state()

    def _repr_mimebundle_(self, **kwargs):
        return self.tabs._repr_mimebundle_(**kwargs)
