"""Array validation shared by every stage (private).

Each helper turns user input into a float array of a known shape, or raises a
rotorlab error whose message names the argument and the fix.

Complex input is never cast to real (NumPy's ``dtype=float`` would drop the imaginary
part, with at most a warning): :func:`real_array` raises
:class:`~rotorlab.errors.ParameterError` naming the argument when an entry has a
nonzero imaginary part. ParameterError, not DimensionError: the shape is fine, the
value is of the wrong kind (a complex number where a real one is required). A complex
array whose imaginary parts are all exactly zero loses nothing and is accepted.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorlab.errors import (
    ArgumentTypeError,
    DimensionError,
    InvalidNamesError,
    InvalidTimeStepError,
    NonFiniteError,
    ParameterError,
)

__all__ = [
    "as_matrix",
    "as_number",
    "as_vector",
    "check_dt",
    "check_finite",
    "finite_number",
    "frozen",
    "make_names",
    "positive_seconds",
    "real_array",
]

FloatArray = NDArray[np.float64]


def check_finite(name: str, a: np.ndarray) -> None:
    """Raise NonFiniteError if ``a`` holds NaN or inf."""
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise NonFiniteError(
            f"{name} has a non-finite entry at index {tuple(int(i) for i in bad)} "
            f"({a[tuple(bad)]}); replace NaN/inf by finite numbers."
        )


_NUMERIC_KINDS = "biufc"


def real_array(name: str, value: ArrayLike) -> FloatArray:
    """``np.array(value, dtype=float)``, but refusing complex entries (module docstring).

    Ragged nested sequences raise DimensionError; strings, bytes, dates, ``None`` and
    other non-numbers raise ParameterError; integers too large for a float raise
    NonFiniteError. Each message names the argument.
    """
    if isinstance(value, (str, bytes, dict, set, frozenset)) or value is None:
        raise ParameterError(
            f"{name} must be a number or an array of numbers, got {type(value).__name__} "
            f"{_short(value)}; pass e.g. a float or a nested list / NumPy array of floats."
        )
    try:
        a = np.asarray(value)
    except (ValueError, TypeError) as exc:
        raise DimensionError(
            f"{name} must be a rectangular array of numbers (every row the same length), "
            f"got {_short(value)} ({exc}); fix the row lengths."
        ) from None
    except OverflowError:
        raise NonFiniteError(
            f"{name} holds an integer too large for a float ({_short(value)}); give finite floats."
        ) from None
    if a.dtype.kind not in _NUMERIC_KINDS:
        if a.dtype.kind != "O":
            raise ParameterError(
                f"{name} must hold real numbers, got an array of dtype {a.dtype} "
                f"({_short(value)}); convert it to floats first."
            )
        try:  # object arrays: accepted only when every entry is a number
            a = np.array(a, dtype=complex if _any_complex(a) else float)
        except OverflowError:
            raise NonFiniteError(
                f"{name} holds an integer too large for a float ({_short(value)}); give "
                "finite floats."
            ) from None
        except (ValueError, TypeError):
            raise ParameterError(
                f"{name} must hold only numbers, got {_short(value)} (an entry is not a "
                "number, or the rows have different lengths); pass an array of floats."
            ) from None
    if np.iscomplexobj(a):
        if np.any(a.imag != 0):  # (np.argwhere finds nothing in a 0-d array)
            idx = tuple(int(i) for i in np.argwhere(a.imag != 0)[0]) if a.ndim else ()
            where = f"{name}[{', '.join(map(str, idx))}]" if idx else name
            raise ParameterError(
                f"{name} must be real, but it has complex entries (e.g. {where} = "
                f"{complex(a[idx]):.6g}); rotorlab does not drop imaginary parts. Pass a real "
                f"array (take {name}.real yourself only if the imaginary part is round-off)."
            )
        a = a.real
    return np.array(a, dtype=float)


def _any_complex(a: np.ndarray) -> bool:
    return any(isinstance(v, (complex, np.complexfloating)) for v in a.flat)


def _short(value: object) -> str:
    try:
        text = repr(value)
    except Exception:
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 60 else text[:57] + "..."


def as_number(name: str, value: object, what: str = "a number") -> float:
    """A finite real Python float from a real scalar (bool, str, arrays refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ArgumentTypeError(f"{name} must be {what}, got {_short(value)}.")
    try:
        v = float(value)
    except OverflowError:
        raise NonFiniteError(f"{name} = {_short(value)} is too large for a float.") from None
    if not np.isfinite(v):
        raise NonFiniteError(f"{name} must be finite, got {v}.")
    return v


def finite_number(name: str, value: object) -> float:
    """``value`` as a finite float; ParameterError naming ``name`` otherwise (bools,
    non-numbers and integers too large for a float included)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise ParameterError(f"{name} must be a real number, got {value!r}.")
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {value!r}.")
    return v


def positive_seconds(name: str, value: object) -> float:
    """A positive finite time in seconds (a law period ``dt``, a time constant)."""
    v = finite_number(name, value)
    if v <= 0.0:
        raise ParameterError(f"{name} must be a positive number of seconds, got {v:g}.")
    return v


def frozen(a: np.ndarray) -> np.ndarray:
    """Return ``a`` marked read-only (shared by frozen result objects)."""
    a.setflags(write=False)
    return a


def as_matrix(name: str, value: ArrayLike, shape: tuple[int | None, int | None]) -> FloatArray:
    """Convert to a finite 2-D float array with the given shape (None = any size).

    A scalar is accepted for a 1 x 1 (or unconstrained) shape. A 1-D array is not
    silently reshaped: its orientation is ambiguous, so the caller must say it.
    """
    a = real_array(name, value)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    if a.ndim != 2:
        raise DimensionError(
            f"{name} must be a 2-D matrix, got an array with {a.ndim} dimension(s) and "
            f"shape {a.shape}; write a column as [[b0], [b1], ...] or a row as [[c0, c1, ...]]."
        )
    for axis, want in enumerate(shape):
        if want is not None and a.shape[axis] != want:
            raise DimensionError(f"{name} must have shape {_fmt_shape(shape)}, got {a.shape}.")
    check_finite(name, a)
    return a


def as_vector(name: str, value: ArrayLike, size: int | None = None) -> FloatArray:
    """Convert to a finite 1-D float array (a scalar becomes a length-1 vector)."""
    a = np.atleast_1d(real_array(name, value))
    if a.ndim != 1:
        raise DimensionError(f"{name} must be a 1-D vector, got shape {a.shape}.")
    if size is not None and a.shape[0] != size:
        raise DimensionError(f"{name} must have {size} entries, got {a.shape[0]}.")
    check_finite(name, a)
    return a


def check_dt(dt: float | None) -> float | None:
    """Validate a sample time: None (continuous) or a positive finite float."""
    if dt is None:
        return None
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating, np.integer)):
        raise InvalidTimeStepError(
            f"dt must be None (continuous) or a positive number of seconds, got {dt!r}."
        )
    try:
        dtf = float(dt)
    except OverflowError:
        dtf = float("inf")
    if not np.isfinite(dtf) or dtf <= 0.0:
        raise InvalidTimeStepError(
            f"dt must be None (continuous) or a positive number of seconds, got {dtf}; "
            "use dt=None for a continuous-time system."
        )
    return dtf


def make_names(kind: str, names: Iterable[str] | None, count: int, prefix: str) -> tuple[str, ...]:
    """Validate signal names or make the defaults ``prefix0, prefix1, ...``."""
    if names is None:
        return tuple(f"{prefix}{i}" for i in range(count))
    if isinstance(names, str):
        raise InvalidNamesError(
            f"{kind} names must be a sequence of strings, got the single string {names!r}; "
            f"write [{names!r}]."
        )
    try:
        out = tuple(names)
    except TypeError:
        raise InvalidNamesError(
            f"{kind} names must be a sequence of strings, got {_short(names)}; write e.g. "
            f"[{prefix + '0'!r}, ...]."
        ) from None
    if not all(isinstance(n, str) and n for n in out):
        raise InvalidNamesError(f"{kind} names must be non-empty strings, got {out!r}.")
    if len(out) != count:
        raise InvalidNamesError(f"expected {count} {kind} names, got {len(out)}: {out!r}.")
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise InvalidNamesError(f"{kind} names must be unique; repeated: {dup}.")
    return out


def _fmt_shape(shape: tuple[int | None, int | None]) -> str:
    return "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
