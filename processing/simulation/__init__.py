"""The simulator: idealized and realistic surveys, terrain and cart physics, simulated sensors."""

from ._gps_errors import gps_errors
from ._latency import inject_latency
from ._paths import (
    DETOURS,
    IDEALIZED_PATHS,
    MOTION_KINDS,
    SINE_AMPLITUDE,
    Detour,
    idealized_curvature,
    idealized_path,
    realistic_ground_path,
)
from ._sensors import (
    DEFAULT_FIELD,
    DEFAULT_TARGETS,
    BuriedTarget,
    gate_factors,
    imu_log,
    sensor_channels,
    target_table,
)
from ._simulate import (
    DEFAULT_CRS,
    SIMULATIONS,
    SimulatedSurvey,
    idealized_survey,
    realistic_survey,
    simulate,
)
from ._strip import ARRAY_SENSORS, STRIP_HEIGHT, VerificationStrip, verification_strip
from ._terrain import (
    DEFAULT_BUMPS,
    Bump,
    Terrain,
    antenna_offset,
    cart_attitude,
    terrain_upward,
)

__all__ = [
    "IDEALIZED_PATHS",
    "SIMULATIONS",
    "MOTION_KINDS",
    "DETOURS",
    "DEFAULT_BUMPS",
    "DEFAULT_CRS",
    "SINE_AMPLITUDE",
    "Bump",
    "Detour",
    "Terrain",
    "SimulatedSurvey",
    "idealized_path",
    "idealized_curvature",
    "idealized_survey",
    "gps_errors",
    "terrain_upward",
    "cart_attitude",
    "antenna_offset",
    "realistic_ground_path",
    "realistic_survey",
    "simulate",
    "BuriedTarget",
    "DEFAULT_TARGETS",
    "DEFAULT_FIELD",
    "gate_factors",
    "target_table",
    "sensor_channels",
    "imu_log",
    "inject_latency",
    "ARRAY_SENSORS",
    "STRIP_HEIGHT",
    "VerificationStrip",
    "verification_strip",
]
