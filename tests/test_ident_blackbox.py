"""rotorlab.ident.blackbox: ARX least squares and N4SID against known systems."""

from __future__ import annotations

import numpy as np
import pytest

from rotorlab.errors import ParameterError
from rotorlab.ident import ExperimentLog, nrmse_fit
from rotorlab.ident.blackbox import arx, n4sid, simulate_discrete
from rotorlab.linear import StateSpace

A = np.array([[0.9, 0.2, 0.0], [-0.2, 0.9, 0.0], [0.0, 0.0, 0.5]])
B = np.array([[1.0], [0.0], [0.5]])
C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
TRUE = StateSpace(A, B, C, np.zeros((2, 1)), dt=0.01, inputs=("u",), outputs=("a", "b"))


def logs_of(sys, seeds, K=1500, noise=0.0):
    out = []
    for s in seeds:
        rng = np.random.default_rng(s)
        u = rng.normal(size=(K, 1))
        log = ExperimentLog(np.arange(K) * 0.01, u, np.zeros((K, 2)), ("u",), ("a", "b"))
        y = simulate_discrete(sys, log) + noise * rng.normal(size=(K, 2))
        out.append(log.replace(y=y, name=f"prbs{s}"))
    return out


def markov(sys, k=10):
    out, x = [sys.D], sys.B
    for _ in range(k):
        out.append(sys.C @ x)
        x = sys.A @ x
    return np.array(out)


def test_n4sid_recovers_a_known_system_exactly_without_noise() -> None:
    res = n4sid(logs_of(TRUE, (0, 1)), 3, block_rows=6)
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(res.system.A)), np.sort_complex(np.linalg.eigvals(A)),
        atol=1e-9,
    )  # fmt: skip
    # Markov parameters are basis-free: equal to round-off
    np.testing.assert_allclose(markov(res.system), markov(TRUE), atol=1e-9)
    # the order shows in the singular values: three large, then round-off
    assert res.singular_values[2] > 1e6 * res.singular_values[3]


def test_n4sid_with_noise_and_validation_fit() -> None:
    train = logs_of(TRUE, (2, 3, 4), K=3000, noise=0.05)
    val = logs_of(TRUE, (9,), K=2000)[0]
    res = n4sid(train, 3, block_rows=8)
    # 9000 samples with noise 5 % of the output spread: eigenvalues to 1e-2
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(res.system.A)), np.sort_complex(np.linalg.eigvals(A)),
        atol=1e-2,
    )  # fmt: skip
    assert np.all(nrmse_fit(val.y, simulate_discrete(res.system, val)) > 97.0)


def test_arx_is_least_squares_on_an_arx_process() -> None:
    """A true first-order SISO ARX process with white equation error: LS is consistent."""
    rng = np.random.default_rng(5)
    K = 20000
    u = rng.normal(size=K)
    e = 0.1 * rng.normal(size=K)
    y = np.zeros(K)
    for k in range(1, K):
        y[k] = 0.8 * y[k - 1] + 0.5 * u[k - 1] + e[k]
    log = ExperimentLog(np.arange(K) * 0.01, u, y, ("u",), ("y",))
    m = arx([log], 1, 1, 1)
    # standard errors ~ 0.1 / sqrt(K var) ~ 1e-3; 5e-3 is 5 sigma
    assert m.A[0, 0, 0] == pytest.approx(-0.8, abs=5e-3)
    assert m.B[0, 0, 0] == pytest.approx(0.5, abs=5e-3)
    # independent: numpy least squares on the same regression
    Phi = np.column_stack([-y[:-1], u[:-1]])
    ref, *_ = np.linalg.lstsq(Phi, y[1:], rcond=None)
    np.testing.assert_allclose([m.A[0, 0, 0], m.B[0, 0, 0]], ref, rtol=1e-10)


def test_arx_mimo_reproduces_the_state_space_system() -> None:
    train = logs_of(TRUE, (0,))
    m = arx(train, 2, 2, 1)
    val = logs_of(TRUE, (7,))[0]
    np.testing.assert_allclose(m.simulate(val), val.y, atol=1e-8)


def test_blackbox_errors() -> None:
    logs = logs_of(TRUE, (0,), K=100)
    with pytest.raises(ParameterError):
        n4sid(logs, 3, block_rows=1)
    with pytest.raises(ParameterError):
        arx(logs, 0, 1)
    with pytest.raises(ParameterError, match="too short"):
        n4sid(logs, 3, block_rows=20)
