"""What every panel view shares: status line, error box, progress bar, run buttons, figures."""

from __future__ import annotations

import html

import ipywidgets as w
import traitlets

from ..plots import to_png

__all__ = ["PanelView", "optional_float", "figure_image"]


def figure_image(fig=None):
    """An ``ipywidgets.Image`` showing a matplotlib figure (or empty)."""
    image = w.Image(format="png", layout=w.Layout(max_width="100%", height="auto"))
    if fig is not None:
        image.value = to_png(fig)
    return image


def optional_float(widget, model, name, empty=""):
    """Link a Text widget to a float-or-None trait (empty text is None).

    Parameters
    ----------
    widget : ipywidgets.Text
    model : traitlets.HasTraits
    name : str
        The trait (``Float(allow_none=True)``).
    empty : str
        Text shown for None.
    """

    def to_widget(value):
        return empty if value is None else f"{value:g}"

    def to_model(text):
        text = text.strip()
        if not text:
            return None
        try:
            return float(text)
        except ValueError:
            return getattr(model, name)

    widget.value = to_widget(getattr(model, name))
    return traitlets.link((model, name), (widget, "value"), transform=(to_widget, to_model))


class PanelView(w.VBox):
    """Base of the views: a header of progress, status and error, then the panel's body.

    Parameters
    ----------
    model : cartgps_widgets.models.PanelModel
        The model the widgets are linked to.
    """

    def __init__(self, model, **kwargs):
        self.model = model
        self.progress = w.FloatProgress(
            min=0.0, max=1.0, description="", layout=w.Layout(width="50%")
        )
        self.status = w.HTML()
        self.error = w.HTML()
        self.stale = w.HTML()
        traitlets.dlink((model, "progress"), (self.progress, "value"))
        traitlets.dlink(
            (model, "busy"), (self.progress, "bar_style"), lambda b: "info" if b else ""
        )
        traitlets.dlink((model, "status"), (self.status, "value"), self._status_html)
        traitlets.dlink((model, "error"), (self.error, "value"), self._error_html)
        traitlets.dlink((model, "stale"), (self.stale, "value"), self._stale_html)
        self.header = w.HBox([self.progress, self.status])
        super().__init__(**kwargs)
        self.add_class("cartgps-panel")

    @staticmethod
    def _status_html(text):
        return f"<span class='cartgps-status'>{html.escape(text)}</span>"

    @staticmethod
    def _error_html(text):
        if not text:
            return ""
        return (
            "<div class='cartgps-error' style='color:#a00;border-left:3px solid #a00;"
            f"padding-left:6px;white-space:pre-wrap'>{html.escape(text)}</div>"
        )

    @staticmethod
    def _stale_html(stale):
        if not stale:
            return ""
        return "<i style='color:#a60'>an earlier step changed: run this step again</i>"

    def layout_body(self, *children):
        """Place the header, the error box and the panel's widgets."""
        self.children = [self.header, self.error, self.stale, *children]

    def button(self, description, action, icon="play", style="primary"):
        """A button that runs ``action()``; failures are shown from the model's ``error``."""
        button = w.Button(description=description, icon=icon, button_style=style)

        def clicked(_):
            try:
                action()
            except Exception:  # noqa: BLE001 - the model put the message on `error`, shown above
                if not self.model.error:
                    raise

        button.on_click(clicked)
        return button
