"""Run distributions for campaigns: what one run draws (``sample(rng, k) -> RunSpec``).

:class:`ParameterSpread` is the distribution every scenario's ``montecarlo`` uses: each
named (sourced) model parameter is drawn uniformly within ``± spread_pct`` percent of
its nominal value, constant disturbance channels within their ranges, and the noise of
the sensors comes from the run's own generator (:func:`rotorlab.campaign.run_generator`),
so every run is reproducible alone from the root seed and its index.

:class:`ScenarioSeeds` wraps a distribution so that each run also draws a seed for a
closed loop of its own (a generated course: its own plan, reference and stop
conditions), passed to the campaign's ``scenario_fn`` through ``RunSpec.scenario``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rotorlab.campaign.batch import RunSpec
from rotorlab.errors import InvalidNamesError, ParameterError

__all__ = ["ParameterSpread", "ScenarioSeeds"]

#: Seeds :class:`ScenarioSeeds` draws are below 2**52, so that the float record of the
#: result store keeps them exactly.
SCENARIO_SEED_MAX = 2**52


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


@dataclasses.dataclass(frozen=True, eq=False)
class ScenarioSeeds:
    """A distribution whose runs each fly a scenario of their own, named by a drawn seed.

    Run ``k`` draws ``base(rng, k)`` first (so it draws what the same run of ``base``
    alone would: the same payload, parameters, disturbances), then a seed
    ``s = rng.integers(0, 2**52)`` that goes to the campaign's ``scenario_fn`` as keyword
    ``keyword`` (``RunSpec.scenario``) and to the record (``info[keyword]``, exact as a
    float). A seed names the scenario for good: ``scenario_fn(**{keyword: s})`` rebuilds
    the run's closed loop alone, e.g. to fly a failed run's course again.

    Parameters
    ----------
    base : callable ``(rng, k) -> RunSpec``
        What every run draws besides the seed (e.g. a :class:`ParameterSpread`); picklable.
    keyword : str
        ``scenario_fn``'s keyword that takes the seed (e.g. ``"course_seed"``).
    x0_of : callable ``seed -> (n,) x0``, optional
        The initial state of the scenario a seed names (e.g. hover at a generated course's
        start); None keeps ``base``'s. Picklable.
    """

    base: Any
    keyword: str
    x0_of: Any = None

    def __post_init__(self) -> None:
        if not callable(self.base):
            raise ParameterError(
                f"ScenarioSeeds.base must be a distribution (rng, k) -> RunSpec, got {self.base!r}."
            )
        if not isinstance(self.keyword, str) or not self.keyword.isidentifier():
            raise ParameterError(
                f"ScenarioSeeds.keyword must be a keyword name of scenario_fn, got "
                f"{self.keyword!r}."
            )
        if self.x0_of is not None and not callable(self.x0_of):
            raise ParameterError(
                f"ScenarioSeeds.x0_of must be None or callable, got {self.x0_of!r}."
            )

    def __call__(self, rng: np.random.Generator, k: int) -> RunSpec:
        """Run ``k``: ``base``'s draw, then the scenario seed (class docstring)."""
        spec = self.base(rng, k)
        seed = int(rng.integers(0, SCENARIO_SEED_MAX))
        return dataclasses.replace(
            spec,
            x0=spec.x0 if self.x0_of is None else np.asarray(self.x0_of(seed), dtype=float),
            info={**spec.info, self.keyword: float(seed)},
            scenario={**spec.scenario, self.keyword: seed},
        )
