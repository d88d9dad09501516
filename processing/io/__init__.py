"""Reading surveys (text, NMEA, Geonics, magnetometers); writing GeoPackages, rasters, styles."""

from ..crs import LOCAL_CRS_WKT, project_lonlat, utm_crs_for
from ._boundary import read_boundary
from ._columns import ALIASES, normalise_column_name
from ._geonics import MAX_INTERP_GAP_S, MAX_NEAREST_S, read_geonics
from ._geopackage import GeoPackageContents, read_geopackage, write_geopackage
from ._layers import FIXES_COLUMNS, GPKG_VERSION, VECTOR_LAYERS, fixes_table
from ._magmap import FIDUCIAL_CODES, UNPLACED_PROBLEMS, read_magmap_stn
from ._magnetometers import (
    MAGNETOMETER_FORMATS,
    TWO_SENSOR_CHANNELS,
    apply_sensor_separation,
    read_magarrow,
    read_magdrone,
)
from ._nmea import (
    FIX_PROBLEMS,
    epoch_seconds,
    gps_survey,
    parse_sentence,
    read_nmea,
)
from ._output_checks import check_geopackage_output, check_output
from ._outputs import (
    OutputLocationError,
    check_folder_writable,
    location_error,
    partial_path,
    remove_stale_partials,
    user_path,
    write_csv_tables,
    writing,
)
from ._positions import lag_applied_in_matching
from ._provenance import PROVENANCE_TABLE, read_provenance, sha256_of, write_provenance
from ._qgis_project import (
    PROJECT_LAYER_ORDER,
    QGIS_PROJECTS_TABLE,
    project_layers,
    read_qgis_project,
    write_qgis_project,
)
from ._rasters import grid_table_name
from ._readers import FORMATS, read_survey
from ._styles import write_styles

__all__ = [
    "read_survey",
    "read_boundary",
    "FORMATS",
    "ALIASES",
    "normalise_column_name",
    "LOCAL_CRS_WKT",
    "MAX_INTERP_GAP_S",
    "MAX_NEAREST_S",
    "project_lonlat",
    "utm_crs_for",
    "read_nmea",
    "gps_survey",
    "epoch_seconds",
    "parse_sentence",
    "FIX_PROBLEMS",
    "read_geonics",
    "read_magmap_stn",
    "read_magdrone",
    "read_magarrow",
    "apply_sensor_separation",
    "MAGNETOMETER_FORMATS",
    "TWO_SENSOR_CHANNELS",
    "FIDUCIAL_CODES",
    "UNPLACED_PROBLEMS",
    "FIXES_COLUMNS",
    "GPKG_VERSION",
    "check_geopackage_output",
    "check_output",
    "VECTOR_LAYERS",
    "GeoPackageContents",
    "fixes_table",
    "grid_table_name",
    "PROVENANCE_TABLE",
    "read_geopackage",
    "read_provenance",
    "PROJECT_LAYER_ORDER",
    "QGIS_PROJECTS_TABLE",
    "project_layers",
    "read_qgis_project",
    "write_qgis_project",
    "sha256_of",
    "lag_applied_in_matching",
    "write_geopackage",
    "write_provenance",
    "write_styles",
    "OutputLocationError",
    "check_folder_writable",
    "location_error",
    "partial_path",
    "remove_stale_partials",
    "user_path",
    "write_csv_tables",
    "writing",
]
