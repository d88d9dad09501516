"""Panel models: traitlets only, no ipywidgets, usable without a browser or a kernel."""

from .base import PanelModel, WorkbenchState
from .dipoles import DipolesModel
from .export import ExportModel
from .filters import FiltersModel
from .gridding import GriddingModel
from .loader import LoaderModel
from .qc import QCModel
from .segmentation import SegmentationModel
from .workbench import PANELS, WorkbenchModel

__all__ = [
    "PANELS",
    "DipolesModel",
    "ExportModel",
    "FiltersModel",
    "GriddingModel",
    "LoaderModel",
    "PanelModel",
    "QCModel",
    "SegmentationModel",
    "WorkbenchModel",
    "WorkbenchState",
]
