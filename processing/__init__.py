"""cartgps processing: readers, corrections, models and exports for cart-borne UXO surveys."""

from .correction import METHODS, Correction, correct
from .errors import (
    ColumnError,
    FormatError,
    OutputError,
    SurveyError,
    TooFewFixesError,
    ValueRangeError,
)
from .export import write_geopackage
from .readers import FORMATS, read_survey
from .survey import Survey

__version__ = "0.1.0"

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
]
