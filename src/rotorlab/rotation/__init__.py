"""Rotations: scalar-first Hamilton quaternions, Euler ZYX angles, DCMs, tilt correction.

Conventions (docs/conventions.md, reference 000): ``q = (q0, q1, q2, q3)`` scalar first, Hamilton
product, unit norm, active rotation body -> world ``[0, v_W] = q ⊗ [0, v_B] ⊗ q*``;
Euler angles ``(φ, θ, ψ)`` = roll, pitch, yaw applied yaw, pitch, roll (ZYX), so
``to_dcm(from_euler(φ, θ, ψ)) = Rz(ψ) Ry(θ) Rx(φ)``. Every function is vectorized over
leading dimensions (``(..., 4)`` quaternions, ``(..., 3)`` vectors).

Complex-step differentiation: the analytic functions (qmul, qconj, qnorm, qnormalize,
qinv, qdiff, qcanonical, Q, Qbar, qrotate, qexp, qdot, qintegrate, to_dcm, from_euler,
down_vector, tilt_corrected_altitude, tilt_horizontal_error) accept complex arrays and
return complex results, so models built on them can be linearized with
``method="complex-step"``. The others (qlog, slerp, to_euler, from_dcm, axis-angle,
deg2quat) use atan2, asin or branch choices and raise DomainError on complex input.
"""

from rotorlab.rotation.dcm import from_axis_angle, from_dcm, to_axis_angle, to_dcm
from rotorlab.rotation.euler import deg2quat, from_euler, to_euler
from rotorlab.rotation.quaternion import (
    Q,
    Qbar,
    qcanonical,
    qconj,
    qdiff,
    qdot,
    qexp,
    qidentity,
    qintegrate,
    qinv,
    qlog,
    qmul,
    qnorm,
    qnormalize,
    qrotate,
    slerp,
)
from rotorlab.rotation.tilt import down_vector, tilt_corrected_altitude, tilt_horizontal_error

__all__ = [
    "Q",
    "Qbar",
    "deg2quat",
    "down_vector",
    "from_axis_angle",
    "from_dcm",
    "from_euler",
    "qcanonical",
    "qconj",
    "qdiff",
    "qdot",
    "qexp",
    "qidentity",
    "qintegrate",
    "qinv",
    "qlog",
    "qmul",
    "qnorm",
    "qnormalize",
    "qrotate",
    "slerp",
    "tilt_corrected_altitude",
    "tilt_horizontal_error",
    "to_axis_angle",
    "to_dcm",
    "to_euler",
]
