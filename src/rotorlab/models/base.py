"""The model protocol shared by every rig, and parameter sets with units and sources.

A rig is a :class:`Model`: named states, inputs, outputs and disturbances, input
bounds, and the pure functions

    f(x, u, d=None, p=None) -> x_dot      h(x, u, p=None) -> y

vectorized over leading dimensions (``x`` of shape (..., n), ``u`` of shape (..., m)).
``p`` defaults to the model's own parameters; ``d`` to zeros.

Parameters are frozen dataclasses deriving from :class:`Params`; every field is made
with :func:`param`, which records its unit and its source (a document and table, or
``"assumed: <why>"``). They load from and save to TOML; unknown keys are rejected.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from abc import ABC, abstractmethod
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from rotorlab.errors import DimensionError, ParameterError

__all__ = ["Model", "ParamInfo", "Params", "batch_array", "param"]


@dataclasses.dataclass(frozen=True)
class ParamInfo:
    """What a parameter means: its unit, where its value comes from, its valid range."""

    unit: str
    source: str
    description: str = ""
    minimum: float | None = None
    maximum: float | None = None
    strict: bool = False  # True: value must be > minimum (not >=)


def param(
    default: float,
    *,
    unit: str,
    source: str,
    description: str = "",
    minimum: float | None = None,
    maximum: float | None = None,
    positive: bool = False,
) -> Any:
    """A parameter field with metadata; ``positive=True`` means strictly > 0."""
    info = ParamInfo(
        unit=unit,
        source=source,
        description=description,
        minimum=0.0 if positive else minimum,
        maximum=maximum,
        strict=positive,
    )
    return dataclasses.field(default=default, metadata={"param": info})


@dataclasses.dataclass(frozen=True)
class Params:
    """Base of every parameter set: validated floats with units and sources."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            info: ParamInfo | None = f.metadata.get("param")
            if info is None:
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ParameterError(
                    f"{type(self).__name__}.{f.name} must be a number in {info.unit}, "
                    f"got {type(v).__name__} {v!r}."
                )
            v = float(v)
            if not math.isfinite(v):
                raise ParameterError(f"{type(self).__name__}.{f.name} must be finite, got {v}.")
            lo, hi = info.minimum, info.maximum
            if lo is not None and (v <= lo if info.strict else v < lo):
                rel = ">" if info.strict else ">="
                raise ParameterError(
                    f"{type(self).__name__}.{f.name} = {v} {info.unit} is out of range: it must "
                    f"be {rel} {lo} {info.unit}."
                )
            if hi is not None and v > hi:
                raise ParameterError(
                    f"{type(self).__name__}.{f.name} = {v} {info.unit} is out of range: it must "
                    f"be <= {hi} {info.unit}."
                )
            object.__setattr__(self, f.name, v)
        self.check()

    def check(self) -> None:
        """Cross-field checks; subclasses override (raise ParameterError)."""

    # ------------------------------------------------------------ introspection
    @classmethod
    def info(cls, name: str) -> ParamInfo:
        """Unit, source and range of one field."""
        for f in dataclasses.fields(cls):
            if f.name == name and "param" in f.metadata:
                return f.metadata["param"]
        raise ParameterError(f"{cls.__name__} has no parameter {name!r}.")

    def table(self) -> list[tuple[str, float, str, str]]:
        """Rows (name, value, unit, source) for reports."""
        rows = []
        for f in dataclasses.fields(self):
            info = f.metadata.get("param")
            if info is not None:
                rows.append((f.name, getattr(self, f.name), info.unit, info.source))
        return rows

    def replace(self, **changes: float) -> Self:
        """A copy with some values changed (validated again)."""
        return self.from_dict({**self.to_dict(), **changes})

    # ------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(
                f"unknown {cls.__name__} parameter(s) {unknown}; the known ones are "
                f"{sorted(known)}."
            )
        return cls(**dict(data))

    def to_toml(self) -> str:
        """TOML text with one ``name = value  # unit; source`` line per parameter."""
        lines = [f"# {type(self).__name__}"]
        for name, value, unit, source in self.table():
            lines.append(f"{name} = {value!r}  # [{unit}] {source}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, source: str | Path) -> Self:
        """Load from a TOML file path or TOML text; unknown keys raise ParameterError."""
        if isinstance(source, Path) or (isinstance(source, str) and "=" not in source):
            text = Path(source).read_text()
        else:
            text = source
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"invalid TOML for {cls.__name__}: {exc}") from exc
        return cls.from_dict(data)


