"""Run distributions for campaigns: what one run draws (``sample(rng, k) -> RunSpec``).

:class:`ParameterSpread` is the distribution every scenario's ``montecarlo`` uses: each
named (sourced) model parameter is drawn uniformly within ``± spread_pct`` percent of
its nominal value, constant disturbance channels within their ranges, and the noise of
the sensors comes from the run's own generator (:func:`rotorlab.campaign.run_generator`),
so every run is reproducible alone from the root seed and its index.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rotorlab.campaign.batch import RunSpec
from rotorlab.errors import InvalidNamesError, ParameterError

__all__ = ["ParameterSpread"]


@dataclasses.dataclass(frozen=True, eq=False)
class ParameterSpread:
    """Uniform parameter spread in percent of the nominal values (a campaign distribution).

    Parameters
    ----------
    nominal : Mapping[str, float]
        The nominal values of the parameters that vary (the model's ``params``, SI units).
    spread_pct : float
        Each parameter is drawn from ``nominal (1 + U(-spread_pct, spread_pct) / 100)``
        (0 <= spread_pct < 100; 0 gives the nominal plant with a new noise seed per run).
    x0, u0 : sequence of float
        Initial state and applied input of every run.
    d_const_range : Mapping[str, (float, float)]
        Constant disturbance channels drawn uniformly in ``[low, high]`` (e.g. a payload
        in kg), in the model's units.
    disturbances : tuple
        Disturbance objects of every run (e.g. 002's pushes).
    info : Mapping[str, float]
        Constant extras recorded with every run.
    """

    nominal: Mapping[str, float]
    spread_pct: float
    x0: Sequence[float]
    u0: Sequence[float] | None = None
    d_const_range: Mapping[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    disturbances: tuple[Any, ...] = ()
    info: Mapping[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        p = self.spread_pct
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not (0.0 <= p < 100.0):
            raise ParameterError(f"spread_pct must be a percentage in [0, 100), got {p!r}.")
        for name, v in self.nominal.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ParameterError(f"nominal {name!r} must be a finite number, got {v!r}.")
        for name, rng in self.d_const_range.items():
            lo, hi = (float(v) for v in rng)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ParameterError(f"d_const_range {name!r} must be (low <= high), got {rng}.")

    @classmethod
    def of_model(
        cls, model: Any, names: Sequence[str], spread_pct: float, **kwargs: Any
    ) -> ParameterSpread:
        """The spread of the named parameters of ``model`` (their values as nominal)."""
        values = model.params.to_dict()
        unknown = [n for n in names if n not in values]
        if unknown:
            raise InvalidNamesError(
                f"{type(model).__name__} has no parameter(s) {unknown}; its parameters are "
                f"{sorted(values)}."
            )
        return cls({n: float(values[n]) for n in names}, float(spread_pct), **kwargs)

    def __call__(self, rng: np.random.Generator, k: int) -> RunSpec:
        """Run ``k``: the drawn parameters and disturbances (recorded in ``info``)."""
        s = self.spread_pct / 100.0
        params = {n: v * (1.0 + s * float(rng.uniform(-1.0, 1.0))) for n, v in self.nominal.items()}
        d = {n: float(rng.uniform(lo, hi)) for n, (lo, hi) in self.d_const_range.items()}
        info: dict[str, float] = {**self.info, **{f"d_{n}": v for n, v in d.items()}}
        info.update({f"param_{n}": v for n, v in params.items()})
        return RunSpec(
            x0=np.asarray(self.x0, dtype=float),
            params=params,
            d_const=d,
            disturbances=tuple(self.disturbances),
            u0=None if self.u0 is None else np.asarray(self.u0, dtype=float),
            info=info,
        )
