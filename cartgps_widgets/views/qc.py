"""The QC panel's view: footprint, settings file, the pass/fail table and the spacing histogram."""

from __future__ import annotations

import html

import ipywidgets as w
import traitlets

from .. import plots
from .common import PanelView, figure_image

__all__ = ["QCView"]

_WIDE = {"description_width": "initial"}
_COLOURS = {"pass": "#2ca02c", "fail": "#d62728"}


class QCView(PanelView):
    """Footprint and settings file, a run button, the QC table and the spacing histogram."""

    def __init__(self, model, **kwargs):
        super().__init__(model, **kwargs)
        self.footprint = w.BoundedFloatText(
            description="sensor footprint (m)", min=0.01, max=20.0, step=0.1, style=_WIDE
        )
        self.settings_path = w.Text(description="QC settings (TOML)", style=_WIDE)
        traitlets.link((model, "footprint"), (self.footprint, "value"))
        traitlets.link((model, "settings_path"), (self.settings_path, "value"))
        self.run_button = self.button("Run QC", model.run, icon="check")
        self.table = w.HTML()
        self.histogram = figure_image()
        model.observe(self._draw, names="qc")
        self.layout_body(
            w.HBox([self.footprint, self.settings_path]),
            self.run_button,
            self.table,
            self.histogram,
        )

    def _draw(self, change):
        qc = self.model.qc
        if qc is None:
            self.table.value, self.histogram.value = "", b""
            return
        rows = "".join(
            f"<tr><td>{html.escape(r.check)}</td><td>{r.value:.4g} {html.escape(r.unit)}</td>"
            f"<td>{'' if r.threshold != r.threshold else f'{r.threshold:.4g}'}</td>"
            f"<td style='color:{_COLOURS.get(r.status, '#555')}'><b>{r.status}</b></td>"
            f"<td>{html.escape(str(r.note))}</td></tr>"
            for r in qc.table.itertuples(index=False)
        )
        self.table.value = (
            "<table class='cartgps-table'><tr><th>check</th><th>value</th><th>threshold</th>"
            f"<th>status</th><th>note</th></tr>{rows}</table>"
        )
        share = qc.table.set_index("check").loc["along-track share over", "value"]
        fig = plots.spacing_figure(
            qc.spacing, qc.settings.max_sample_spacing_m, share=None if share != share else share
        )
        self.histogram.value = plots.to_png(fig)
