"""Modeling: trim, linearization, and a Lagrangian model builder."""

from rotorlab.modeling.inertia import bifilar_inertia
from rotorlab.modeling.lagrangian import LagrangianModel, lagrangian_model
from rotorlab.modeling.linearize import COMPLEX_STEP, NotComplexSafeWarning, linearize
from rotorlab.modeling.trim import OperatingPoint, operating_point, trim

__all__ = [
    "COMPLEX_STEP",
    "LagrangianModel",
    "NotComplexSafeWarning",
    "OperatingPoint",
    "bifilar_inertia",
    "lagrangian_model",
    "linearize",
    "operating_point",
    "trim",
]
