"""Runtime laws with explicit state: ``init() -> s``, ``step(s, ...) -> (out, s')``, pure."""

from rotorlab.laws.allocation import Allocated, RotorPriorityAllocation
from rotorlab.laws.attitude import QuaternionAttitudeFeedback, QuaternionKalman
from rotorlab.laws.autopilot import Autopilot, AutopilotState, AutopilotTrace, NavigationStep
from rotorlab.laws.base import Controller, Estimator
from rotorlab.laws.cascade import CascadeState, PositionAttitudeCascade
from rotorlab.laws.differentiator import DifferentiatorState, EncoderDifferentiator
from rotorlab.laws.ekf import ExtendedKalmanFilter
from rotorlab.laws.flight_modes import (
    FlightEvent,
    FlightEventCode,
    FlightInputs,
    FlightMode,
    FlightModeConfig,
    FlightModeMachine,
    FlightModeState,
    FlightOutput,
    flight_log,
    load_flight_mode_config,
)
from rotorlab.laws.flight_stack import (
    FLIGHT_RECORD,
    PILOT_SIGNALS,
    FlightStack,
    FlightStackState,
)
from rotorlab.laws.hinf_attitude import HinfAttitudeState, NonlinearHinfAttitude
from rotorlab.laws.kalman import KalmanFilter, KalmanState, SteadyStateKalman
from rotorlab.laws.median_filter import MedianFilter, MedianState
from rotorlab.laws.mpc import MPC, MPCInfo, MPCState
from rotorlab.laws.navigation import NavigationFilter, NavigationState
from rotorlab.laws.navigation_control import NavigationController, NavigationControlState
from rotorlab.laws.nonlinear_kalman import NonlinearPredictionKalman
from rotorlab.laws.observer import EstimatorState, Observer
from rotorlab.laws.output_feedback import OutputFeedback, OutputFeedbackState
from rotorlab.laws.pid import PID, PIDState
from rotorlab.laws.qp_solvers import DAQPSolver, OSQPSolver, QPResult
from rotorlab.laws.scheduled import ScheduledStateFeedback
from rotorlab.laws.sspc import ESSPC, ESSPC_REFERENCES, ESSPCState, esspc_reference_of
from rotorlab.laws.state_feedback import (
    ANTI_WINDUP,
    IntegralState,
    IntegralStateFeedback,
    StateFeedback,
)
from rotorlab.laws.swingup import HandoverRule, SwingUpLaw, SwingUpState
from rotorlab.laws.tilt_correction import TiltCorrection
from rotorlab.laws.tracking import TrackingIntegral
from rotorlab.laws.ukf import UnscentedKalmanFilter

__all__ = [
    "ANTI_WINDUP",
    "ESSPC",
    "ESSPC_REFERENCES",
    "FLIGHT_RECORD",
    "MPC",
    "PID",
    "PILOT_SIGNALS",
    "Allocated",
    "Autopilot",
    "AutopilotState",
    "AutopilotTrace",
    "CascadeState",
    "Controller",
    "DAQPSolver",
    "DifferentiatorState",
    "ESSPCState",
    "EncoderDifferentiator",
    "Estimator",
    "EstimatorState",
    "ExtendedKalmanFilter",
    "FlightEvent",
    "FlightEventCode",
    "FlightInputs",
    "FlightMode",
    "FlightModeConfig",
    "FlightModeMachine",
    "FlightModeState",
    "FlightOutput",
    "FlightStack",
    "FlightStackState",
    "HandoverRule",
    "HinfAttitudeState",
    "IntegralState",
    "IntegralStateFeedback",
    "KalmanFilter",
    "KalmanState",
    "MPCInfo",
    "MPCState",
    "MedianFilter",
    "MedianState",
    "NavigationControlState",
    "NavigationController",
    "NavigationFilter",
    "NavigationState",
    "NavigationStep",
    "NonlinearHinfAttitude",
    "NonlinearPredictionKalman",
    "OSQPSolver",
    "Observer",
    "OutputFeedback",
    "OutputFeedbackState",
    "PIDState",
    "PositionAttitudeCascade",
    "QPResult",
    "QuaternionAttitudeFeedback",
    "QuaternionKalman",
    "RotorPriorityAllocation",
    "ScheduledStateFeedback",
    "StateFeedback",
    "SteadyStateKalman",
    "SwingUpLaw",
    "SwingUpState",
    "TiltCorrection",
    "TrackingIntegral",
    "UnscentedKalmanFilter",
    "esspc_reference_of",
    "flight_log",
    "load_flight_mode_config",
]
