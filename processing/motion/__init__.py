"""Cart motion: the sparse HMM kernels and :class:`CartMotionHMM`."""

from ._hmm import (
    forward_backward,
    viterbi,
)
from ._motion import (
    MOTION_KINDS,
    NO_FIX,
    CartMotionHMM,
    estimate_sigma,
)

__all__ = [
    "forward_backward",
    "viterbi",
    "MOTION_KINDS",
    "NO_FIX",
    "CartMotionHMM",
    "estimate_sigma",
]
