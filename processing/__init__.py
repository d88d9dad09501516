"""cartgps processing: readers, corrections, models and exports for cart-borne UXO surveys."""

from .errors import (
    ColumnError,
    FormatError,
    OutputError,
    SurveyError,
    TooFewFixesError,
    ValueRangeError,
)
from .survey import Survey

__version__ = "0.1.0"

__all__ = [
    "ColumnError",
    "FormatError",
    "OutputError",
    "Survey",
    "SurveyError",
    "TooFewFixesError",
    "ValueRangeError",
    "__version__",
]
