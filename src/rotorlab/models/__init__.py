"""Nonlinear rig models f(x, u, d, p) with typed, sourced parameters."""

from rotorlab.models.base import Model, ParamInfo, Params, param
from rotorlab.models.eagle import (
    EagleAttitudeConstants,
    EagleOnFloor,
    EagleParams,
    EagleQuadcopter,
    EagleWithIMU,
    estimate_eagle_inertia,
)
from rotorlab.models.helicopter import Helicopter3DOF, HelicopterParams
from rotorlab.models.pendulum import WheelPendulum, WheelPendulumParams
from rotorlab.models.quadrotor import (
    QUADROTOR_PRESETS,
    Quadrotor004Params,
    Quadrotor6DOF,
    QuadrotorParams,
)

__all__ = [
    "QUADROTOR_PRESETS",
    "EagleAttitudeConstants",
    "EagleOnFloor",
    "EagleParams",
    "EagleQuadcopter",
    "EagleWithIMU",
    "Helicopter3DOF",
    "HelicopterParams",
    "Model",
    "ParamInfo",
    "Params",
    "Quadrotor004Params",
    "Quadrotor6DOF",
    "QuadrotorParams",
    "WheelPendulum",
    "WheelPendulumParams",
    "estimate_eagle_inertia",
    "param",
]
