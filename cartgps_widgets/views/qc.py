"""The QC panel's view: its options, the pass/fail table, the spacing histogram, the coverage."""

from __future__ import annotations

import html

import ipywidgets as w
import traitlets

from .. import plots
from .common import PanelView, figure_image, optional_float

__all__ = ["QCView"]

_WIDE = {"description_width": "initial"}
_COLOURS = {"pass": "#2ca02c", "fail": "#d62728"}


class QCView(PanelView):
    """Footprint, settings and boundary files, a run button, the QC table and two figures."""

    def __init__(self, model, **kwargs):
        super().__init__(model, **kwargs)
        self.footprint = w.Text(
            description="sensor footprint (m)", placeholder="the instrument's", style=_WIDE
        )
        self.min_gap_area = w.Text(
            description="smallest gap (m²)", placeholder="footprint²", style=_WIDE
        )
        self.settings_path = w.Text(description="QC settings (TOML)", style=_WIDE)
        self.boundary = w.Text(
            description="boundary (polygon file)", placeholder="concave hull", style=_WIDE
        )
        optional_float(self.footprint, model, "footprint")
        optional_float(self.min_gap_area, model, "min_gap_area")
        traitlets.link((model, "settings_path"), (self.settings_path, "value"))
        traitlets.link(
            (model, "boundary"),
            (self.boundary, "value"),
            transform=(lambda v: v or "", lambda text: text.strip() or None),
        )
        self.run_button = self.button("Run QC", model.run, icon="check")
        self.table = w.HTML()
        self.histogram = figure_image()
        self.coverage = figure_image()
        model.observe(self._draw, names="qc")
        model.observe(self._draw_coverage, names="coverage")
        self.layout_body(
            w.HBox([self.footprint, self.min_gap_area]),
            w.HBox([self.settings_path, self.boundary]),
            self.run_button,
            self.table,
            w.HBox([self.histogram, self.coverage]),
        )

    def _draw_coverage(self, change):
        coverage = self.model.coverage
        self.coverage.value = (
            b"" if coverage is None else plots.to_png(plots.coverage_figure(coverage))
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
