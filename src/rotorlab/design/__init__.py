"""Design: pure functions returning frozen designs (LQR, LQI, placement, tracking, Kalman, PD,
H-infinity).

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
from rotorlab.design.pd import PDDesign, pd_from_frequency
from rotorlab.design.placement import acker, faster_poles, observer_gain, place, poles_on_arc
from rotorlab.design.tracking import (
    TrackingGains,
    feedforward_gain,
    reference_gain,
    tracking_gains,
)

__all__: list[str] = [
    "CondensedQP",
    "FiniteHorizonLQR",
    "HinfLoopShaping",
    "HinfOutputFeedback",
    "HinfStateFeedback",
    "KalmanDesign",
    "LQIDesign",
    "LQRDesign",
    "MPCDesign",
    "PDDesign",
    "SparseQP",
    "TargetSelection",
    "TrackingGains",
    "acker",
    "faster_poles",
    "feedforward_gain",
    "hinf_loop_shaping",
    "hinf_output_feedback",
    "hinf_state_feedback",
    "kalman",
    "lqi",
    "lqr",
    "lqr_finite",
    "mixed_sensitivity_plant",
    "mpc",
    "observer_gain",
    "pd_from_frequency",
    "place",
    "poles_on_arc",
    "prediction_matrices",
    "reference_gain",
    "riccati_step",
    "tracking_gains",
]
