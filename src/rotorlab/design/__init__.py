"""Design: pure functions returning frozen designs (LQR, LQI, placement, tracking, Kalman, PD,
H-infinity, 003's nonlinear H-infinity attitude gains and E-SSPC predictions).

Sign convention: u = u_eq - K (x - x_eq), so A - B K is the closed loop; observers
x̂⁺ = A x̂ + B u + L (y - C x̂ - D u), so A - L C is the error dynamics.
"""

from rotorlab.design.hinf import (
    HinfLoopShaping,
    HinfOutputFeedback,
    HinfStateFeedback,
    hinf_loop_shaping,
    hinf_output_feedback,
    hinf_state_feedback,
    mixed_sensitivity_plant,
)
from rotorlab.design.hinf_attitude import HinfAttitudeDesign, hinf_attitude_design
from rotorlab.design.kalman import KalmanDesign, kalman
from rotorlab.design.lqr import (
    FiniteHorizonLQR,
    LQIDesign,
    LQRDesign,
    lqi,
    lqr,
    lqr_finite,
    riccati_step,
)
from rotorlab.design.mpc import (
    CondensedQP,
    MPCDesign,
    SparseQP,
    TargetSelection,
    mpc,
    prediction_matrices,
)
from rotorlab.design.navigation_control import (
    AxisWeights,
    NavigationDesign,
    axis_model,
    navigation_lqi,
)
from rotorlab.design.pd import PDDesign, pd_from_frequency
from rotorlab.design.placement import acker, faster_poles, observer_gain, place, poles_on_arc
from rotorlab.design.sspc import (
    ScaledGain,
    SSPCPrediction,
    axis_error_model,
    predictive_gain,
    scaled_gain,
    sspc_prediction,
    terminal_weight,
)
from rotorlab.design.tracking import (
    TrackingGains,
    feedforward_gain,
    reference_gain,
    tracking_gains,
)

__all__: list[str] = [
    "AxisWeights",
    "CondensedQP",
    "FiniteHorizonLQR",
    "HinfAttitudeDesign",
    "HinfLoopShaping",
    "HinfOutputFeedback",
    "HinfStateFeedback",
    "KalmanDesign",
    "LQIDesign",
    "LQRDesign",
    "MPCDesign",
    "NavigationDesign",
    "PDDesign",
    "SSPCPrediction",
    "ScaledGain",
    "SparseQP",
    "TargetSelection",
    "TrackingGains",
    "acker",
    "axis_error_model",
    "axis_model",
    "faster_poles",
    "feedforward_gain",
    "hinf_attitude_design",
    "hinf_loop_shaping",
    "hinf_output_feedback",
    "hinf_state_feedback",
    "kalman",
    "lqi",
    "lqr",
    "lqr_finite",
    "mixed_sensitivity_plant",
    "mpc",
    "navigation_lqi",
    "observer_gain",
    "pd_from_frequency",
    "place",
    "poles_on_arc",
    "prediction_matrices",
    "predictive_gain",
    "reference_gain",
    "riccati_step",
    "scaled_gain",
    "sspc_prediction",
    "terminal_weight",
    "tracking_gains",
]
