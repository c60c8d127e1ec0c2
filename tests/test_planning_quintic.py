"""rotorlab.planning.QuinticTransfer: the rest-to-rest minimum-jerk move.

Checked against an independent construction: the quintic whose six coefficients solve
the boundary conditions p, p', p'' at both ends (a 6x6 linear system, numpy.polynomial
for the derivatives), and against finite differences of its own position.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorlab.errors import DimensionError, ParameterError
from rotorlab.planning import QuinticTransfer


def _boundary_quintic(p0: float, p1: float, T: float) -> np.polynomial.Polynomial:
    """The quintic with p(0) = p0, p(T) = p1 and zero velocity and acceleration at both."""
    rows = []
    for t in (0.0, T):
        rows.append([t**k for k in range(6)])
        rows.append([k * t ** (k - 1) if k >= 1 else 0.0 for k in range(6)])
        rows.append([k * (k - 1) * t ** (k - 2) if k >= 2 else 0.0 for k in range(6)])
    rhs = [p0, 0.0, 0.0, p1, 0.0, 0.0]
    return np.polynomial.Polynomial(np.linalg.solve(np.array(rows), rhs))


@settings(derandomize=True, max_examples=30, deadline=None)
@given(
    st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    st.floats(0.2, 10.0),
    st.floats(-3.0, 3.0),
)
def test_matches_the_boundary_value_quintic(p0, p1, T, t0):
    q = QuinticTransfer(p0, p1, T, t0=t0)
    t = t0 + np.linspace(0.0, T, 41)
    p, v, a = q.derivatives(t)
    for i in range(3):
        poly = _boundary_quintic(p0[i], p1[i], T)
        scale = 1.0 + abs(p1[i] - p0[i])
        # a 6x6 solve with entries up to T^5 = 1e5: 1e-9 relative covers its rounding
        assert p[:, i] == pytest.approx(poly(t - t0), abs=1e-9 * scale)
        assert v[:, i] == pytest.approx(poly.deriv(1)(t - t0), abs=1e-9 * scale / T)
        assert a[:, i] == pytest.approx(poly.deriv(2)(t - t0), abs=1e-9 * scale / T**2)


def test_holds_the_ends_and_its_derivatives_are_consistent():
    q = QuinticTransfer([0.3, 0.2, 0.0], [0.5, 0.5, 0.2], 2.0, t0=0.5)
    p, v, a = q.derivatives(np.array([-1.0, 0.0, 0.5, 2.5, 3.0, 10.0]))
    assert np.allclose(p[:3], [0.3, 0.2, 0.0]) and np.allclose(p[3:], [0.5, 0.5, 0.2])
    assert np.all(v == 0.0) and np.all(a == 0.0)
    # central differences of the position (h = 1e-4 s: truncation ~ h^2 p''' ~ 1e-8)
    t = np.linspace(0.6, 2.4, 19)
    h = 1e-4
    _, vv, aa = q.derivatives(t)
    fd_v = (q.derivatives(t + h)[0] - q.derivatives(t - h)[0]) / (2 * h)
    fd_a = (q.derivatives(t + h)[1] - q.derivatives(t - h)[1]) / (2 * h)
    assert np.allclose(vv, fd_v, atol=1e-7) and np.allclose(aa, fd_a, atol=1e-6)
    # closed-form peaks: 15/8 |dp| / T and 10/sqrt(3) |dp| / T^2, against a dense sampling
    dense = np.linspace(0.5, 2.5, 20001)
    _, vd, ad = q.derivatives(dense)
    assert q.peak_speed == pytest.approx(np.max(np.linalg.norm(vd, axis=1)), rel=1e-6)
    assert q.peak_acceleration == pytest.approx(np.max(np.linalg.norm(ad, axis=1)), rel=1e-6)
    assert q.stacked(1.5).shape == (9,) and q.size == 3
    assert np.allclose(q.stacked(1.5), np.concatenate(q.derivatives(1.5)))


def test_refuses_bad_input():
    with pytest.raises(DimensionError, match="one size"):
        QuinticTransfer([0.0, 0.0], [1.0, 1.0, 1.0], 1.0)
    with pytest.raises(ParameterError, match="duration must be a positive time"):
        QuinticTransfer([0.0], [1.0], 0.0)
    with pytest.raises(ParameterError, match="finite"):
        QuinticTransfer([np.nan], [1.0], 1.0)
    with pytest.raises(ParameterError, match="t0 must be a finite time"):
        QuinticTransfer([0.0], [1.0], 1.0, t0=np.inf)
