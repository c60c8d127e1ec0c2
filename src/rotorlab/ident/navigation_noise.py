"""The covariances of 000's navigation filter from a hover log (000 section X: "use the
logs to determine the covariance matrices of w_k and v_k").

Input: the log of :func:`rotorlab.laws.navigation.navigation_measurement`, ``y_nav = (x,
y, z, a1, a2)`` at the IMU rate, NaN where the camera or sonar did not deliver. Per
measurement group of :data:`rotorlab.laws.navigation.GROUPS`:

- ``camera`` (x, y): :func:`~rotorlab.ident.measurement_covariance` (``"difference"``:
  half the covariance of successive frames, insensitive to the slow hover drift), over
  the frames that arrived;
- ``sonar`` (z): the same with ``"robust"`` on the **raw** (tilt-corrected, not
  median-filtered) readings: it drops the 0 m / 5 m outliers. (A moving median's output
  is correlated over its window, so its differences say little about its variance; the
  raw variance is the conservative choice for the filtered reading, whose variance is
  about 0.3 times it for a window of 5 but whose errors are correlated.)
- ``imu`` (a1, a2) and the process noise: the autocovariance least-squares method
  (:func:`~rotorlab.ident.autocovariance_least_squares`, full covariances) on the
  acceleration part of the model, ``a+ = a + w_a`` observed by ``a1 = a + v1`` and ``a2 =
  a + v2`` (the biases removed with the channel means). It gives the 6 x 6 ``R_imu`` with
  the cross-covariance of ``a1`` and ``a2`` (both are rotated by the same attitude
  quaternion: its error moves both alike) and the acceleration's random-walk variance
  ``w_a`` per step: what makes a hovering vehicle's true acceleration differ from white
  noise common to ``a1`` and ``a2``. Its eigenvalues are floored at
  :data:`IMU_EIGENVALUE_FLOOR` times the largest (ALS's semidefinite projection can leave
  a zero one; the filter needs ``Rv`` definite). A hover log excites little motion, so ``w_a`` is
  small; fly a livelier log for a livelier filter.

Units: m² (camera, sonar), (m/s²)² (imu, and ``w_a`` per step of ``dt``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.design import kalman
from rotorlab.errors import DimensionError, ParameterError
from rotorlab.ident.logs import ExperimentLog
from rotorlab.ident.noise import (
    NoiseCovariances,
    autocovariance_least_squares,
    measurement_covariance,
)
from rotorlab.laws.navigation import GROUPS, NAV_OUTPUTS
from rotorlab.linear import StateSpace

__all__ = ["NavigationNoise", "navigation_noise"]

#: Smallest acceleration random-walk variance returned [(m/s²)² per step]: the filter
#: needs a positive one (a zero would freeze the acceleration estimate).
ACCEL_VARIANCE_FLOOR = 1e-9


@dataclasses.dataclass(frozen=True, eq=False)
class NavigationNoise:
    """Covariances for :class:`rotorlab.laws.NavigationFilter` estimated from a log.

    Attributes
    ----------
    Rv : (9, 9) ndarray
        Measurement covariance of ``y_nav``, block diagonal across the groups.
    accel_variance : (3,) ndarray
        Random-walk variance of the acceleration per step [(m/s²)²], floored at
        :data:`ACCEL_VARIANCE_FLOOR`.
    imu_rest : (6, 6) ndarray
        The imu block by the rest-log difference method, a cross-check on ALS's.
    als : NoiseCovariances
        The ALS fit of the acceleration part.
    samples : dict
        Samples used per group.
    """

    Rv: np.ndarray
    accel_variance: np.ndarray
    imu_rest: np.ndarray
    als: NoiseCovariances
    samples: dict[str, int]


#: Relative eigenvalue floor of the imu block (ALS projects its estimate onto the
#: semidefinite cone, which can leave an eigenvalue at 0; the filter needs a definite Rv).
IMU_EIGENVALUE_FLOOR = 1e-6


def _definite(R: np.ndarray) -> np.ndarray:
    """``R`` with its eigenvalues floored at :data:`IMU_EIGENVALUE_FLOOR` times the largest."""
    w, V = np.linalg.eigh(R)
    w = np.maximum(w, IMU_EIGENVALUE_FLOOR * max(float(w[-1]), 0.0))
    out = (V * w) @ V.T
    return 0.5 * (out + out.T)  # type: ignore[no-any-return]


def _group_log(t: np.ndarray, y: np.ndarray, idx: tuple[int, ...], name: str) -> ExperimentLog:
    ok = np.all(np.isfinite(y[:, list(idx)]), axis=1)
    return ExperimentLog(
        t[ok],
        np.zeros((int(ok.sum()), 0)),
        y[ok][:, list(idx)],
        (),
        tuple(NAV_OUTPUTS[i] for i in idx),
        name=name,
    )


def navigation_noise(t: ArrayLike, y_nav: ArrayLike, *, lags: int = 15) -> NavigationNoise:
    """Estimate ``Rv`` and the acceleration process noise from a hover log (module doc).

    Parameters
    ----------
    t : (K,) array_like
        Sample times [s], uniform at the IMU rate (the filter's step).
    y_nav : (K, 9) array_like
        The log (NaN where a camera frame or sonar echo did not arrive); its sonar
        column the raw tilt-corrected readings (not median-filtered).
    lags : int
        Autocovariance lags of the ALS fit.
    """
    ta = np.asarray(t, dtype=float).reshape(-1)
    ya = np.asarray(y_nav, dtype=float)
    if ya.shape != (ta.size, 9):
        raise DimensionError(f"y_nav must be ({ta.size}, 9) {NAV_OUTPUTS}, got {ya.shape}.")
    dt = float((ta[-1] - ta[0]) / (ta.size - 1))
    if not np.allclose(np.diff(ta), dt, rtol=1e-6, atol=0.0):
        raise ParameterError("t must be uniform (the IMU rate); resample the log first.")
    imu = GROUPS["imu"]
    if not np.all(np.isfinite(ya[:, list(imu)])):
        raise ParameterError("the imu channels (a1, a2) must be finite in every sample.")
    cam_log = _group_log(ta, ya, GROUPS["camera"], "camera")
    son_log = _group_log(ta, ya, GROUPS["sonar"], "sonar")
    R_cam = measurement_covariance(cam_log, method="difference")
    R_son = measurement_covariance(son_log, method="robust")
    R_rest = measurement_covariance(_group_log(ta, ya, imu, "imu"), method="difference")
    # acceleration part: a+ = a + w, (a1, a2) = (a, a) + v; constant biases removed
    sub = StateSpace(
        np.eye(3),
        np.zeros((3, 0)),
        np.vstack([np.eye(3), np.eye(3)]),
        np.zeros((6, 0)),
        dt,
        outputs=[NAV_OUTPUTS[i] for i in imu],
    )
    yi = ya[:, list(imu)] - ya[:, list(imu)].mean(axis=0)
    # a stable start gain from the rest-log R and a guessed walk (ALS needs A - L C stable)
    L0 = kalman(sub, 1e-4 * np.eye(3), R_rest + 1e-12 * np.eye(6)).L
    als = autocovariance_least_squares(sub, L0, yi, None, diagonal=False, lags=lags)
    Rv = np.zeros((9, 9))
    Rv[np.ix_(GROUPS["camera"], GROUPS["camera"])] = R_cam
    Rv[np.ix_(GROUPS["sonar"], GROUPS["sonar"])] = R_son
    Rv[np.ix_(imu, imu)] = _definite(0.5 * (als.Rv + als.Rv.T))
    return NavigationNoise(
        Rv=Rv,
        accel_variance=np.maximum(np.diag(als.Qw), ACCEL_VARIANCE_FLOOR),
        imu_rest=R_rest,
        als=als,
        samples={
            "camera": int(cam_log.t.size),
            "sonar": int(son_log.t.size),
            "imu": int(ta.size),
        },
    )
