"""recovery_time: the time until an error stays inside an absolute band (issue 16)."""

import numpy as np
import pytest

from rotorlab.errors import InvalidOptionError
from rotorlab.metrics import recovery_time


def test_exponential_decay_has_the_closed_form_time():
    t = np.linspace(0.0, 5.0, 50001)
    e = 0.1 * np.exp(-2.0 * t)
    # |e| = tol at t = ln(0.1 / tol) / 2; 1e-8: linear interpolation on a 1e-4 s grid
    assert recovery_time(t, e, 1e-3) == pytest.approx(np.log(100.0) / 2.0, abs=1e-8)


def test_window_and_edge_cases():
    t = np.linspace(0.0, 10.0, 1001)
    e = np.where(t < 2.0, 0.0, np.exp(-2.0 * (t - 2.0))) + np.where(t >= 6.0, 1.0, 0.0)
    # from the step at 2 s, in the window before the jump at 6 s: ln(100) / 2 s
    assert recovery_time(t, e, 0.01, t_start=2.0, t_end=5.99) == pytest.approx(
        np.log(100.0) / 2.0, abs=1e-3
    )
    assert recovery_time(t, np.zeros_like(t), 0.01) == 0.0
    assert np.isnan(recovery_time(t, np.ones_like(t), 0.01))
    with pytest.raises(InvalidOptionError):
        recovery_time(t, e, 0.0)
