"""JupyterLab panels for cartgps: one per step, and a :class:`Workbench` that tabs them.

Each panel is a traitlets model (:mod:`cartgps_widgets.models`, no ipywidgets)
plus a view (:mod:`cartgps_widgets.views`) that only links widgets to the
model's traits. ``from cartgps_widgets.models import ...`` never imports
ipywidgets; the views are imported when first asked for.
"""

from .models import PANELS, WorkbenchModel

__all__ = ["PANELS", "Workbench", "WorkbenchModel"]


def __getattr__(name):
    if name == "Workbench":
        from .views.workbench import Workbench

        return Workbench
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
