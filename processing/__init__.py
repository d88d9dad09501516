"""cartgps processing: readers, corrections, models and exports for cart-borne UXO surveys."""

from ._progress import Progress, as_progress
from ._version import VERSION as __version__
from .errors import (
    ColumnError,
    FormatError,
    OutputError,
    SurveyError,
    TooFewFixesError,
    ValueRangeError,
)
from .io import FORMATS, read_survey, write_geopackage
from .positioning import METHODS, Correction, correct
from .survey import Survey

__all__ = [
    "METHODS",
    "FORMATS",
    "ColumnError",
    "Correction",
    "FormatError",
    "OutputError",
    "Survey",
    "correct",
    "read_survey",
    "write_geopackage",
    "SurveyError",
    "TooFewFixesError",
    "ValueRangeError",
    "__version__",
    "Progress",
    "as_progress",
]
