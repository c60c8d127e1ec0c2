"""The code of one generated law while it is assembled: parameters, state, static functions.

An emitter (:mod:`rotorlab.codegen.registry`) writes into a :class:`Unit`: parameters
go to the ``static const <P>_params`` table (flattened row-major), state fields to
``<P>_state`` with their ``init`` value, and static functions to the ``.c`` file. Names
are prefixed by the caller (``c_`` for a controller, ``e_`` for an estimator, ``a_`` for
an applied-command map) so that the blocks of a composition never collide; a duplicate
name is an error of the emitter, reported at generation time.

C89 rules the helpers keep: declarations first and never initialized, loops with
compile-time bounds, ``/* */`` comments, no dynamic memory.
"""

from __future__ import annotations

import re
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rotorlab.codegen.emit import c_literal
from rotorlab.codegen.names import comment_text

__all__ = ["Unit", "used_locals"]

_RESERVED_FIELDS = frozenset({"hold", "fault", "nfaults"})

_HELPERS = {
    "mv": ("y = A x", "y[i] = acc;"),
    "mv_add": ("y += A x", "y[i] = y[i] + acc;"),
    "mv_sub": ("y -= A x", "y[i] = y[i] - acc;"),
}


def _local_name(decl: str) -> str:
    """The variable declared by ``decl`` (e.g. ``double v[3];`` -> ``v``)."""
    return re.split(r"[\[;]", decl.split()[-1])[0]


def used_locals(decls: Sequence[str], body: Sequence[str]) -> list[str]:
    """The declarations of ``decls`` whose variable appears in ``body`` (no unused locals)."""
    text = re.sub(r"/\*.*?\*/", " ", "\n".join(body), flags=re.S)
    return [d for d in decls if re.search(r"\b" + re.escape(_local_name(d)) + r"\b", text)]


