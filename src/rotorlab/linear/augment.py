"""Augmentations of a StateSpace with integrator or disturbance states.

Each function returns a new, fully named StateSpace of the same time domain.

Integral action (``with_integral_action``), for the tracked outputs y_s = C_s x + D_s u:

- discrete (reference 000): ``z[k+1] = z[k] + r[k] - y_s[k]`` (the error r - y summed);
- continuous (reference 001 eq. 48): ``z' = y_s - r`` (the error y - r integrated).

The signs differ because those are the documents' conventions; both give a stable
closed loop with u = -Kx x - Kz z for the gains that :func:`rotorlab.design.lqi`
returns for the same augmented system, since lqi designs on exactly this matrix.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rotorlab.errors import DomainError, InvalidNamesError, ParameterError
from rotorlab.linear.statespace import StateSpace

__all__ = [
    "with_input_delay",
    "with_input_disturbance",
    "with_integral_action",
    "with_output_disturbance",
]


def with_integral_action(sys: StateSpace, outputs: Sequence[str] | None = None) -> StateSpace:
    """Append one integrator state per tracked output.

    Parameters
    ----------
    sys : StateSpace
        The plant, continuous or discrete.
    outputs : sequence of str, optional
        The outputs to integrate (default: all).

    Returns
    -------
    StateSpace
        States ``[x, z]`` (integrators named ``z_<output>``), inputs ``[u, r]``
        (references named ``<output>_ref``), outputs ``[y, z]``.
        Discrete: ``z+ = z + r - y_s``; continuous: ``z' = y_s - r``.
    """
    names = list(sys.outputs) if outputs is None else _names(outputs, sys)
    idx = sys.output_index(names)
    n, m, p, q = sys.nstates, sys.ninputs, sys.noutputs, len(idx)
    Cs, Ds = sys.C[idx, :], sys.D[idx, :]
    A = np.zeros((n + q, n + q))
    B = np.zeros((n + q, m + q))
    A[:n, :n] = sys.A
    B[:n, :m] = sys.B
    if sys.dt is None:  # z' = y_s - r
        A[n:, :n] = Cs
        B[n:, :m] = Ds
        B[n:, m:] = -np.eye(q)
    else:  # z+ = z + r - y_s
        A[n:, :n] = -Cs
        A[n:, n:] = np.eye(q)
        B[n:, :m] = -Ds
        B[n:, m:] = np.eye(q)
    C = np.zeros((p + q, n + q))
    D = np.zeros((p + q, m + q))
    C[:p, :n] = sys.C
    C[p:, n:] = np.eye(q)
    D[:p, :m] = sys.D
    z_names = [f"z_{y}" for y in names]
    return StateSpace(
        A,
        B,
        C,
        D,
        sys.dt,
        states=[*sys.states, *z_names],
        inputs=[*sys.inputs, *(f"{y}_ref" for y in names)],
        outputs=[*sys.outputs, *z_names],
    )


def with_output_disturbance(sys: StateSpace, outputs: Sequence[str] | None = None) -> StateSpace:
    """Append a constant bias state per named output (reference 000, measurement bias).

    Discrete ``d+ = d``, continuous ``d' = 0``; the biased outputs become ``y = C x + D u + d``.
    Bias states are named ``d_<output>``. Inputs are unchanged.
    """
    names = list(sys.outputs) if outputs is None else _names(outputs, sys)
    idx = sys.output_index(names)
    n, p, q = sys.nstates, sys.noutputs, len(idx)
    A = np.zeros((n + q, n + q))
    A[:n, :n] = sys.A
    if sys.dt is not None:
        A[n:, n:] = np.eye(q)
    B = np.vstack([sys.B, np.zeros((q, sys.ninputs))])
    C = np.zeros((p, n + q))
    C[:, :n] = sys.C
    C[idx, n + np.arange(q)] = 1.0
    return StateSpace(
        A,
        B,
        C,
        sys.D,
        sys.dt,
        states=[*sys.states, *(f"d_{y}" for y in names)],
        inputs=sys.inputs,
        outputs=sys.outputs,
    )


def with_input_disturbance(sys: StateSpace, inputs: Sequence[str] | None = None) -> StateSpace:
    """Append a constant disturbance state per named input, entering like that input.

    ``x+ = A x + B u + B_i d`` and ``d+ = d`` (discrete; ``d' = 0`` continuous), with
    ``y = C x + D u + D_i d``. Disturbance states are named ``d_<input>``.
    """
    names = list(sys.inputs) if inputs is None else list(inputs)
    idx = sys.input_index(names)
    n, q = sys.nstates, len(idx)
    A = np.zeros((n + q, n + q))
    A[:n, :n] = sys.A
    A[:n, n:] = sys.B[:, idx]
    if sys.dt is not None:
        A[n:, n:] = np.eye(q)
    B = np.vstack([sys.B, np.zeros((q, sys.ninputs))])
    C = np.hstack([sys.C, sys.D[:, idx]])
    return StateSpace(
        A,
        B,
        C,
        sys.D,
        sys.dt,
        states=[*sys.states, *(f"d_{u}" for u in names)],
        inputs=sys.inputs,
        outputs=sys.outputs,
    )


def with_input_delay(sys: StateSpace, samples: int) -> StateSpace:
    """Delay every input of a discrete system by ``samples`` periods (a computation delay).

    The plant receives ``u[k - d]``: ``d`` states per input hold the pending commands,
    oldest first, ``z_1 = u[k-d], ..., z_d = u[k-1]``::

        x+ = A x + B z_1,   z_i+ = z_{i+1},   z_d+ = u,   y = C x + D z_1

    (``d = 0`` returns ``sys``). The states are named ``<input>_delay<j>`` with ``j`` the
    samples the command still waits, the last one ``1`` (``rotorlab.sim.Delay`` is the
    same line in the simulator).

    Raises
    ------
    DomainError
        For a continuous system (a delay of whole periods needs ``dt``).
    ParameterError
        For a ``samples`` that is not a whole number >= 0.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 0:
        raise ParameterError(f"samples must be a whole number of periods >= 0, got {samples!r}.")
    if sys.dt is None:
        raise DomainError(
            "with_input_delay needs a discrete system (a delay of whole periods); "
            "discretize it first (rotorlab.linear.discretize)."
        )
    d = int(samples)
    if d == 0:
        return sys
    n, m = sys.nstates, sys.ninputs
    nz = d * m
    A = np.zeros((n + nz, n + nz))
    A[:n, :n] = sys.A
    A[:n, n : n + m] = sys.B
    A[n : n + nz - m, n + m :] = np.eye(nz - m)
    B = np.zeros((n + nz, m))
    B[n + nz - m :, :] = np.eye(m)
    C = np.hstack([sys.C, sys.D, np.zeros((sys.noutputs, nz - m))])
    D = np.zeros((sys.noutputs, m))
    delayed = [f"{u}_delay{d - i}" for i in range(d) for u in sys.inputs]
    return StateSpace(
        A,
        B,
        C,
        D,
        sys.dt,
        states=[*sys.states, *delayed],
        inputs=sys.inputs,
        outputs=sys.outputs,
    )


def _names(outputs: object, sys: StateSpace) -> list[str]:
    """``outputs`` as a list of names (InvalidNamesError for a string or a non-sequence)."""
    if isinstance(outputs, str):
        raise InvalidNamesError(
            f"outputs must be a sequence of names, got the string {outputs!r}; write [{outputs!r}]."
        )
    try:
        return list(outputs)  # type: ignore[call-overload]
    except TypeError:
        raise InvalidNamesError(
            f"outputs must be a sequence of output names, got {type(outputs).__name__}; the "
            f"outputs are {list(sys.outputs)}."
        ) from None
