"""Regenerate the QML style templates with QGIS itself (run with Debian's python3-qgis).

``QT_QPA_PLATFORM=offscreen /usr/bin/python3 processing/io/styles/make_styles.py``

The templates are QGIS's own serialisation (``saveNamedStyle``) of renderers built
here, so QGIS 3.22 reads them back exactly. The export fills them into the
GeoPackage's ``layer_styles`` table and beside each grid's GeoTIFF.
"""

from pathlib import Path

from qgis.core import (
    QgsApplication,
    QgsCategorizedSymbolRenderer,
    QgsColorRampShader,
    QgsFillSymbol,
    QgsLineSymbol,
    QgsMarkerSymbol,
    QgsPalLayerSettings,
    QgsProperty,
    QgsRasterShader,
    QgsRendererCategory,
    QgsSingleBandPseudoColorRenderer,
    QgsSingleSymbolRenderer,
    QgsSymbolLayer,
    QgsTextFormat,
    QgsVectorLayer,
    QgsVectorLayerSimpleLabeling,
)
from qgis.PyQt.QtGui import QFont

HERE = Path(__file__).resolve().parent
#: Motion kinds and their colours (colour-blind-safe Okabe-Ito palette).
KIND_COLOURS = {
    "forward": "#009E73",
    "detour-left": "#E69F00",
    "detour-right": "#CC79A7",
    "turn": "#0072B2",
    "stopped": "#999999",
}


def categorized(attr, geometry, size):
    """A renderer colouring features by motion kind."""
    cats = []
    for kind, colour in KIND_COLOURS.items():
        if geometry == "point":
            sym = QgsMarkerSymbol.createSimple(
                {"name": "circle", "color": colour, "size": str(size), "outline_style": "no"}
            )
        else:
            sym = QgsLineSymbol.createSimple({"color": colour, "width": str(size)})
        cats.append(QgsRendererCategory(kind, sym, kind))
    if geometry == "point":
        other = QgsMarkerSymbol.createSimple(
            {"name": "cross2", "color": "#D55E00", "size": str(size * 1.5)}
        )
        cats.append(QgsRendererCategory(None, other, "no motion state"))
    return QgsCategorizedSymbolRenderer(attr, cats)


def save(layer, name):
    """Write the layer's style as QGIS serialises it."""
    message, ok = layer.saveNamedStyle(str(HERE / f"{name}.qml"))
    assert ok, message
    print("wrote", HERE / f"{name}.qml")


def main():
    """Make every template."""
    app = QgsApplication([], False)
    app.initQgis()
    point = QgsVectorLayer("Point?field=motion_state:string", "fixes", "memory")
    point.setRenderer(categorized("motion_state", "point", 1.4))
    save(point, "fixes")

    line = QgsVectorLayer("LineString?field=kind:string", "segments", "memory")
    line.setRenderer(categorized("kind", "line", 0.8))
    save(line, "segments")

    for name, colour, width, dash in (
        ("track_raw", "#7f7f7f", 0.3, True),
        ("track_corrected", "#000000", 0.5, False),
    ):
        layer = QgsVectorLayer("LineString", name, "memory")
        sym = QgsLineSymbol.createSimple({"color": colour, "width": str(width)})
        if dash:
            sym.symbolLayer(0).setPenStyle(2)  # Qt.DashLine
        layer.setRenderer(QgsSingleSymbolRenderer(sym))
        save(layer, name)

    anomalies = QgsVectorLayer("Point?field=value:double", "anomalies", "memory")
    sym = QgsMarkerSymbol.createSimple({"name": "cross", "color": "#D55E00", "size": "3"})
    anomalies.setRenderer(QgsSingleSymbolRenderer(sym))
    save(anomalies, "anomalies")

    fits = QgsVectorLayer(
        "Point?field=depth:double&field=m2_m1:double&field=kind:string", "dipole_fits", "memory"
    )
    sym = QgsMarkerSymbol.createSimple(
        {
            "name": "circle",
            "color": "255,255,255,0",
            "outline_color": "#D55E00",
            "outline_width": "0.6",
            "size": "3",
        }
    )
    # sized by m2/m1: ordnance-like elongated targets (2-10) stand out
    sym.symbolLayer(0).setDataDefinedProperty(
        QgsSymbolLayer.PropertySize,
        QgsProperty.fromExpression(
            'CASE WHEN "m2_m1" IS NULL THEN 3 ELSE 2 + 0.6 * min(coalesce("m2_m1", 1), 12) END'
        ),
    )
    fits.setRenderer(QgsSingleSymbolRenderer(sym))
    settings = QgsPalLayerSettings()
    settings.fieldName = "format_number(\"depth\", 2) || ' m'"
    settings.isExpression = True
    fmt = QgsTextFormat()
    fmt.setFont(QFont("Sans", 8))
    fmt.setSize(8)
    settings.setFormat(fmt)
    fits.setLabeling(QgsVectorLayerSimpleLabeling(settings))
    fits.setLabelsEnabled(True)
    save(fits, "dipole_fits")
    save_targets_style()

    # the gaps in coverage: hatched, so the ground under them stays visible
    gaps = QgsVectorLayer("Polygon?field=area_m2:double", "coverage_gaps", "memory")
    sym = QgsFillSymbol.createSimple(
        {
            "color": "#D55E00",
            "style": "b_diagonal",
            "outline_color": "#D55E00",
            "outline_width": "0.4",
        }
    )
    gaps.setRenderer(QgsSingleSymbolRenderer(sym))
    save(gaps, "coverage_gaps")

    save_grid_template()
    app.exitQgis()


