"""Open a cartgps GeoPackage in Debian's QGIS and report what QGIS sees, as JSON.

Run with Debian's python3 (python3-qgis), offscreen:
``QT_QPA_PLATFORM=offscreen /usr/bin/python3 check_geopackage.py OUT.gpkg RENDER.png [COG.tif ...]``
"""

import json
import sqlite3
import sys

from qgis.core import (
    Qgis,
    QgsApplication,
    QgsMapRendererParallelJob,
    QgsMapSettings,
    QgsRasterLayer,
    QgsVectorLayer,
)
from qgis.PyQt.QtCore import QSize
from qgis.PyQt.QtGui import QColor

path, png, *cogs = sys.argv[1:]
app = QgsApplication([], False)
app.initQgis()
messages = []


def on_message(message, tag, level):
    if level >= Qgis.Warning:
        messages.append(f"{tag}: {message}")


QgsApplication.messageLog().messageReceived.connect(on_message)

with sqlite3.connect(path) as db:
    contents = db.execute("SELECT table_name, data_type FROM gpkg_contents").fetchall()
report = {"qgis": Qgis.QGIS_VERSION, "layers": {}, "rasters": {}, "cogs": {}}
layers = []
for table, kind in contents:
    if kind == "features":
        layer = QgsVectorLayer(f"{path}|layername={table}", table, "ogr")
        count, ids, names, _descriptions, error = layer.listStylesInDatabase()
        renderer = layer.renderer()
        report["layers"][table] = {
            "valid": layer.isValid(),
            "crs": layer.crs().authid(),
            "features": layer.featureCount(),
            "db_styles": names,
            "renderer": renderer.type() if renderer else None,
            "renderer_attribute": getattr(renderer, "classAttribute", lambda: None)(),
            "labels": layer.labelsEnabled(),
            # a single symbol's first layer: its fill style ("b_diagonal": hatched)
            "symbol_style": renderer.symbol().symbolLayer(0).properties().get("style")
            if renderer is not None and renderer.type() == "singleSymbol"
            else None,
            "label_expression": layer.labeling().settings().fieldName
            if layer.labelsEnabled() and layer.labeling()
            else None,
        }
        layers.append(layer)
    elif kind == "2d-gridded-coverage":
        layer = QgsRasterLayer(f"GPKG:{path}:{table}", table, "gdal")
        dp = layer.dataProvider()
        report["rasters"][table] = {
            "valid": layer.isValid(),
            "crs": layer.crs().authid(),
            "width": layer.width(),
            "height": layer.height(),
            "has_nodata": bool(dp.sourceHasNoDataValue(1)),
            "nodata": dp.sourceNoDataValue(1),
        }
        layers.append(layer)
for tif in cogs:
    layer = QgsRasterLayer(tif, tif, "gdal")
    report["cogs"][tif] = {
        "valid": layer.isValid(),
        "crs": layer.crs().authid(),
        "renderer": layer.renderer().type() if layer.renderer() else None,
    }
    layers.append(layer)

settings = QgsMapSettings()
# the first layer draws on top: points and lines over the grids
shown = [lyr for lyr in layers if not lyr.name().startswith("grid_")]  # COGs carry the style
settings.setLayers(sorted(shown, key=lambda lyr: isinstance(lyr, QgsRasterLayer)))
settings.setBackgroundColor(QColor(255, 255, 255))
settings.setOutputSize(QSize(900, 700))
extent = shown[0].extent()
for layer in shown[1:]:
    extent.combineExtentWith(layer.extent())
settings.setExtent(extent)
settings.setDestinationCrs(shown[0].crs())
job = QgsMapRendererParallelJob(settings)
job.start()
job.waitForFinished()
report["rendered"] = job.renderedImage().save(png, "png")
report["messages"] = messages
print(json.dumps(report))
# every layer must go before exitQgis, or the process segfaults at exit
del job, settings, layer
layers.clear()
shown.clear()
app.exitQgis()
