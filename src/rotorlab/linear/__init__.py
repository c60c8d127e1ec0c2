"""Linear systems: StateSpace, discretization, analysis, norms, augmentations, interop."""

from rotorlab.linear.analysis import (
    ModalReport,
    controllability,
    ctrb,
    eigenvalue_condition,
    is_controllable,
    is_detectable,
    is_observable,
    is_stabilizable,
    is_stable,
    is_stable_eigenvalue,
    observability,
    obsv,
    poles,
    stability_margin,
)
from rotorlab.linear.augment import (
    with_input_delay,
    with_input_disturbance,
    with_integral_action,
    with_output_disturbance,
)
from rotorlab.linear.discretize import METHODS, discretize
from rotorlab.linear.interop import from_control, to_control
from rotorlab.linear.norms import HinfNorm, frequency_response, h2_norm, hinf_norm
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "METHODS",
    "HinfNorm",
    "ModalReport",
    "StateSpace",
    "controllability",
    "ctrb",
    "discretize",
    "eigenvalue_condition",
    "frequency_response",
    "from_control",
    "h2_norm",
    "hinf_norm",
    "is_controllable",
    "is_detectable",
    "is_observable",
    "is_stabilizable",
    "is_stable",
    "is_stable_eigenvalue",
    "observability",
    "obsv",
    "poles",
    "stability_margin",
    "to_control",
    "with_input_delay",
    "with_input_disturbance",
    "with_integral_action",
    "with_output_disturbance",
]