def save_targets_style():
    """The dig list: a marker per target, its radius_95 circle to scale, labelled id and rank."""
    from qgis.core import QgsSimpleMarkerSymbolLayer, QgsUnitTypes

    targets = QgsVectorLayer(
        "Point?field=target_id:string&field=rank:integer&field=radius_95_m:double",
        "targets",
        "memory",
    )
    sym = QgsMarkerSymbol.createSimple(
        {"name": "diamond", "color": "#CC0000", "outline_color": "#000000", "size": "2.6"}
    )
    # the search circle: 2 x radius_95 across, in map units (metres), dashed
    circle = QgsSimpleMarkerSymbolLayer.create(
        {
            "name": "circle",
            "color": "255,255,255,0",
            "outline_color": "#CC0000",
            "outline_style": "dash",
            "outline_width": "0.4",
            "size": "1",
        }
    )
    circle.setSizeUnit(QgsUnitTypes.RenderMapUnits)
    circle.setDataDefinedProperty(
        QgsSymbolLayer.PropertySize, QgsProperty.fromExpression('2 * coalesce("radius_95_m", 0)')
    )
    sym.insertSymbolLayer(0, circle)
    targets.setRenderer(QgsSingleSymbolRenderer(sym))
    settings = QgsPalLayerSettings()
    settings.fieldName = '"target_id" || \' #\' || "rank"'
    settings.isExpression = True
    fmt = QgsTextFormat()
    fmt.setFont(QFont("Sans", 9))
    fmt.setSize(9)
    settings.setFormat(fmt)
    targets.setLabeling(QgsVectorLayerSimpleLabeling(settings))
    targets.setLabelsEnabled(True)
    save(targets, "targets")


#: Placeholders the export replaces with each grid's value range.
GRID_MIN, GRID_MAX = -1234.5, 6789.5


def save_grid_template():
    """A pseudocolour (viridis) style for float grids, min/max left as placeholders."""
    import tempfile

    from osgeo import gdal
    from qgis.core import QgsRasterLayer, QgsStyle

    with tempfile.TemporaryDirectory() as tmp:
        path = f"{tmp}/g.tif"
        ds = gdal.GetDriverByName("GTiff").Create(path, 4, 4, 1, gdal.GDT_Float32)
        ds.GetRasterBand(1).Fill(1.0)
        ds = None
        layer = QgsRasterLayer(path, "grid")
        ramp = QgsStyle.defaultStyle().colorRamp("Viridis")
        shader_fn = QgsColorRampShader(GRID_MIN, GRID_MAX, ramp)
        shader_fn.classifyColorRamp(9)
        shader = QgsRasterShader()
        shader.setRasterShaderFunction(shader_fn)
        renderer = QgsSingleBandPseudoColorRenderer(layer.dataProvider(), 1, shader)
        renderer.setClassificationMin(GRID_MIN)
        renderer.setClassificationMax(GRID_MAX)
        layer.setRenderer(renderer)
        save(layer, "grid")
        del layer


if __name__ == "__main__":
    main()
