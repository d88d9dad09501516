"""The default QGIS styles of an export: ``layer_styles`` rows for the vector layers, QML for grids.

The QML templates in ``processing/io/styles`` were made by QGIS itself. QGIS styles a
vector layer of a GeoPackage from its ``layer_styles`` table and a raster only from a
same-name ``.qml`` sidecar.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "STYLES",
    "rescaled_grid_qml",
    "write_styles",
]

#: The folder of the QML templates.
STYLES = Path(__file__).resolve().parent / "styles"


def write_styles(path, layers):
    """Default QGIS styles in ``layer_styles``, as QGIS looks them up.

    QGIS finds a layer's default style by ``f_table_schema = ''`` (empty, not NULL),
    ``f_table_name`` and ``f_geometry_column`` (the real geometry column name), the
    QML as text, and the table registered in ``gpkg_contents`` as ``attributes``.
    """
    import sqlite3

    with sqlite3.connect(path) as db:
        db.execute(
            """CREATE TABLE IF NOT EXISTS layer_styles (
                id INTEGER PRIMARY KEY AUTOINCREMENT,
                f_table_catalog TEXT(256), f_table_schema TEXT(256), f_table_name TEXT(256),
                f_geometry_column TEXT(256), styleName TEXT(30), styleQML TEXT, styleSLD TEXT,
                useAsDefault BOOLEAN, description TEXT, owner TEXT(30), ui TEXT(30),
                update_time DATETIME DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')))"""
        )
        db.execute(
            """INSERT INTO gpkg_contents (table_name, data_type, identifier, last_change)
               VALUES ('layer_styles', 'attributes', 'layer_styles',
                       strftime('%Y-%m-%dT%H:%M:%fZ','now'))"""
        )
        for name in layers:
            (geom_col,) = db.execute(
                "SELECT column_name FROM gpkg_geometry_columns WHERE table_name = ?", (name,)
            ).fetchone()
            qml = (STYLES / f"{name}.qml").read_text("utf-8")
            db.execute(
                """INSERT INTO layer_styles (f_table_catalog, f_table_schema, f_table_name,
                       f_geometry_column, styleName, styleQML, styleSLD, useAsDefault,
                       description, owner, ui, update_time)
                   VALUES ('', '', ?, ?, ?, ?, '', 1, ?, '', '',
                           strftime('%Y-%m-%dT%H:%M:%fZ','now'))""",
                (name, geom_col, name, qml, f"cartgps default style for {name}"),
            )


def rescaled_grid_qml(vmin, vmax):
    """The grid style template with its colour ramp stretched over [vmin, vmax]."""
    import xml.etree.ElementTree as ET

    template_min, template_max = -1234.5, 6789.5  # placeholders of make_styles.py
    tree = ET.parse(STYLES / "grid.qml")
    span = (vmax - vmin) or 1.0

    def rescale(text):
        t = (float(text) - template_min) / (template_max - template_min)
        return repr(vmin + t * span)

    for node in tree.iter():
        for attr in ("classificationMin", "minimumValue"):
            if attr in node.attrib:
                node.attrib[attr] = repr(float(vmin))
        for attr in ("classificationMax", "maximumValue"):
            if attr in node.attrib:
                node.attrib[attr] = repr(float(vmin + span))
        if node.tag == "item" and "value" in node.attrib:
            node.attrib["value"] = rescale(node.attrib["value"])
            node.attrib["label"] = f"{float(node.attrib['value']):.4g}"
    return "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n" + ET.tostring(
        tree.getroot(), encoding="unicode"
    )
