"""Panel views (ipywidgets): each only links widgets to its model's traits and draws figures."""

from .panels import DipolesView, ExportView, FiltersView, GriddingView, LoaderView, SegmentationView
from .qc import QCView
from .workbench import TITLES, Workbench

__all__ = [
    "TITLES",
    "DipolesView",
    "ExportView",
    "FiltersView",
    "GriddingView",
    "LoaderView",
    "QCView",
    "SegmentationView",
    "Workbench",
]
