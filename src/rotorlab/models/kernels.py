"""Compiled right-hand sides of the rigs, for the compiled loop (:mod:`rotorlab.sim.compiled`).

Each rig writes its dynamics once, as a function of scalars or arrays element by element
(``quadrotor_derivatives`` in :mod:`rotorlab.models.quadrotor`,
``helicopter_derivatives`` in :mod:`rotorlab.models.helicopter`,
``wheel_pendulum_derivatives`` in :mod:`rotorlab.models.pendulum` and
``eagle_derivatives`` in :mod:`rotorlab.models.eagle`); its NumPy ``f``
calls that function with the columns of its arrays and this module compiles the same
function for one state, so the two evaluate the same expressions in the same order.
The kernels follow the model role of :mod:`rotorlab.sim.kernels`: ``rhs(p, x, u, d,
out)`` and ``h(p, x, u, out)`` with ``p = (parameters, output state indices)``.
A new rig adds its derivative function next to its ``f``, one ``rhs`` here, and a
``compiled_kernel`` method (:func:`rotorlab.models.base.rig_kernel`). A rig that also
exports ``<rig>_derivatives`` (its derivative function compiled, taking and returning
tuples) lets the integrators keep the state in registers (``derivatives`` in the kernel).
"""

from __future__ import annotations

from numba import njit

from rotorlab.models import eagle, helicopter, pendulum, quadrotor
from rotorlab.sim.compiled import NUMBA_CACHE

__all__ = [
    "eagle_derivatives",
    "eagle_rhs",
    "full_state",
    "helicopter_derivatives",
    "helicopter_rhs",
    "quadrotor_derivatives",
    "quadrotor_rhs",
    "select_outputs",
    "wheel_pendulum_derivatives",
    "wheel_pendulum_rhs",
]

_jit = njit(cache=NUMBA_CACHE, error_model="numpy")

#: ``Quadrotor6DOF``'s derivatives compiled for tuples of floats (the integrators keep the
#: state in registers with it, see :mod:`rotorlab.sim.integrators`).
quadrotor_derivatives = _jit(quadrotor.quadrotor_derivatives)
#: ``Helicopter3DOF``'s derivatives (``d`` unused: the rig has no disturbance inputs).
helicopter_derivatives = _jit(helicopter.helicopter_derivatives)
#: ``WheelPendulum``'s derivatives (``d`` the 2 generalized torques).
wheel_pendulum_derivatives = _jit(pendulum.wheel_pendulum_derivatives)
#: ``EagleQuadcopter``'s derivatives (``d`` the 6 channels).
eagle_derivatives = _jit(eagle.eagle_derivatives)


@_jit
def select_outputs(p, x, u, out):  # type: ignore[no-untyped-def]
    """``out = x[p[1]]``: outputs that are states."""
    idx = p[1]
    for i in range(idx.shape[0]):
        out[i] = x[idx[i]]


@_jit
def full_state(p, x, u, out):  # type: ignore[no-untyped-def]
    """``out = x``: a model wrapped in :class:`~rotorlab.sim.FullStateOutput`."""
    for i in range(x.shape[0]):
        out[i] = x[i]


@_jit
def quadrotor_rhs(p, x, u, d, out):  # type: ignore[no-untyped-def]
    """``out = Quadrotor6DOF.f(x, u, d)`` for one state (``d`` the 7 channels)."""
    r = quadrotor_derivatives(x, u, d, p[0])
    for i in range(12):
        out[i] = r[i]


@_jit
def helicopter_rhs(p, x, u, d, out):  # type: ignore[no-untyped-def]
    """``out = Helicopter3DOF.f(x, u)`` for one state (``d`` empty: no disturbance inputs)."""
    r = helicopter_derivatives(x, u, d, p[0])
    for i in range(6):
        out[i] = r[i]


@_jit
def wheel_pendulum_rhs(p, x, u, d, out):  # type: ignore[no-untyped-def]
    """``out = WheelPendulum.f(x, u, d)`` for one state (``d`` the 2 channels)."""
    r = wheel_pendulum_derivatives(x, u, d, p[0])
    for i in range(4):
        out[i] = r[i]


@_jit
def eagle_rhs(p, x, u, d, out):  # type: ignore[no-untyped-def]
    """``out = EagleQuadcopter.f(x, u, d)`` for one state (``d`` the 6 channels)."""
    r = eagle_derivatives(x, u, d, p[0])
    for i in range(17):
        out[i] = r[i]
