"""What the studies share: stable seed keys and the check of a number of realizations."""

from __future__ import annotations

import struct

import numpy as np

from ..errors import SurveyError


def _float_key(value):
    """A float's IEEE-754 bit pattern as a non-negative int (a stable seed key)."""
    return struct.unpack("<Q", struct.pack("<d", float(value) + 0.0))[0]


def _check_realizations(realizations, minimum=1):
    """A whole number of realizations, at least ``minimum``."""
    if isinstance(realizations, bool) or not isinstance(realizations, (int, np.integer)):
        raise SurveyError(
            f"realizations must be a whole number >= {minimum}, got {realizations!r}",
            fix="pass e.g. realizations=100",
        )
    if realizations < minimum:
        why = " (a standard error needs two)" if minimum == 2 else ""
        raise SurveyError(
            f"realizations must be >= {minimum}{why}, got {realizations}",
            fix="pass e.g. realizations=100",
        )
