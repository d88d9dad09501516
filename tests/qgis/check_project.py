"""Load the QGIS project stored in a cartgps GeoPackage with Debian's QGIS; report it as JSON.

Run with Debian's python3 (python3-qgis), offscreen:
``QT_QPA_PLATFORM=offscreen /usr/bin/python3 check_project.py OUT.gpkg NAME RENDER.png``

It reads ``geopackage:OUT.gpkg?projectName=NAME`` as QGIS's "Project > Open From >
GeoPackage" does, reports every layer (validity, renderer, labels), compares each vector
renderer with the default style QGIS gives the same layer from ``layer_styles``, renders the
visible layers on the project's default view, and counts the hues of each grid drawn alone,
as the project styles it and, for a control, as QGIS opens the table without the project.
"""

import colorsys
import json
import sys

from qgis.core import (
    Qgis,
    QgsApplication,
    QgsMapRendererParallelJob,
    QgsMapSettings,
    QgsProject,
    QgsRasterLayer,
    QgsVectorLayer,
)
from qgis.PyQt.QtCore import QSize
from qgis.PyQt.QtGui import QColor

path, name, png = sys.argv[1:]
WIDTH, HEIGHT = 900, 700
app = QgsApplication([], False)
app.initQgis()
messages = []


def on_message(message, tag, level):
    if level >= Qgis.Warning:
        messages.append(f"{tag}: {message}")


QgsApplication.messageLog().messageReceived.connect(on_message)
project = QgsProject.instance()
report = {"qgis": Qgis.QGIS_VERSION, "read": project.read(f"geopackage:{path}?projectName={name}")}
root = project.layerTreeRoot()
for node in root.findLayers():  # what opening the project does, before anything is drawn
    node.layer().extent()
app.processEvents()
report["messages_on_read"] = list(messages)
report["order"] = [node.layer().name() for node in root.findLayers()]
report["visible"] = [node.layer().name() for node in root.findLayers() if node.isVisible()]
report["crs"] = project.crs().authid()
report["title"] = project.title()
view = project.viewSettings().defaultViewExtent()
report["view"] = [view.xMinimum(), view.yMinimum(), view.xMaximum(), view.yMaximum()]
report["layers"] = {}
standalone = []
for node in root.findLayers():
    layer = node.layer()
    renderer = layer.renderer()
    info = {
        "valid": layer.isValid(),
        "kind": "raster" if isinstance(layer, QgsRasterLayer) else "vector",
        "crs": layer.crs().authid(),
        "source": layer.source(),
        "renderer": renderer.type() if renderer else None,
    }
    if isinstance(layer, QgsVectorLayer):
        # the same table opened alone takes its default style from layer_styles
        alone = QgsVectorLayer(layer.source(), layer.name(), "ogr")
        standalone.append(alone)
        info["labels"] = layer.labelsEnabled()
        info["renderer_attribute"] = getattr(renderer, "classAttribute", lambda: None)()
        info["same_as_layer_styles"] = (
            renderer.dump() == alone.renderer().dump()
            and layer.labelsEnabled() == alone.labelsEnabled()
        )
        info["features"] = layer.featureCount()
    else:
        info["band"] = renderer.band() if renderer else None
        shader = renderer.shader().rasterShaderFunction() if renderer else None
        info["ramp"] = (
            [shader.minimumValue(), shader.maximumValue(), len(shader.colorRampItemList())]
            if shader
            else None
        )
        info["nodata"] = layer.dataProvider().sourceNoDataValue(1)
        extent = layer.extent()
        info["extent"] = [
            extent.xMinimum(),
            extent.yMinimum(),
            extent.xMaximum(),
            extent.yMaximum(),
        ]
    report["layers"][layer.name()] = info


def render(layers, extent, out=None):
    """Draw layers (top first) over an extent of the project CRS; the image."""
    settings = QgsMapSettings()
    settings.setLayers(layers)
    settings.setBackgroundColor(QColor(255, 255, 255))
    settings.setOutputSize(QSize(WIDTH, HEIGHT))
    settings.setDestinationCrs(project.crs())
    settings.setExtent(extent)
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    image = job.renderedImage()
    if out is not None:
        report["rendered"] = image.save(out, "png")
    return image


def hues(image, step=3):
    """Distinct 10-degree hue bins among the saturated pixels of an image (grey gives 0)."""
    bins = set()
    for x in range(0, image.width(), step):
        for y in range(0, image.height(), step):
            c = QColor(image.pixel(x, y))
            h, s, v = colorsys.rgb_to_hsv(c.redF(), c.greenF(), c.blueF())
            if s > 0.3 and v > 0.2:
                bins.add(int(h * 36))
    return len(bins)


shown = [node.layer() for node in root.findLayers() if node.isVisible()]
report["hues"] = hues(render(shown, view, png))
for node in root.findLayers():
    layer = node.layer()
    if isinstance(layer, QgsRasterLayer):  # each grid alone, as the project styles it
        info = report["layers"][layer.name()]
        info["hues"] = hues(render([layer], layer.extent()))
        # the control: the same table opened from the GeoPackage without the project
        plain = QgsRasterLayer(f"GPKG:{path}:{layer.name()}", layer.name(), "gdal")
        standalone.append(plain)
        info["hues_without_project"] = hues(render([plain], layer.extent()))
        info["renderer_without_project"] = plain.renderer().type()
report["messages"] = messages
print(json.dumps(report))
# every layer (and every name that holds one) must go before exitQgis, or the exit crashes
for held in ("layer", "node", "renderer", "shader", "alone", "plain", "root"):
    globals().pop(held, None)
standalone.clear()
project.clear()
app.exitQgis()
