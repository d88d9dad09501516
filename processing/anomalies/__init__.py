"""Gridding, anomaly picking and levels, and sensor-channel guessing."""

from ._channels import (
    EMI_WORDS,
    MAG_WORDS,
    NOT_MAG_WORDS,
    SensorChannels,
    guess_channels,
)
from ._gridding import (
    DEFAULT_MAX_DISTANCE,
    GRID_METHODS,
    NODATA,
    Grid,
    grid,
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

__all__ = [
    "GRID_METHODS",
    "DEFAULT_MAX_DISTANCE",
    "NODATA",
    "Grid",
    "grid",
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
]