@dataclass
class Unit:
    """Collects the parameters, state fields and static functions of one generated law.

    Attributes
    ----------
    P : str
        The C prefix.
    scalar : {"double", "float"}
    params : list of (name, flat values, doc)
    fields : list of (name, C type, size, doc)
    inits : list of str
        Statements of ``<P>_init`` (``s`` is the state pointer, ``i`` an int).
    funcs : list of str
        Static function definitions, in emission order (callees first).
    helpers : set of str
        Matrix-vector helpers used (see :meth:`mv`).
    includes : set of str
        Standard headers the code needs (e.g. ``"math.h"`` for sin and cos).
    """

    P: str
    scalar: str
    params: list[tuple[str, np.ndarray, str]] = field(default_factory=list)
    fields: list[tuple[str, str, int, str]] = field(default_factory=list)
    inits: list[str] = field(default_factory=list)
    funcs: list[str] = field(default_factory=list)
    helpers: set[str] = field(default_factory=set)
    includes: set[str] = field(default_factory=set)
    shared_names: dict[Hashable, str] = field(default_factory=dict)

    @property
    def S(self) -> str:
        """The scalar type name ``<P>_scalar``."""
        return f"{self.P}_scalar"

    @property
    def Z(self) -> str:
        """The zero macro ``<P>_ZERO``."""
        return f"{self.P.upper()}_ZERO"

    def lit(self, x: float) -> str:
        """A literal of ``x`` in the unit's scalar type (bit-exact in double)."""
        return c_literal(x, self.scalar)

    def _check_name(self, name: str) -> None:
        taken = {p[0] for p in self.params} | {f[0] for f in self.fields} | _RESERVED_FIELDS
        if name in taken:
            raise ValueError(f"generated C name {name!r} is used twice (emitter prefix clash).")

    def param(self, name: str, value: Any, doc: str) -> str:
        """Add a parameter (flattened row-major) and return its C expression."""
        self._check_name(name)
        a = np.asarray(value, dtype=float)
        self.params.append((name, a.ravel().copy(), f"{doc} ({'x'.join(map(str, a.shape))})"))
        return f"{self.P}_par.{name}"

    def state(self, name: str, size: int, doc: str, init: Any = 0.0, ctype: str = "") -> str:
        """Add a state field (scalar array, or an int when ``ctype``) with its init value."""
        self._check_name(name)
        ct = ctype or self.S
        self.fields.append((name, ct, size, doc))
        if ctype:
            self.inits.append(f"s->{name} = {init};")
            return f"s->{name}"
        a = np.broadcast_to(np.asarray(init, dtype=float).ravel(), (size,))
        if np.any(a != 0.0):
            src = self.param(f"{name}_init", a, f"initial value of {name}")
            self.inits.append(f"for (i = 0; i < {size}; ++i) {{ s->{name}[i] = {src}[i]; }}")
        else:
            self.inits.append(f"for (i = 0; i < {size}; ++i) {{ s->{name}[i] = {self.Z}; }}")
        return f"s->{name}"

    def shared(self, key: Hashable, base: str) -> tuple[str, bool]:
        """The function name for ``key`` and whether it is new (emit it only then).

        Blocks that need the same function (a model's right-hand side, its mixer) get one
        copy; different keys with the same ``base`` get ``_2``, ``_3`` suffixes.
        """
        if key in self.shared_names:
            return self.shared_names[key], False
        names = set(self.shared_names.values())
        name, k = f"{self.P}_{base}", 2
        while name in names:
            name, k = f"{self.P}_{base}_{k}", k + 1
        self.shared_names[key] = name
        return name, True

    def mv(self, op: str, y: str, A: str, x: str, rows: int, cols: int) -> str:
        """``y = A x`` (op "="), ``y += A x`` ("+") or ``y -= A x`` ("-"), dot first."""
        if rows == 0:
            return "/* empty product */"
        if cols == 0:
            return "/* no columns */" if op != "=" else self.zero(y, rows)
        name = {"=": "mv", "+": "mv_add", "-": "mv_sub"}[op]
        self.helpers.add(name)
        return f"{self.P}_{name}({y}, {A}, {x}, {rows}, {cols});"

    def zero(self, y: str, n: int) -> str:
        """``y[0..n) = 0`` (uses the local ``i``)."""
        return f"for (i = 0; i < {n}; ++i) {{ {y}[i] = {self.Z}; }}"

    def clamp(
        self, v: str, u: str, lo: np.ndarray, hi: np.ndarray, sg: str | None = None
    ) -> list[str]:
        """Unrolled ``u = min(max(v, lo), hi)`` (NumPy's clip) of every channel.

        ``lo`` and ``hi`` have one entry per channel (±inf where none).
        Channels without a finite limit are copied. With ``sg``, ``sg[i]`` is set to +1
        above ``hi``, -1 below ``lo``, else 0 (for the clamping anti-windup).
        """
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        out = []
        for i in range(len(lo)):
            conds = []
            if np.isfinite(hi[i]):
                conds.append((f"{v}[{i}] > {self.lit(hi[i])}", self.lit(hi[i]), "1"))
            if np.isfinite(lo[i]):
                conds.append((f"{v}[{i}] < {self.lit(lo[i])}", self.lit(lo[i]), "-1"))
            line = ""
            for k, (cond, val, sgn) in enumerate(conds):
                tail = f" {sg}[{i}] = {sgn};" if sg else ""
                line += ("" if k == 0 else " else ") + f"if ({cond}) {{ {u}[{i}] = {val};{tail} }}"
            tail = f" {sg}[{i}] = 0;" if sg else ""
            rest = f"{{ {u}[{i}] = {v}[{i}];{tail} }}"
            out.append(f"{line} else {rest}" if line else rest)
        return out

    def func(self, signature: str, doc: str, locals_: Sequence[str], body: Sequence[str]) -> None:
        """Add ``static <signature>`` with the used ``locals_`` declared first."""
        decl = [f"    {d}" for d in used_locals(locals_, body)]
        code = [f"    {b}" for b in body]
        self.funcs.append(
            f"/** {comment_text(doc)} */\nstatic {signature}\n{{\n"
            + "\n".join(decl + code)
            + "\n}\n"
        )

    def helper_texts(self) -> list[str]:
        """Definitions of the matrix-vector helpers used (sorted by name)."""
        return [_helper_text(self.P, h) for h in sorted(self.helpers)]


def _helper_text(P: str, name: str) -> str:
    s = f"{P}_scalar"
    store = _HELPERS[name][1]
    return f"""/** {_HELPERS[name][0]} for a row-major rows x cols matrix A (dot product first). */
static void {P}_{name}({s} *y, const {s} *A, const {s} *x, int rows, int cols)
{{
    int i;
    int j;
    {s} acc;
    for (i = 0; i < rows; ++i) {{
        acc = {P.upper()}_ZERO;
        for (j = 0; j < cols; ++j) {{
            acc += A[i * cols + j] * x[j];
        }}
        {store}
    }}
}}
"""
