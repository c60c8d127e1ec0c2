"""Test inputs for the generated laws' reference vectors (used by the emitters' excitation).

Randomness only through the ``rng`` argument; the draws of each function are in a fixed
order, so a seed gives the same recording every time.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["closed_loop_state_feedback", "levels"]


def levels(rng: np.random.Generator, T: int, width: int, amp: float, hold: int) -> np.ndarray:
    """Piecewise-constant levels in ``[-amp, amp]`` (new level every ``hold`` steps) plus
    noise of 5 % of ``amp``, shape (T, width)."""
    if width == 0:
        return np.zeros((T, 0))
    lv = rng.uniform(-amp, amp, size=(T // hold + 1, width))
    return np.repeat(lv, hold, axis=0)[:T] + 0.05 * amp * rng.standard_normal((T, width))


def closed_loop_state_feedback(
    law: Any, plant: Any, T: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(Y, R) of ``law`` fed the state ``y = x`` of the discrete ``plant`` (plus process
    noise 1e-3), with reference levels of amplitude 0.25."""
    R = levels(rng, T, law.nref, 0.25, 200)
    x = 0.1 * rng.standard_normal(plant.nstates)
    s = law.init()
    Y = np.zeros((T, law.nin))
    for k in range(T):
        Y[k] = x
        u, s = law.step(s, x, R[k])
        x = plant.A @ x + plant.B @ u + 1e-3 * rng.standard_normal(plant.nstates)
    return Y, R
