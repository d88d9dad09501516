"""cartgps processing: readers, corrections, models and exports for cart-borne UXO surveys."""

from .errors import (
    ColumnError,
    FormatError,
    OutputError,
    SurveyError,
    TooFewFixesError,
    ValueRangeError,
)
from .correction import METHODS, Correction, correct
from .export import write_geopackage
from .survey import Survey

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "ColumnError",
    "Correction",
    "FormatError",
    "OutputError",
    "Survey",
    "correct",
    "write_geopackage",
    "SurveyError",
    "TooFewFixesError",
    "ValueRangeError",
    "__version__",
]
