"""Dipole forward models and Jacobians, linear solves, position search, single and multi fits.

Modules: ``_kernels`` (numba kernels), ``_forward`` (forward models and Jacobians),
``_linear`` (design matrices and small solves), ``_search`` (position search),
``_problem`` (the least-squares problem and its solvers), ``_results`` (fit results),
``_single`` (one dipole), ``_multi`` (several, by model selection or seeds),
``_joint`` (joint refinement), ``_gates`` (several EMI time gates) and ``_background``
(background removal).
"""

from ._background import BACKGROUND_METHODS, remove_background
from ._forward import (
    EMI_PARAMETERS,
    KINDS,
    MAG_PARAMETERS,
    emi_jacobian,
    emi_response,
    mag_anomaly,
    mag_anomaly_induced,
    mag_jacobian,
)
from ._gates import GateFit, decay_rate, fit_gates
from ._joint import refine_joint
from ._linear import TENSOR_ENTRIES, axisymmetric, best_tensor, mag_design, tensor_design
from ._multi import CRITERIA, cancelling, effective_size, fit_multi, fit_seeded
from ._results import DipoleFit, MultiDipoleFit
from ._search import SEARCH_DEPTHS, candidates, joint_positions
from ._single import DEPTH_BOUNDS, fit_emi, fit_emi_grid, fit_mag, fit_mag_grid

__all__ = [
    "EMI_PARAMETERS",
    "MAG_PARAMETERS",
    "emi_jacobian",
    "emi_response",
    "mag_anomaly",
    "mag_anomaly_induced",
    "mag_jacobian",
    "SEARCH_DEPTHS",
    "TENSOR_ENTRIES",
    "axisymmetric",
    "best_tensor",
    "candidates",
    "joint_positions",
    "mag_design",
    "tensor_design",
    "BACKGROUND_METHODS",
    "CRITERIA",
    "DEPTH_BOUNDS",
    "KINDS",
    "DipoleFit",
    "MultiDipoleFit",
    "cancelling",
    "fit_emi",
    "fit_emi_grid",
    "fit_mag",
    "fit_mag_grid",
    "fit_multi",
    "fit_seeded",
    "effective_size",
    "refine_joint",
    "GateFit",
    "decay_rate",
    "fit_gates",
    "remove_background",
]
