"""The vehicle model, written once: atmosphere, coefficients, forces and moments, the
11-state CFM, the COM decomposition, uncertainty and exact Jacobians.

Scalar kernels are numba-compiled and complex-step safe; the public functions broadcast
over leading batch dimensions.
"""

from .aero import Forces, forces_and_moments
from .atmosphere import dynamic_pressure_and_mach
from .cfm import INPUT_NAMES, INPUT_UNITS, N_INPUTS, N_STATES, STATE_NAMES, STATE_UNITS, cfm_rhs
from .com import COMTerms, com_decomposition, control_direction
from .jacobians import cfm_jacobians
from .uncertainty import (
    CASE_SIZES,
    UNCERTAIN_COEFFICIENTS,
    UNCERTAIN_KEYS,
    UncertaintySample,
    perturb_parameters,
    sample_uncertainty,
    uncertainty_case,
)
from .vector import as_packed, pack_parameters

__all__ = [
    "CASE_SIZES",
    "COMTerms",
    "Forces",
    "INPUT_NAMES",
    "INPUT_UNITS",
    "N_INPUTS",
    "N_STATES",
    "STATE_NAMES",
    "STATE_UNITS",
    "UNCERTAIN_COEFFICIENTS",
    "UNCERTAIN_KEYS",
    "UncertaintySample",
    "as_packed",
    "cfm_jacobians",
    "cfm_rhs",
    "com_decomposition",
    "control_direction",
    "dynamic_pressure_and_mach",
    "forces_and_moments",
    "pack_parameters",
    "perturb_parameters",
    "sample_uncertainty",
    "uncertainty_case",
]
