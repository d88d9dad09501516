"""Cart motion: the sparse HMM kernels, their public driver and :class:`CartMotionHMM`."""

from ._cart_model import (
    MOTION_KINDS,
    estimate_sigma,
)
from ._hmm import (
    TransitionGraph,
    decode_chains,
    emission_classes,
    forward_backward,
    gaussian_emissions,
    table_emissions,
    viterbi,
)
from ._motion import (
    NO_FIX,
    CartMotionHMM,
)

__all__ = [
    "forward_backward",
    "viterbi",
    "TransitionGraph",
    "decode_chains",
    "emission_classes",
    "gaussian_emissions",
    "table_emissions",
    "MOTION_KINDS",
    "NO_FIX",
    "CartMotionHMM",
    "estimate_sigma",
]