def batch_array(name: str, a: ArrayLike, size: int) -> np.ndarray:
    """``a`` as a float array of shape (..., size); complex arrays pass through unchanged.

    Complex inputs are kept so that complex-step linearization
    (:func:`rotorlab.modeling.linearize`) gets exact derivatives from the same ``f``.
    """
    arr = np.asarray(a)
    if not np.iscomplexobj(arr):
        arr = arr.astype(float, copy=False)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise DimensionError(
            f"{name} must have shape (..., {size}) (last axis = the {size} entries, one row "
            f"per batch element), got shape {arr.shape}."
        )
    return arr


class Model(ABC):
    """A nonlinear rig: x_dot = f(x, u, d; p), y = h(x, u; p).

    Subclasses set the class attributes below and implement :meth:`f` and :meth:`h`.
    """

    states: ClassVar[tuple[str, ...]]
    inputs: ClassVar[tuple[str, ...]]
    outputs: ClassVar[tuple[str, ...]]
    disturbances: ClassVar[tuple[str, ...]] = ()
    params_type: ClassVar[type[Params]]
    #: Unit of every state, input, output and disturbance by name (SI; "1" dimensionless),
    #: carried into results (:meth:`rotorlab.sim.SimResult.column_units`) and reports.
    units: ClassVar[dict[str, str]] = {}
    #: Names of the four unit-quaternion states (q0, q1, q2, q3), scalar first, for
    #: models whose attitude is a quaternion; None otherwise. ``linearize`` uses it to
    #: give the reduced linearization in (q1, q2, q3) of reference 000.
    quaternion: ClassVar[tuple[str, str, str, str] | None] = None

    def __init__(self, params: Params | None = None) -> None:
        if params is None:
            params = self.params_type()
        if not isinstance(params, self.params_type):
            raise ParameterError(
                f"{type(self).__name__} needs {self.params_type.__name__} parameters, got "
                f"{type(params).__name__}."
            )
        self.params = params

    def resolve_params(self, p: Params | None) -> Any:
        """``p`` checked to be of this model's parameter type; the model's own when None."""
        if p is None:
            return self.params
        if not isinstance(p, self.params_type):
            raise ParameterError(
                f"{type(self).__name__} needs {self.params_type.__name__} parameters (e.g. "
                f"model.params.replace(...)), got {type(p).__name__}."
            )
        return p

    def check_no_disturbance(self, d: ArrayLike | None) -> None:
        """For models without disturbance channels: refuse a non-empty ``d``."""
        if d is not None and np.size(d) != 0:
            raise DimensionError(
                f"{type(self).__name__} has no disturbance inputs; pass d=None (or an empty "
                f"array), got an array of shape {np.shape(d)}."
            )

    @property
    def nstates(self) -> int:
        return len(self.states)

    @property
    def ninputs(self) -> int:
        return len(self.inputs)

    @property
    def noutputs(self) -> int:
        return len(self.outputs)

    @property
    def ndisturbances(self) -> int:
        return len(self.disturbances)

    @property
    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) bounds of each input; +-inf where unbounded."""
        m = self.ninputs
        return np.full(m, -np.inf), np.full(m, np.inf)

    @abstractmethod
    def f(
        self, x: ArrayLike, u: ArrayLike, d: ArrayLike | None = None, p: Params | None = None
    ) -> np.ndarray:
        """State derivative, shape (..., n)."""

    @abstractmethod
    def h(self, x: ArrayLike, u: ArrayLike, p: Params | None = None) -> np.ndarray:
        """Outputs, shape (..., p)."""

    def output_index(self) -> tuple[int, ...] | None:
        """The state index of each output when ``h`` selects states (None otherwise)."""
        try:
            return tuple(self.states.index(o) for o in self.outputs)
        except ValueError:
            return None

    def __repr__(self) -> str:
        return f"{type(self).__name__}(states={list(self.states)}, inputs={list(self.inputs)})"


def rig_kernel(model: Model, rhs: str, params: tuple[float, ...]) -> Any:
    """The compiled kernel of a rig whose ``h`` selects states (:mod:`rotorlab.models.kernels`).

    ``rhs`` names the function of :mod:`rotorlab.models.kernels`; ``params`` the floats
    it reads (``p[0]``); the outputs' state indices are ``p[1]``.
    """
    from rotorlab.models import kernels
    from rotorlab.sim.kernels import Kernel, readonly

    idx = model.output_index()
    if idx is None:
        return f"{type(model).__name__}'s outputs are not states; it needs its own h kernel"
    functions = {
        "rhs": f"rotorlab.models.kernels:{rhs}",
        "h": "rotorlab.models.kernels:select_outputs",
    }
    tuple_form = rhs.removesuffix("_rhs") + "_derivatives"
    if hasattr(kernels, tuple_form):
        functions["derivatives"] = f"rotorlab.models.kernels:{tuple_form}"
    return Kernel(
        functions=functions,
        data=(tuple(float(v) for v in params), readonly(idx, np.int64)),
        state=np.zeros((1, 0)),
        label=type(model).__name__,
    )
