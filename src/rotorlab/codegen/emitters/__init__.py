"""The C emitters of the runtime laws, one module per concept (importing registers them).

=====================  ===============================================================
module                 registers
=====================  ===============================================================
``state_feedback``     StateFeedback, IntegralStateFeedback
``allocation``         Allocated (a controller, then RotorPriorityAllocation)
``pid``                PID
``estimators``         Observer, SteadyStateKalman, KalmanFilter
``differentiator``     EncoderDifferentiator
``nonlinear_kalman``   NonlinearPredictionKalman (model C from rotorlab.codegen.models)
``ekf``                ExtendedKalmanFilter (model f and Jacobian C from codegen.models)
``ukf``                UnscentedKalmanFilter (model f C from rotorlab.codegen.models)
``filters``            MedianFilter, TiltCorrection
``mpc``                MPC (condensed box QP)
``tracking``           TrackingIntegral
``output_feedback``    OutputFeedback (any registered controller, estimator, applied map)
``actuators``          Saturation, RotorSaturation (OutputFeedback.applied)
``attitude``           QuaternionKalman, QuaternionAttitudeFeedback (000's quaternion loop)
``robust``             PositionAttitudeCascade of ESSPC and NonlinearHinfAttitude (003)
=====================  ===============================================================
"""

from rotorlab.codegen.emitters import (
    actuators,
    allocation,
    attitude,
    differentiator,
    ekf,
    estimators,
    filters,
    mpc,
    nonlinear_kalman,
    output_feedback,
    pid,
    robust,
    state_feedback,
    tracking,
    ukf,
)

__all__ = [
    "actuators",
    "allocation",
    "attitude",
    "differentiator",
    "ekf",
    "estimators",
    "filters",
    "mpc",
    "nonlinear_kalman",
    "output_feedback",
    "pid",
    "robust",
    "state_feedback",
    "tracking",
    "ukf",
]
