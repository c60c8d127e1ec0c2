"""The rigs ``rotorlab identify`` knows, and identified parameters as TOML.

:func:`rig` maps a command-line name to the rig's model and the parameter ties its
document identifies with (the pendulum: 002's ``J1 = m1 L1^2``). :func:`params_toml`
writes an :class:`~rotorlab.ident.Estimate` of a :class:`~rotorlab.ident.RigGreyBox` as
the rig's parameter TOML (every parameter, the identified ones with their standard
errors) plus an ``[identification]`` table; :func:`load_params` reads such a file (or
a plain parameter TOML) back into the rig's ``Params``, so a scenario can fly it.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rotorlab.errors import InvalidOptionError, ParameterError
from rotorlab.ident.greybox import TIES_002

__all__ = ["RIGS", "RigSpec", "load_params", "params_toml", "rig"]


@dataclasses.dataclass(frozen=True)
class RigSpec:
    """A rig for identification: how to build its model, its ties, its document."""

    name: str
    factory: Callable[[Any], Any]  # params (or None) -> Model
    ties: Mapping[str, Callable[[Mapping[str, float]], float]]
    document: str


def _pendulum(p: Any = None) -> Any:
    from rotorlab.models import WheelPendulum

    return WheelPendulum(p)


def _helicopter(p: Any = None) -> Any:
    from rotorlab.models import Helicopter3DOF

    return Helicopter3DOF(p)


def _eagle(p: Any = None) -> Any:
    from rotorlab.models import EagleQuadcopter

    return EagleQuadcopter(p)


def _quadrotor(p: Any = None) -> Any:
    from rotorlab.models import Quadrotor6DOF

    return Quadrotor6DOF(p)


#: Rig name -> spec (the names ``rotorlab identify`` takes).
RIGS: Mapping[str, RigSpec] = MappingProxyType(
    {
        "pendulum": RigSpec("pendulum", _pendulum, TIES_002, "002 wheel pendulum"),
        "helicopter": RigSpec("helicopter", _helicopter, {}, "001 3-DOF helicopter"),
        "eagle": RigSpec("eagle", _eagle, {}, "000 EAGLE quadcopter"),
        "quadrotor": RigSpec("quadrotor", _quadrotor, {}, "003 6-DOF quadrotor"),
    }
)


def rig(name: str) -> RigSpec:
    """The spec of rig ``name`` (InvalidOptionError listing the known ones otherwise)."""
    if name not in RIGS:
        raise InvalidOptionError(f"unknown rig {name!r}; choose one of {sorted(RIGS)}.")
    return RIGS[name]


def params_toml(
    estimate: Any,
    *,
    logs: Sequence[str] = (),
    tied: Sequence[str] = (),
    note: str = "",
    predictor: str = "simulation",
) -> str:
    """The rig's parameter TOML of ``estimate.params`` with the standard errors.

    Every parameter is a top-level ``name = value`` line (so the file is a parameter
    set), commented with its unit and either its standard error and 95 % interval
    (identified), ``tied`` (computed from identified ones; the names in ``tied``) or its
    source (fixed); ``[identification]`` records the free
    names, the logs, the predictor (``"simulation"`` or ``"kalman"``), the standard
    errors and any estimated initial states (``[identification.initial_states]``, by
    ``"x0[<state>]@<log>"``; never parameters of the rig) machine-readably.
    """
    params = estimate.params
    lo, hi = estimate.interval(0.95)
    idx = {n: i for i, n in enumerate(estimate.names)}
    lines = [f"# {type(params).__name__} identified by rotorlab (prediction-error method)"]
    if note:
        lines.append(f"# {note}")
    for name, value, unit, source in params.table():
        if name in idx:
            i = idx[name]
            comment = (
                f"[{unit}] identified: std error {estimate.std_errors[i]:.3g}, 95 % interval "
                f"{lo[i]:.6g} .. {hi[i]:.6g}"
            )
        elif name in tied:
            comment = f"[{unit}] tied: computed from the identified parameters"
        else:
            comment = f"[{unit}] fixed: {source}"
        lines.append(f"{name} = {float(value)!r}  # {comment}")
    lines += [
        "",
        "[identification]",
        "free = [" + ", ".join(f'"{n}"' for n in estimate.names) + "]",
        "logs = [" + ", ".join(f'"{n}"' for n in logs) + "]",
        f'predictor = "{predictor}"',
        "",
        "[identification.std_errors]",
    ]
    lines += [f"{n} = {float(estimate.std_errors[i])!r}" for n, i in idx.items()]
    names = tuple(getattr(estimate, "x0_names", ()))
    if names:  # estimated initial states: recorded, never parameters of the rig
        lines += ["", "[identification.initial_states]"]
        lines += [
            f'"{n}" = {float(v)!r}  # [{estimate.x0_units.get(n, "?")}] std error {float(e):.3g}'
            for n, v, e in zip(names, estimate.x0_values, estimate.x0_std_errors, strict=True)
        ]
    return "\n".join(lines) + "\n"


def load_params(path: str | Path, params_type: type) -> Any:
    """A rig's ``Params`` from a TOML file (``params_toml``'s, or a plain parameter file).

    The ``[identification]`` table is skipped; any other unknown key raises
    :class:`~rotorlab.errors.ParameterError` (from the parameter set). Missing keys keep
    their defaults.
    """
    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"parameter file {str(p)!r} does not exist.")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{p.name} is not valid TOML: {exc}") from exc
    data.pop("identification", None)
    return params_type.from_dict({**params_type().to_dict(), **data})
