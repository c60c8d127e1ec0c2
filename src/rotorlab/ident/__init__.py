"""System identification: experiments, preprocessing, grey-box prediction-error fits.

The pipeline of reference 002 (chapter 2) on any rig: excitation signals
(:mod:`~rotorlab.ident.signals`), experiments run in simulation with the project's
sensors, producing logs (:mod:`~rotorlab.ident.experiments`, :mod:`~rotorlab.ident.logs`),
preprocessing (:mod:`~rotorlab.ident.preprocess`: 002's high-pass filter, detrending,
resampling, calibration), grey-box models (:mod:`~rotorlab.ident.greybox`) fitted by
prediction-error least squares (simulation error, or the EKF's one-step-ahead
predictions; initial states optionally estimated) over several experiments
(:mod:`~rotorlab.ident.pem`), validated by MATLAB ``compare``'s NRMSE fit
(:mod:`~rotorlab.ident.validation`); linear black-box ARX and N4SID
(:mod:`~rotorlab.ident.blackbox`); noise covariances from rest logs and autocovariance
least squares (:mod:`~rotorlab.ident.noise`); the ``rotorlab identify`` workflow
(:mod:`~rotorlab.ident.identify`, :mod:`~rotorlab.ident.rigs`); 000's navigation model
from a flight log (:mod:`~rotorlab.ident.navigation`).
"""

from rotorlab.ident.blackbox import ArxModel, N4sidResult, arx, n4sid, simulate_discrete
from rotorlab.ident.experiments import (
    Experiment,
    InputPlayback,
    cosine_experiment,
    drop_test,
    encoders_002,
    input_experiment,
    measure_log,
    run_experiment,
    simulate_experiment,
)
from rotorlab.ident.greybox import (
    TIES_002,
    LinearGreyBox,
    RigGreyBox,
    drop_test_model_002,
    first_arm_model_002,
    process_noise_from_disturbance,
)
from rotorlab.ident.logs import ExperimentLog, LogFormatError, read_log, write_log
from rotorlab.ident.navigation import (
    despike,
    navigation_log,
    navigation_model,
    navigation_truth,
    thrust_coefficient,
)
from rotorlab.ident.navigation_noise import NavigationNoise, navigation_noise
from rotorlab.ident.noise import (
    NoiseCovariances,
    autocovariance_least_squares,
    innovations,
    kalman_from_log,
    measurement_covariance,
)
from rotorlab.ident.pem import Estimate, estimate, initial_state_fit
from rotorlab.ident.preprocess import (
    TAU_002,
    DiscreteFilter,
    calibrate_002,
    detrend,
    highpass,
    highpass_002,
    resample,
)
from rotorlab.ident.signals import chirp, cosine, prbs, steps, time_grid
from rotorlab.ident.simulation import simulate_outputs
from rotorlab.ident.validation import Comparison, autocorrelation, compare, nrmse_fit

__all__ = [
    "TAU_002",
    "TIES_002",
    "ArxModel",
    "Comparison",
    "DiscreteFilter",
    "Estimate",
    "Experiment",
    "ExperimentLog",
    "InputPlayback",
    "LinearGreyBox",
    "LogFormatError",
    "N4sidResult",
    "NavigationNoise",
    "NoiseCovariances",
    "RigGreyBox",
    "arx",
    "autocorrelation",
    "autocovariance_least_squares",
    "calibrate_002",
    "chirp",
    "compare",
    "cosine",
    "cosine_experiment",
    "despike",
    "detrend",
    "drop_test",
    "drop_test_model_002",
    "encoders_002",
    "estimate",
    "first_arm_model_002",
    "highpass",
    "highpass_002",
    "initial_state_fit",
    "innovations",
    "input_experiment",
    "kalman_from_log",
    "measure_log",
    "measurement_covariance",
    "n4sid",
    "navigation_log",
    "navigation_model",
    "navigation_noise",
    "navigation_truth",
    "nrmse_fit",
    "prbs",
    "process_noise_from_disturbance",
    "read_log",
    "resample",
    "run_experiment",
    "simulate_discrete",
    "simulate_experiment",
    "simulate_outputs",
    "steps",
    "thrust_coefficient",
    "time_grid",
    "write_log",
]
