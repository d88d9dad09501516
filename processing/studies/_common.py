"""What the studies share: stable seed keys."""

from __future__ import annotations

import struct

__all__ = ["float_key"]


def float_key(value):
    """A float's IEEE-754 bit pattern as a non-negative int (a stable seed key)."""
    return struct.unpack("<Q", struct.pack("<d", float(value) + 0.0))[0]
