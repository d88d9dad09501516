"""Gridding, picking, levels, grouping, weights, backfits, selection, fits, QC, coverage, dig list.

:func:`fit_anomalies` is the one anomaly-fitting path (``cartgps process``, the report and
the dipoles panel); :class:`AnomalySettings` holds its tuned values. Conventions (axes,
units, progress): ``docs/conventions.md``.
"""

from ._backfit import backfit_channel, model_near, sweep_layers, window
from ._channels import (
    EMI_WORDS,
    MAG_WORDS,
    NOT_MAG_WORDS,
    SensorChannels,
    guess_channels,
)
from ._coverage import (
    DEFAULT_FOOTPRINT,
    FOOTPRINTS,
    HULL_SPACINGS,
    Coverage,
    default_footprint,
    gap_table,
    survey_coverage,
    swath,
    track_hull,
)
from ._diglist import (
    DIGLIST_COLUMNS,
    LISTED,
    LOW_CONFIDENCE,
    MATCH_FLOOR,
    MATCH_MAX,
    TOI_RATIO,
    dig_list,
    match_fits,
)
from ._fitting import AnomalyFits, fit_anomalies, fits_table, refit_close
from ._gate_fits import refit_gates
from ._gridding import (
    DEFAULT_MAX_DISTANCE,
    GRID_METHODS,
    NODATA,
    Grid,
    grid,
    grid_channel,
)
from ._group_map import GroupMap
from ._grouping import group_labels, join_picks, link_picks, pick_anomalies
from ._levels import level_groups, level_window, levelled_readings, remove_level, running_level
from ._neighbours import FixTree
from ._qc import QC_COLUMNS, QC_STATUSES, SurveyQC, survey_qc
from ._qc_settings import QCSettings, read_qc_settings
from ._qc_tracks import along_track_steps, long_passes, neighbour_distances, survey_passes
from ._selection import dedupe, keep_strong
from ._settings import AnomalySettings
from ._target_errors import (
    DEFAULT_CORRELATION,
    PositionErrorModel,
    TargetError,
    radius_95,
    target_covariance,
)
from ._targets import (
    DEFAULT_N_SIGMA,
    DEFAULT_SEPARATION,
    PAIR_DISTANCE,
    PICK_KINDS,
    background_level,
    merge_lobes,
    noise_level,
    pick,
    robust_threshold,
)
from ._weights import data_errors

__all__ = [
    "GRID_METHODS",
    "DEFAULT_MAX_DISTANCE",
    "NODATA",
    "Grid",
    "grid",
    "grid_channel",
    "DEFAULT_N_SIGMA",
    "DEFAULT_SEPARATION",
    "PAIR_DISTANCE",
    "PICK_KINDS",
    "background_level",
    "merge_lobes",
    "noise_level",
    "pick",
    "robust_threshold",
    "EMI_WORDS",
    "MAG_WORDS",
    "NOT_MAG_WORDS",
    "SensorChannels",
    "guess_channels",
    "AnomalySettings",
    "level_groups",
    "level_window",
    "levelled_readings",
    "remove_level",
    "running_level",
    "data_errors",
    "group_labels",
    "link_picks",
    "join_picks",
    "pick_anomalies",
    "dedupe",
    "keep_strong",
    "backfit_channel",
    "model_near",
    "sweep_layers",
    "window",
    "FixTree",
    "GroupMap",
    "refit_close",
    "AnomalyFits",
    "fit_anomalies",
    "fits_table",
    "refit_gates",
    "QC_COLUMNS",
    "QC_STATUSES",
    "QCSettings",
    "SurveyQC",
    "read_qc_settings",
    "survey_qc",
    "along_track_steps",
    "long_passes",
    "neighbour_distances",
    "survey_passes",
    "Coverage",
    "DEFAULT_FOOTPRINT",
    "FOOTPRINTS",
    "HULL_SPACINGS",
    "default_footprint",
    "survey_coverage",
    "swath",
    "gap_table",
    "track_hull",
    "DIGLIST_COLUMNS",
    "LISTED",
    "LOW_CONFIDENCE",
    "MATCH_FLOOR",
    "MATCH_MAX",
    "TOI_RATIO",
    "dig_list",
    "match_fits",
    "DEFAULT_CORRELATION",
    "PositionErrorModel",
    "TargetError",
    "radius_95",
    "target_covariance",
]
