"""ANSI C89 code for the runtime laws: ``generate_c(law, name, scalar=..., out_dir=...)``.

Each law becomes ``<name>.h``, ``<name>.c``, a ``Makefile`` and ``test_<name>.c`` (the
reference vectors recorded from the Python law, see :mod:`rotorlab.codegen.harness`).
The C is a second implementation of the law's ``step``:

- ``void <name>_init(<name>_state *s)`` sets the state the Python ``init()`` returns;
- ``void <name>_step(<name>_state *s, const scalar *y, const scalar *r, scalar *u)``
  computes one step. For controllers ``y`` is the measurement (or state), ``r`` the
  reference and ``u`` the command; for a stand-alone estimator ``y`` is the
  measurement, ``r`` the applied command and ``u`` the estimate the Python ``step``
  returns. ``r`` may be NULL when ``<NAME>_NR`` is 0.

Safety: if any entry of ``y`` or ``r`` is NaN or infinite (or, for the tilt correction,
the slant range is negative), the step writes the *held* output (the last valid one;
before the first valid step the law's safe output, e.g. ``u_eq`` clipped to the
limits), leaves the state unchanged and sets ``s->fault = 1``; a time-varying Kalman
filter whose innovation covariance is not positive definite does the same with
``s->fault = 2``; an MPC whose unconstrained target violates the hard bounds, with
``s->fault = 3`` (see :mod:`rotorlab.codegen.mpc`). A valid step sets ``s->fault = 0``.
``s->nfaults`` counts faulty steps.

C89 rules followed: ``/* */`` comments, declarations at the start of blocks and never
initialized, no dynamic memory, no recursion, no variable-length arrays, loops with
compile-time bounds, parameters in a ``static const`` struct. Signal names reach the C
only through :func:`rotorlab.codegen.names.comment_text` and index macros through
:func:`rotorlab.codegen.names.c_identifier`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.codegen.emit import SCALARS, c_initializer, c_literal
from rotorlab.codegen.names import c_identifiers, comment_text, law_prefix
from rotorlab.codegen.quaternion import QuaternionHelpers
from rotorlab.errors import CapabilityError, DomainError, InvalidOptionError
from rotorlab.laws import (
    PID,
    IntegralStateFeedback,
    KalmanFilter,
    Observer,
    OutputFeedback,
    StateFeedback,
    SteadyStateKalman,
)
from rotorlab.laws.median_filter import MedianFilter
from rotorlab.laws.mpc import MPC
from rotorlab.laws.tilt_correction import TiltCorrection

__all__ = ["GeneratedC", "generate_c", "generate_sources", "safe_output"]

_RESERVED_FIELDS = ("hold", "fault", "nfaults")


@dataclass(frozen=True)
class GeneratedC:
    """What :func:`generate_c` wrote.

    Attributes
    ----------
    prefix : str
        The C prefix (file stem, function and type prefix).
    scalar : {"double", "float"}
    directory : Path
    header, source, makefile : Path
    test : Path or None
        ``test_<prefix>.c`` (None for :func:`generate_sources`).
    ny, nr, nu : int
        Sizes of ``y``, ``r`` and ``u`` (the ``<NAME>_NY/_NR/_NU`` macros).
    hold0 : ndarray
        The safe output before the first valid step.
    kind : str
        What was generated ("law" or "quaternion").
    """

    prefix: str
    scalar: str
    directory: Path
    header: Path
    source: Path
    makefile: Path
    test: Path | None
    ny: int
    nr: int
    nu: int
    hold0: np.ndarray = field(repr=False)
    kind: str = "law"


# ---------------------------------------------------------------------- code assembly
@dataclass
class _Unit:
    """Collects the parameters, state fields and static functions of one generated law."""

    P: str  # prefix
    scalar: str
    params: list[tuple[str, np.ndarray, str]] = field(default_factory=list)
    fields: list[tuple[str, str, int, str]] = field(default_factory=list)
    inits: list[str] = field(default_factory=list)
    funcs: list[str] = field(default_factory=list)
    helpers: set[str] = field(default_factory=set)

    def lit(self, x: float) -> str:
        return c_literal(x, self.scalar)

    def param(self, name: str, value: Any, doc: str) -> str:
        """Add a parameter (flattened row-major) and return its C expression."""
        a = np.asarray(value, dtype=float)
        self.params.append((name, a.ravel().copy(), f"{doc} ({'x'.join(map(str, a.shape))})"))
        return f"{self.P}_par.{name}"

    def state(self, name: str, size: int, doc: str, init: Any = 0.0, ctype: str = "") -> str:
        """Add a state field (scalar array, or an int when ``ctype``) with its init value."""
        ct = ctype or f"{self.P}_scalar"
        self.fields.append((name, ct, size, doc))
        if ctype:
            self.inits.append(f"s->{name} = {init};")
            return f"s->{name}"
        a = np.broadcast_to(np.asarray(init, dtype=float).ravel(), (size,))
        if np.any(a != 0.0):
            src = self.param(f"{name}_init", a, f"initial value of {name}")
            self.inits.append(f"for (i = 0; i < {size}; ++i) {{ s->{name}[i] = {src}[i]; }}")
        else:
            self.inits.append(
                f"for (i = 0; i < {size}; ++i) {{ s->{name}[i] = {self.P.upper()}_ZERO; }}"
            )
        return f"s->{name}"

    def mv(self, op: str, y: str, A: str, x: str, rows: int, cols: int) -> str:
        """``y = A x`` (op "="), ``y += A x`` ("+") or ``y -= A x`` ("-"), dot first."""
        if rows == 0:
            return "/* empty product */"
        if cols == 0:
            return "/* no columns */" if op != "=" else self._zero(y, rows)
        name = {"=": "mv", "+": "mv_add", "-": "mv_sub"}[op]
        self.helpers.add(name)
        return f"{self.P}_{name}({y}, {A}, {x}, {rows}, {cols});"

    def _zero(self, y: str, n: int) -> str:
        return f"for (i = 0; i < {n}; ++i) {{ {y}[i] = {self.P.upper()}_ZERO; }}"

    def clamp(self, v: str, u: str, lo: np.ndarray, hi: np.ndarray, sg: str | None) -> list[str]:
        """Unrolled saturation u = min(max(v, lo), hi) of the channels with finite limits."""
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


_HELPERS = {
    "mv": ("y = A x", "y[i] = acc;"),
    "mv_add": ("y += A x", "y[i] = y[i] + acc;"),
    "mv_sub": ("y -= A x", "y[i] = y[i] - acc;"),
}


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


def _local_name(decl: str) -> str:
    """The variable declared by ``decl`` (e.g. ``double v[3];`` -> ``v``)."""
    return re.split(r"[\[;]", decl.split()[-1])[0]


def _func(unit: _Unit, signature: str, doc: str, locals_: list[str], body: list[str]) -> None:
    text = "\n".join(body)
    used = [d for d in locals_ if re.search(r"\b" + _local_name(d) + r"\b", text)]
    decl = [f"    {d}" for d in used]
    code = [f"    {b}" for b in body]
    unit.funcs.append(
        f"/** {comment_text(doc)} */\nstatic {signature}\n{{\n" + "\n".join(decl + code) + "\n}\n"
    )


# ---------------------------------------------------------------------- controllers
def _state_feedback(u: _Unit, law: StateFeedback, c: str) -> tuple[str, list[str]]:
    S, P = f"{u.P}_scalar", u.P
    m, n = law.nout, law.nin
    negK = u.param(f"{c}negK", -np.asarray(law.K), "-K, command from state")
    body = [u.mv("=", "v", negK, "x", m, n)]
    if law._has_c0:
        c0 = u.param(f"{c}c0", law._c0, "u_eq + K x_eq")
        body.append(f"for (i = 0; i < {m}; ++i) {{ v[i] = v[i] + {c0}[i]; }}")
    if law._has_ref:
        RT = u.param(f"{c}Nr", law._RT.T, "Nu + K Nx, command from reference")
        body.append(u.mv("+", "v", RT, "r", m, law.nref))
    else:
        body.append("(void)r;")
    body += u.clamp("v", "u", law._lo, law._hi, None)
    body.append("(void)s;")
    _func(
        u,
        f"void {P}_{c}step({P}_state *s, const {S} *x, const {S} *r, {S} *u)",
        "state feedback u = sat(u_eq + (Nu + K Nx) r - K (x - x_eq))",
        [f"{S} v[{m}];", "int i;"],
        body,
    )
    return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}});", []


def _lqi(u: _Unit, law: IntegralStateFeedback, c: str, measured: bool) -> tuple[str, list[str]]:
    S, P = f"{u.P}_scalar", u.P
    m, n, q = law.nout, law.nin, law.nref
    z = u.state(f"{c}z", q, "integrators z of the tracking error r - y_s")
    negKx = u.param(f"{c}negKx", -np.asarray(law.Kx), "-Kx")
    negKz = u.param(f"{c}negKz", law._negKz, "-Kz")
    locals_ = [f"{S} v[{m}];", f"{S} e[{q}];", f"{S} t[{max(q, m)}];", "int i;"]
    body = [u.mv("=", "v", negKx, "x", m, n), u.mv("+", "v", negKz, z, m, q)]
    if law._has_c0:
        c0 = u.param(f"{c}c0", law._c0, "u_eq + Kx x_eq")
        body.append(f"for (i = 0; i < {m}; ++i) {{ v[i] = v[i] + {c0}[i]; }}")
    if measured:
        body += [f"e[{j}] = r[{j}] - y[{k}];" for j, k in enumerate(law.measured_index or ())]
        add_D = False
    else:
        negCs = u.param(f"{c}negCs", -np.asarray(law.C_s), "-C_s, tracked outputs")
        body.append(u.mv("=", "t", negCs, "x", q, n))
        body.append(f"for (i = 0; i < {q}; ++i) {{ e[i] = r[i] + t[i]; }}")
        if law._has_cy:
            cy = u.param(f"{c}cy", law._cy, "y_eq - C_s x_eq - D_s u_eq")
            body.append(f"for (i = 0; i < {q}; ++i) {{ e[i] = e[i] - {cy}[i]; }}")
        add_D = law._has_D
    Ds = u.param(f"{c}Ds", law.D_s, "D_s") if add_D else ""
    mode = law._mode if law._sat else 0
    if law._sat:
        if mode == 1:
            locals_ += [f"int sg[{m}];", "int j;", "int push;"]
        body += u.clamp("v", "u", law._lo, law._hi, "sg" if mode == 1 else None)
    else:
        body.append(f"for (i = 0; i < {m}; ++i) {{ u[i] = v[i]; }}")
    if add_D:
        body.append(u.mv("-", "e", Ds, "u", q, m))
    if mode == 0:
        body.append(f"for (i = 0; i < {q}; ++i) {{ {z}[i] = {z}[i] + e[i]; }}")
    elif mode == 1:
        body += [
            f"for (j = 0; j < {q}; ++j) {{",
            "    push = 0;",
            f"    for (i = 0; i < {m}; ++i) {{",
            f"        if (((({S})sg[i]) * {negKz}[i * {q} + j]) * e[j] > {P.upper()}_ZERO) {{",
            "            push = 1;",
            "        }",
            "    }",
            f"    if (!push) {{ {z}[j] = {z}[j] + e[j]; }}",
            "}",
        ]
    else:
        Kb = u.param(f"{c}Kb", law.Kb, "back-calculation gain Kb")
        locals_.append(f"{S} d[{m}];")
        body += [
            f"for (i = 0; i < {m}; ++i) {{ d[i] = u[i] - v[i]; }}",
            u.mv("=", "t", Kb, "d", q, m),
            f"for (i = 0; i < {q}; ++i) {{ {z}[i] = ({z}[i] + e[i]) + t[i]; }}",
        ]
    yarg = f", const {S} *y" if measured else ""
    _func(
        u,
        f"void {P}_{c}step({P}_state *s, const {S} *x, const {S} *r, {S} *u{yarg})",
        "LQI: u = sat(u_eq - Kx (x - x_eq) - Kz z), z+ = z + r - y_s (with anti-windup)",
        locals_,
        body,
    )
    call = f"{P}_{c}step(s, {{x}}, {{r}}, {{u}}" + (", {y});" if measured else ");")
    return call, []


def _pid(u: _Unit, law: PID, c: str) -> tuple[str, list[str]]:
    S, P, Z = f"{u.P}_scalar", u.P, f"{u.P.upper()}_ZERO"
    p = law.nout
    integ = u.state(f"{c}integral", p, "integral part I[k]")
    der = u.state(f"{c}derivative", p, "filtered derivative D[k-1]")
    qprev = u.state(f"{c}q_prev", p, "previous derivative signal c r - y")
    par = {
        k: u.param(f"{c}{k}", getattr(law, f"_{k}"), k)
        for k in ("kpb", "kp", "kidt", "a", "bd", "c")
    }
    locals_ = [f"{S} v[{p}];", f"{S} q[{p}];", f"{S} d[{p}];", f"{S} di;", "int i;"]
    body = [
        f"for (i = 0; i < {p}; ++i) {{",
        f"    q[i] = {par['c']}[i] * r[i] - y[i];",
        f"    d[i] = {par['a']}[i] * {der}[i] + {par['bd']}[i] * (q[i] - {qprev}[i]);",
        f"    v[i] = (({par['kpb']}[i] * r[i] - {par['kp']}[i] * y[i]) + {integ}[i]) + d[i];",
        "}",
    ]
    mode = law._mode if law._sat else 0
    if law._sat:
        if mode == 1:
            locals_.append(f"int sg[{p}];")
        body += u.clamp("v", "u", law._lo, law._hi, "sg" if mode == 1 else None)
    else:
        body.append(f"for (i = 0; i < {p}; ++i) {{ u[i] = v[i]; }}")
    upd = [f"    di = {par['kidt']}[i] * (r[i] - y[i]);"]
    if mode == 1:
        upd.append(
            f"    if ((sg[i] > 0 && di > {Z}) || (sg[i] < 0 && di < {Z})) "
            f"{{ di = {P.upper()}_ZERO; }}"
        )
    elif mode == 2:
        kbc = u.param(f"{c}kbc", law._kbc, "dt / Tt")
        upd.append(f"    di = di + {kbc}[i] * (u[i] - v[i]);")
    body += [f"for (i = 0; i < {p}; ++i) {{", *upd]
    body += [
        f"    {integ}[i] = {integ}[i] + di;",
        f"    {der}[i] = d[i];",
        f"    {qprev}[i] = q[i];",
        "}",
    ]
    _func(
        u,
        f"void {P}_{c}step({P}_state *s, const {S} *y, const {S} *r, {S} *u)",
        "PID per channel: u = sat(Kp (b r - y) + I + D), filtered derivative on c r - y",
        locals_,
        body,
    )
    return f"{P}_{c}step(s, {{x}}, {{r}}, {{u}});", []


def _controller(u: _Unit, law: Any, c: str, measured: bool = False) -> str:
    if isinstance(law, StateFeedback):
        return _state_feedback(u, law, c)[0]
    if isinstance(law, IntegralStateFeedback):
        return _lqi(u, law, c, measured)[0]
    if isinstance(law, PID):
        return _pid(u, law, c)[0]
    from rotorlab.codegen.course import course_controller

    call = course_controller(u, law, c, measured)
    if call is not None:
        return call
    raise InvalidOptionError(
        f"cannot generate C for a {type(law).__name__} controller; supported: StateFeedback, "
        "IntegralStateFeedback, PID."
    )


# ---------------------------------------------------------------------- estimators
@dataclass(frozen=True)
class _Est:
    has_gain: bool  # a gain() function that may fail (time-varying Kalman)
    current: bool


def _gain_estimator(u: _Unit, est: Observer | SteadyStateKalman, e: str) -> _Est:
    S, P = f"{u.P}_scalar", u.P
    n, m, p = est.nstates, est.ninputs, est.noutputs
    x = u.state(f"{e}x", n, "prediction x^[k|k-1]")
    F = u.param(f"{e}F", est._FT.T, "A - L C")
    G = u.param(f"{e}G", est._GT.T, "B - L D") if m else ""
    L = u.param(f"{e}L", est._LT.T, "predictor gain L")
    current = est.form == "current"
    body: list[str] = []
    if current:
        IMC = u.param(f"{e}IMC", est._IMCT.T, "I - M C")
        M = u.param(f"{e}M", est._MT.T, "filter gain M")
        body += [u.mv("=", "xhat", IMC, x, n, n), u.mv("+", "xhat", M, "y", n, p)]
        if m and np.any(est._MDT != 0.0):
            MD = u.param(f"{e}MD", est._MDT.T, "M D")
            body.append(u.mv("-", "xhat", MD, "uc", n, m))
        else:
            body.append("(void)uc;")
    else:
        body += [f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}", "(void)y;", "(void)uc;"]
    _func(
        u,
        f"void {P}_{e}correct({P}_state *s, const {S} *y, const {S} *uc, {S} *xhat)",
        "the estimate used at time k (x^[k|k-1] or x^[k|k])",
        ["int i;"],
        body,
    )
    pbody = [u.mv("=", "xn", F, x, n, n)]
    pbody.append(u.mv("+", "xn", G, "uc", n, m) if m else "(void)uc;")
    pbody += [u.mv("+", "xn", L, "y", n, p), f"for (i = 0; i < {n}; ++i) {{ {x}[i] = xn[i]; }}"]
    _func(
        u,
        f"void {P}_{e}predict({P}_state *s, const {S} *y, const {S} *uc)",
        "x^[k+1|k] = (A - L C) x^ + (B - L D) u + L y",
        [f"{S} xn[{n}];", "int i;"],
        pbody,
    )
    return _Est(False, current)


def _kalman(u: _Unit, kf: KalmanFilter, e: str) -> _Est:
    S, P, Z = f"{u.P}_scalar", u.P, f"{u.P.upper()}_ZERO"
    s = kf.sys
    n, m, p = kf.nstates, kf.ninputs, kf.noutputs
    x = u.state(f"{e}x", n, "prediction x^[k|k-1] (x^[k|k] between correct and predict)")
    Pm = u.state(f"{e}P", n * n, "covariance P[k|k-1], row-major n x n", init=kf.P0)
    K = u.state(f"{e}K", n * p, "workspace: Kalman gain of the current step")
    Sm = u.state(f"{e}S", p * p, "workspace: LDL^T factors of C P C^T + Rv")
    A = u.param(f"{e}A", s.A, "A")
    AT = u.param(f"{e}AT", s.A.T, "A^T (for row-wise products)")
    B = u.param(f"{e}B", s.B, "B") if m else ""
    C = u.param(f"{e}C", s.C, "C")
    hasD = m > 0 and bool(np.any(s.D != 0.0))
    D = u.param(f"{e}D", s.D, "D") if hasD else ""
    Rv = u.param(f"{e}Rv", kf.Rv, "measurement-noise covariance Rv")
    GQG = u.param(f"{e}GQG", kf._GQG, "G Qw G^T")
    gbody = [
        "/* PCt = P C^T */",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (j = 0; j < {p}; ++j) {{",
        f"        acc = {Z};",
        f"        for (k = 0; k < {n}; ++k) {{ acc += {Pm}[i * {n} + k] * {C}[j * {n} + k]; }}",
        f"        PCt[i * {p} + j] = acc;",
        "    }",
        "}",
        "/* S = C PCt + Rv */",
        f"for (i = 0; i < {p}; ++i) {{",
        f"    for (j = 0; j < {p}; ++j) {{",
        f"        acc = {Z};",
        f"        for (k = 0; k < {n}; ++k) {{ acc += {C}[i * {n} + k] * PCt[k * {p} + j]; }}",
        f"        {Sm}[i * {p} + j] = acc + {Rv}[i * {p} + j];",
        "    }",
        "}",
        "/* LDL^T factorization in place: unit lower L below the diagonal, D on it */",
        f"for (j = 0; j < {p}; ++j) {{",
        f"    acc = {Sm}[j * {p} + j];",
        "    for (k = 0; k < j; ++k) {",
        f"        acc -= {Sm}[j * {p} + k] * {Sm}[j * {p} + k] * {Sm}[k * {p} + k];",
        "    }",
        f"    if (!(acc > {Z})) {{ return 1; }}",
        f"    {Sm}[j * {p} + j] = acc;",
        f"    for (i = j + 1; i < {p}; ++i) {{",
        f"        acc = {Sm}[i * {p} + j];",
        "        for (k = 0; k < j; ++k) {",
        f"            acc -= {Sm}[i * {p} + k] * {Sm}[j * {p} + k] * {Sm}[k * {p} + k];",
        "        }",
        f"        {Sm}[i * {p} + j] = acc / {Sm}[j * {p} + j];",
        "    }",
        "}",
        "/* row i of K solves S K_i = PCt_i (S symmetric) */",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (j = 0; j < {p}; ++j) {{",
        f"        acc = PCt[i * {p} + j];",
        f"        for (k = 0; k < j; ++k) {{ acc -= {Sm}[j * {p} + k] * {K}[i * {p} + k]; }}",
        f"        {K}[i * {p} + j] = acc;",
        "    }",
        f"    for (j = 0; j < {p}; ++j) {{",
        f"        {K}[i * {p} + j] = {K}[i * {p} + j] / {Sm}[j * {p} + j];",
        "    }",
        f"    for (jj = 0; jj < {p}; ++jj) {{",
        f"        j = {p} - 1 - jj;",
        f"        acc = {K}[i * {p} + j];",
        f"        for (k = j + 1; k < {p}; ++k) {{ acc -= {Sm}[k * {p} + j] * {K}[i * {p} + k]; }}",
        f"        {K}[i * {p} + j] = acc;",
        "    }",
        "}",
        "return 0;",
    ]
    _func(
        u,
        f"int {P}_{e}gain({P}_state *s)",
        "Kalman gain K = P C^T (C P C^T + Rv)^-1; returns 1 (state untouched) unless S > 0",
        [f"{S} PCt[{n * p}];", f"{S} acc;", "int i;", "int j;", "int jj;", "int k;"],
        gbody,
    )
    current = kf.form == "current"
    cbody = [
        "/* innovation y - C x - D u */",
        f"for (j = 0; j < {p}; ++j) {{",
        f"    acc = {Z};",
        f"    for (k = 0; k < {n}; ++k) {{ acc += {C}[j * {n} + k] * {x}[k]; }}",
        "    innov[j] = y[j] - acc;",
        "}",
    ]
    cbody.append(u.mv("-", "innov", D, "uc", p, m) if hasD else "(void)uc;")
    cbody += [
        "/* W = (I - K C) P = P - K (P C^T)^T */",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (j = 0; j < {p}; ++j) {{",
        f"        acc = {Z};",
        f"        for (k = 0; k < {n}; ++k) {{ acc += {Pm}[i * {n} + k] * {C}[j * {n} + k]; }}",
        f"        PCt[i * {p} + j] = acc;",
        "    }",
        "}",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (j = 0; j < {n}; ++j) {{",
        f"        acc = {Z};",
        f"        for (k = 0; k < {p}; ++k) {{ acc += {K}[i * {p} + k] * PCt[j * {p} + k]; }}",
        f"        W[i * {n} + j] = {Pm}[i * {n} + j] - acc;",
        "    }",
        "}",
        "/* KR = K Rv - W C^T, so that P[k|k] = W + KR K^T (the Joseph form) */",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (j = 0; j < {p}; ++j) {{",
        f"        acc = {Z};",
        f"        for (k = 0; k < {n}; ++k) {{ acc += W[i * {n} + k] * {C}[j * {n} + k]; }}",
        f"        KR[i * {p} + j] = -acc;",
        f"        acc = {Z};",
        f"        for (k = 0; k < {p}; ++k) {{ acc += {K}[i * {p} + k] * {Rv}[k * {p} + j]; }}",
        f"        KR[i * {p} + j] = KR[i * {p} + j] + acc;",
        "    }",
        "}",
        "/* P[k|k] is symmetric: compute the upper triangle, mirror it */",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (j = i; j < {n}; ++j) {{",
        f"        acc = {Z};",
        f"        for (k = 0; k < {p}; ++k) {{ acc += KR[i * {p} + k] * {K}[j * {p} + k]; }}",
        f"        {Pm}[i * {n} + j] = W[i * {n} + j] + acc;",
        f"        {Pm}[j * {n} + i] = {Pm}[i * {n} + j];",
        "    }",
        "}",
    ]
    if not current:
        cbody.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}")
    cbody += [
        "/* x^[k|k] = x^[k|k-1] + K innov */",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    acc = {Z};",
        f"    for (k = 0; k < {p}; ++k) {{ acc += {K}[i * {p} + k] * innov[k]; }}",
        f"    {x}[i] = {x}[i] + acc;",
        "}",
    ]
    if current:
        cbody.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = {x}[i]; }}")
    _func(
        u,
        f"void {P}_{e}correct({P}_state *s, const {S} *y, const {S} *uc, {S} *xhat)",
        "measurement update with the gain of gain(): x^ and P become x^[k|k], P[k|k]",
        [
            f"{S} innov[{p}];",
            f"{S} PCt[{n * p}];",
            f"{S} W[{n * n}];",
            f"{S} KR[{n * p}];",
            f"{S} acc;",
            "int i;",
            "int j;",
            "int k;",
        ],
        cbody,
    )
    pbody = [u.mv("=", "xn", A, x, n, n)]
    pbody.append(u.mv("+", "xn", B, "uc", n, m) if m else "(void)uc;")
    pbody += [
        "(void)y;",
        f"for (i = 0; i < {n}; ++i) {{ {x}[i] = xn[i]; }}",
        "/* P[k+1|k] = (A P[k|k]) A^T + G Qw G^T; row updates (axpy form) vectorize */",
        f"for (i = 0; i < {n * n}; ++i) {{ AP[i] = {Z}; }}",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (k = 0; k < {n}; ++k) {{",
        f"        acc = {A}[i * {n} + k];",
        f"        for (j = 0; j < {n}; ++j) {{ AP[i * {n} + j] += acc * {Pm}[k * {n} + j]; }}",
        "    }",
        "}",
        f"for (i = 0; i < {n * n}; ++i) {{ {Pm}[i] = {GQG}[i]; }}",
        f"for (i = 0; i < {n}; ++i) {{",
        f"    for (k = 0; k < {n}; ++k) {{",
        f"        acc = AP[i * {n} + k];",
        f"        for (j = 0; j < {n}; ++j) {{ {Pm}[i * {n} + j] += acc * {AT}[k * {n} + j]; }}",
        "    }",
        "}",
    ]
    _func(
        u,
        f"void {P}_{e}predict({P}_state *s, const {S} *y, const {S} *uc)",
        "time update x^[k+1|k] = A x^[k|k] + B u, P[k+1|k] = A P[k|k] A^T + G Qw G^T",
        [f"{S} xn[{n}];", f"{S} AP[{n * n}];", f"{S} acc;", "int i;", "int j;", "int k;"],
        pbody,
    )
    return _Est(True, current)


def _estimator(u: _Unit, est: Any, e: str) -> _Est:
    if isinstance(est, (Observer, SteadyStateKalman)):
        return _gain_estimator(u, est, e)
    if isinstance(est, KalmanFilter):
        return _kalman(u, est, e)
    from rotorlab.codegen.course import course_estimator

    blk = course_estimator(u, est, e)
    if blk is not None:
        return blk  # type: ignore[no-any-return]
    raise InvalidOptionError(
        f"cannot generate C for a {type(est).__name__} estimator; supported: Observer, "
        "SteadyStateKalman, KalmanFilter."
    )


# ---------------------------------------------------------------------- filters
def _median(u: _Unit, law: MedianFilter) -> list[str]:
    S, P = f"{u.P}_scalar", u.P
    c, m = law.nchannels, law.window
    buf = u.state("window", c * m, "last samples, row-major channels x window")
    pos = u.state("pos", 1, "next slot to overwrite", 0, "int")
    primed = u.state("primed", 1, "1 once the first sample filled the window", 0, "int")
    _func(
        u,
        f"void {P}_median({P}_state *s, const {S} *y, {S} *u)",
        "insert y (the first sample fills the window) and output the window medians",
        [f"{S} w[{m}];", f"{S} t;", "int ch;", "int i;", "int j;"],
        [
            f"for (ch = 0; ch < {c}; ++ch) {{",
            f"    if ({primed}) {{ {buf}[ch * {m} + {pos}] = y[ch]; }}",
            f"    else {{ for (i = 0; i < {m}; ++i) {{ {buf}[ch * {m} + i] = y[ch]; }} }}",
            f"    for (i = 0; i < {m}; ++i) {{ w[i] = {buf}[ch * {m} + i]; }}",
            "    /* insertion sort, at most m (m - 1) / 2 moves */",
            f"    for (i = 1; i < {m}; ++i) {{",
            "        t = w[i];",
            "        for (j = i; j > 0 && w[j - 1] > t; --j) { w[j] = w[j - 1]; }",
            "        w[j] = t;",
            "    }",
            f"    u[ch] = w[{m // 2}];",
            "}",
            f"{primed} = 1;",
            f"{pos} = ({pos} + 1) % {m};",
        ],
    )
    return [f"{P}_median(s, y, u);"]


def _tilt(u: _Unit) -> list[str]:
    S, P = f"{u.P}_scalar", u.P
    two = u.lit(2.0)
    _func(
        u,
        f"void {P}_tilt(const {S} *y, {S} *u)",
        "z = (q0^2 - q1^2 - q2^2 + q3^2) zbar, e = zbar (u_x, u_y) (000, high-tilt correction)",
        [],
        [
            "u[0] = (y[0] * y[0] - y[1] * y[1] - y[2] * y[2] + y[3] * y[3]) * y[4];",
            f"u[1] = y[4] * (-{two} * (y[0] * y[2] + y[1] * y[3]));",
            f"u[2] = y[4] * ({two} * (y[0] * y[1] - y[2] * y[3]));",
        ],
    )
    return [f"{P}_tilt(y, u);"]


# ---------------------------------------------------------------------- signals
def safe_output(law: Any) -> np.ndarray:
    """The output a generated law holds before its first valid step.

    Controllers: ``u_eq`` clipped to the limits (StateFeedback, LQI; zeros for PID);
    estimators: their initial estimate x̂[0|-1]; filters: zeros.
    """
    if isinstance(law, OutputFeedback):
        return safe_output(law.controller)
    if isinstance(law, (StateFeedback, IntegralStateFeedback)):
        return np.clip(np.asarray(law.u_eq, dtype=float), law._lo, law._hi)
    if isinstance(law, PID):
        return np.clip(np.zeros(law.nout), law._lo, law._hi)
    if isinstance(law, (Observer, SteadyStateKalman, KalmanFilter)):
        return np.asarray(law.init().x, dtype=float)
    if isinstance(law, (MedianFilter, TiltCorrection)):
        return np.zeros(law.nout)
    if isinstance(law, MPC):
        from rotorlab.codegen.mpc import mpc_safe_output

        return mpc_safe_output(law)
    from rotorlab.codegen.course import course_safe_output

    hold = course_safe_output(law)
    if hold is not None:
        return hold
    raise InvalidOptionError(f"no C generator for {type(law).__name__}.")


def _signals(law: Any) -> tuple[list[str], list[str], list[str]]:
    """Names of y, r and u."""
    if isinstance(law, OutputFeedback):
        est: Any = law.estimator
        measured = getattr(est, "measured", None)
        return (
            list(measured if measured is not None else est.sys.outputs),
            _signals(law.controller)[1],
            _signals(law.controller)[2],
        )
    if isinstance(law, (StateFeedback, IntegralStateFeedback)):
        return list(law.states or ()), list(law.references or ()), list(law.inputs or ())
    if isinstance(law, PID):
        ch = list(law.channels or ())
        return [f"{c} measured" for c in ch], [f"{c} reference" for c in ch], ch
    if isinstance(law, (Observer, SteadyStateKalman, KalmanFilter)):
        s = law.sys
        return list(s.outputs), list(s.inputs), [f"{x} estimate" for x in s.states]
    if isinstance(law, MedianFilter):
        ch = list(law.channels or ())
        return ch, [], [f"{c} median" for c in ch]
    if isinstance(law, TiltCorrection):
        return ["q0", "q1", "q2", "q3", "z_measured"], [], ["z", "e_x", "e_y"]
    if isinstance(law, MPC):
        from rotorlab.codegen.mpc import mpc_signals

        return mpc_signals(law)
    from rotorlab.codegen.course import course_signals

    names = course_signals(law)
    if names is not None:
        return names
    raise InvalidOptionError(f"no C generator for {type(law).__name__}.")


def _sizes(law: Any) -> tuple[int, int, int]:
    if isinstance(law, (Observer, SteadyStateKalman, KalmanFilter)):
        return law.noutputs, law.ninputs, law.nstates
    return law.nin, law.nref, law.nout


def _describe(law: Any) -> str:
    if isinstance(law, OutputFeedback):
        return (
            f"output feedback: {_describe(law.estimator)} feeding {_describe(law.controller)}"
            + (" (integrators on measured outputs)" if law.integrate == "measurement" else "")
        )
    if isinstance(law, IntegralStateFeedback):
        return f"LQI state feedback (anti-windup {law.anti_windup})"
    if isinstance(law, PID):
        return f"PID (anti-windup {law.anti_windup})"
    if isinstance(law, (Observer, SteadyStateKalman, KalmanFilter)):
        return f"{type(law).__name__} ({law.form} form)"
    if isinstance(law, MedianFilter):
        return f"median filter over {law.window} samples"
    if isinstance(law, MPC):
        return f"MPC (condensed box QP, horizon {law.design.horizon})"
    return type(law).__name__


# ---------------------------------------------------------------------- the law's step
def _build(law: Any, unit: _Unit) -> list[str]:
    """Emit the blocks and return the body of the public step (after the input check)."""
    P = unit.P
    S = f"{P}_scalar"
    if isinstance(law, OutputFeedback):
        est = _estimator(unit, law.estimator, "e_")
        call = _controller(unit, law.controller, "c_", law.integrate == "measurement")
        n = law.estimator.nstates
        body = []
        if est.has_gain:
            body.append(f"if ({P}_e_gain(s)) {{ {P}_fail(s, u, 2); return; }}")
        if est.current:
            body.append(f"{P}_e_correct(s, y, u, xhat);")
            body.append(call.format(x="xhat", r="r", u="u", y="y"))
        elif est.has_gain:  # the Kalman update needs u[k]: estimate x^[k|k-1] first
            body.append(f"for (i = 0; i < {n}; ++i) {{ xhat[i] = s->e_x[i]; }}")
            body.append(call.format(x="xhat", r="r", u="u", y="y"))
            body.append(f"{P}_e_correct(s, y, u, xhat);")
        else:  # constant-gain predictor form: correct() copies x^[k|k-1], reads neither y nor u
            body.append(f"{P}_e_correct(s, y, u, xhat);")
            body.append(call.format(x="xhat", r="r", u="u", y="y"))
        body.append(f"{P}_e_predict(s, y, u);")
        unit.inits.append("/* locals */")
        return [f"{S} xhat[{n}];", "#", *body]
    if isinstance(law, (Observer, SteadyStateKalman, KalmanFilter)):
        est = _estimator(unit, law, "e_")
        body = []
        if est.has_gain:
            body.append(f"if ({P}_e_gain(s)) {{ {P}_fail(s, u, 2); return; }}")
        body += [f"{P}_e_correct(s, y, r, u);", f"{P}_e_predict(s, y, r);"]
        return ["#", *body]
    if isinstance(law, MedianFilter):
        return ["#", *_median(unit, law)]
    if isinstance(law, TiltCorrection):
        return ["#", "(void)s;", *_tilt(unit)]
    if isinstance(law, MPC):
        from rotorlab.codegen.mpc import mpc_step

        return mpc_step(unit, law)
    call = _controller(unit, law, "c_", False)
    return ["#", call.format(x="y", r="r", u="u", y="y")]


def _header(unit: _Unit, law: Any, prefix: str, sizes: tuple[int, int, int]) -> str:
    P, U = prefix, prefix.upper()
    ny, nr, nu = sizes
    yn, rn, un = _signals(law)
    lines = [
        f"/** {P}.h: {comment_text(_describe(law))}, generated by rotorlab (ANSI C89). */",
        f"#ifndef {U}_H",
        f"#define {U}_H",
        "",
        f"/** Scalar type of every signal and parameter ({unit.scalar}). */",
        f"typedef {unit.scalar} {P}_scalar;",
        f"#define {U}_ZERO (({P}_scalar)0)",
        "",
        f"/** Number of entries of y (measurement or state fed back). */\n#define {U}_NY {ny}",
        "/** Number of entries of r (reference; for an estimator the applied command). */",
        f"#define {U}_NR {nr}",
        "/** Number of entries of u (command; for an estimator the estimate). */",
        f"#define {U}_NU {nu}",
        "",
    ]
    reserved = {f"{U}_{x}" for x in ("NY", "NR", "NU", "ZERO", "H")}
    for tag, names in (("Y", yn), ("R", rn), ("U", un)):
        ids = c_identifiers(names, reserved)
        for i, (nm, cid) in enumerate(zip(names, ids, strict=True)):
            lines.append(f"/** {tag.lower()}[{i}]: {comment_text(nm)} */")
            lines.append(f"#define {U}_{tag}_{cid} {i}")
    lines += [
        "",
        f"/** Parameters (row-major flat matrices), one static const instance in {P}.c. */",
    ]
    lines.append("typedef struct {")
    for name, vals, doc in unit.params:
        lines.append(f"    {P}_scalar {name}[{len(vals)}]; /**< {comment_text(doc)} */")
    if not unit.params:
        lines.append("    int unused; /**< no parameters */")
    lines.append(f"}} {P}_params;")
    lines += [
        "",
        "/** State of the law (all of it: the step is a function of this and its inputs). */",
    ]
    lines.append("typedef struct {")
    for name, ctype, size, doc in unit.fields:
        dim = "" if ctype in ("int",) else f"[{size}]"
        lines.append(f"    {ctype} {name}{dim}; /**< {comment_text(doc)} */")
    lines.append(
        f"    {P}_scalar hold[{max(nu, 1)}]; /**< last valid output, written on a fault */"
    )
    lines.append(
        "    int fault; /**< 0 valid, 1 non-finite or invalid input, 2 numerical, 3 MPC target */"
    )
    lines.append("    unsigned long nfaults; /**< number of faulty steps since init */")
    lines.append(f"}} {P}_state;")
    lines += [
        "",
        "/** Set the state to the Python law's init(). */",
        f"void {P}_init({P}_state *s);",
        "",
        "/**",
        f" * One step: y[{U}_NY], r[{U}_NR] (may be NULL when {U}_NR is 0) -> u[{U}_NU].",
        " * NaN/inf inputs: u = last valid output, state unchanged, s->fault = 1.",
        " */",
        f"void {P}_step({P}_state *s, const {P}_scalar *y, const {P}_scalar *r, {P}_scalar *u);",
        "",
        f"#endif /* {U}_H */",
        "",
    ]
    return "\n".join(lines)


def _source(
    unit: _Unit, law: Any, prefix: str, sizes: tuple[int, int, int], step: list[str]
) -> str:
    P, U = prefix, prefix.upper()
    ny, nr, nu = sizes
    S = f"{P}_scalar"
    safe_output(law)
    lines = [f"/** {P}.c: generated by rotorlab; see {P}.h. */", f'#include "{P}.h"', ""]
    if "math" in unit.helpers:  # sin and cos of a nonlinear prediction (C89 libm)
        lines[2:2] = ["#include <math.h>"]
        unit.helpers.discard("math")
    if unit.params:
        lines.append(f"static const {P}_params {P}_par = {{")
        for k, (_name, vals, _doc) in enumerate(unit.params):
            lines.append(
                "    "
                + c_initializer(vals, unit.scalar)
                + ("," if k < len(unit.params) - 1 else "")
            )
        lines += ["};", ""]
    lines.append(f"#define {U}_FINITE(v) ((v) - (v) == {U}_ZERO)")
    lines.append("")
    for h in sorted(unit.helpers):
        lines.append(_helper_text(P, h))
    lines.append(
        f"/** Hold the last valid output and flag the fault (state unchanged). */\n"
        f"static void {P}_fail({P}_state *s, {S} *u, int code)\n{{\n    int i;\n"
        f"    for (i = 0; i < {nu}; ++i) {{ u[i] = s->hold[i]; }}\n"
        f"    s->fault = code;\n    s->nfaults = s->nfaults + 1UL;\n}}\n"
    )
    checks = [f"for (i = 0; i < {ny}; ++i) {{ if (!{U}_FINITE(y[i])) {{ return 0; }} }}"]
    if nr:
        checks.append(f"for (i = 0; i < {nr}; ++i) {{ if (!{U}_FINITE(r[i])) {{ return 0; }} }}")
    else:
        checks.append("(void)r;")
    if isinstance(law, TiltCorrection):
        checks.append(f"if (y[4] < {U}_ZERO) {{ return 0; }}")
    lines.append(
        f"/** 1 if every input is finite (and valid), else 0. */\n"
        f"static int {P}_inputs_ok(const {S} *y, const {S} *r)\n{{\n    int i;\n"
        + "\n".join(f"    {c}" for c in checks)
        + "\n    return 1;\n}\n"
    )
    lines += unit.funcs
    hold_src = f"{P}_par.hold_init"
    init = ["int i;", *unit.inits]
    if nu:
        init.append(f"for (i = 0; i < {nu}; ++i) {{ s->hold[i] = {hold_src}[i]; }}")
    init += ["s->fault = 0;", "s->nfaults = 0UL;"]
    init = [ln for ln in init if ln != "/* locals */"]
    if "for (i" not in "\n".join(init):
        init.append("(void)i;")
    lines.append(
        f"void {P}_init({P}_state *s)\n{{\n" + "\n".join(f"    {x}" for x in init) + "\n}\n"
    )
    cut = step.index("#")
    decls, body = step[:cut], step[cut + 1 :]
    lines.append(
        f"void {P}_step({P}_state *s, const {S} *y, const {S} *r, {S} *u)\n{{\n"
        + "".join(f"    {d}\n" for d in decls)
        + "    int i;\n"
        + f"    if (!{P}_inputs_ok(y, r)) {{ {P}_fail(s, u, 1); return; }}\n"
        + "".join(f"    {b}\n" for b in body)
        + f"    for (i = 0; i < {nu}; ++i) {{ s->hold[i] = u[i]; }}\n"
        + "    s->fault = 0;\n}\n"
    )
    return "\n".join(lines)


def _makefile(prefix: str) -> str:
    P = prefix
    return (
        f"# Makefile for the generated law {P} (rotorlab).\n"
        "CC ?= gcc\n"
        "CFLAGS ?= -std=c89 -pedantic -Wall -Wextra -Werror -O2\n"
        "LDLIBS ?= -lm\n\n"
        ".PHONY: all test lib clean\n\n"
        f"all: test_{P}\n\n"
        f"test_{P}: test_{P}.c {P}.c {P}.h\n"
        f"\t$(CC) $(CFLAGS) -o $@ test_{P}.c {P}.c $(LDLIBS)\n\n"
        f"test: test_{P}\n\t./test_{P}\n\n"
        f"lib: lib{P}.so\n\n"
        f"lib{P}.so: {P}.c {P}.h\n"
        f"\t$(CC) $(CFLAGS) -fPIC -shared -o $@ {P}.c $(LDLIBS)\n\n"
        f"clean:\n\trm -f test_{P} lib{P}.so\n"
    )


_SUPPORTED = (
    StateFeedback,
    IntegralStateFeedback,
    PID,
    Observer,
    SteadyStateKalman,
    KalmanFilter,
    OutputFeedback,
    MedianFilter,
    TiltCorrection,
    MPC,
)


def _check_law(law: Any) -> None:
    """Refuse laws without a generator (the parts of an OutputFeedback are checked later)."""
    if not isinstance(law, _SUPPORTED):
        raise InvalidOptionError(
            f"cannot generate C for {type(law).__name__}; supported: StateFeedback, "
            "IntegralStateFeedback, PID, Observer, SteadyStateKalman, KalmanFilter, "
            "OutputFeedback of those, MedianFilter, TiltCorrection, MPC (input bounds), "
            "QuaternionHelpers."
        )
    if isinstance(law, OutputFeedback) and not law.is_plain:
        from rotorlab.sim.actuators import RotorSaturation

        course = (
            law.x_eq is None
            and law.u_eq is None
            and law.y_eq is None
            and law.feedforward is None
            and law.measured is None
            and not np.any(np.isfinite(np.concatenate(law.limits)))
            and isinstance(law.applied, RotorSaturation)
        )
        if not course:  # the nonlinear-prediction filter's emitter applies the rotor clip
            raise CapabilityError(
                "this generator emits an OutputFeedback without operating point, "
                "feedforward, command limits, applied actuator or measurement subset (or the "
                "quad-course's, whose rotor clip its filter emits); this law has some of "
                "them, so its C would differ from the Python law."
            )


def generate_sources(
    law: Any, name: str, *, scalar: str = "double", out_dir: str | Path
) -> GeneratedC:
    """Write ``<name>.h``, ``<name>.c`` and the ``Makefile`` (no test program).

    See :func:`generate_c` for the parameters.
    """
    if scalar not in SCALARS:
        raise InvalidOptionError(f"scalar must be 'double' or 'float', got {scalar!r}.")
    prefix = law_prefix(name)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if isinstance(law, QuaternionHelpers):
        from rotorlab.codegen.quaternion import quaternion_sources

        h, c = quaternion_sources(prefix, scalar)
        sizes = (4, 4, 4)
    else:
        _check_law(law)
        sizes = _sizes(law)
        if 0 in (sizes[0], sizes[2]):
            raise DomainError(
                f"a law needs at least one input y and one output u, got sizes {sizes}."
            )
        unit = _Unit(prefix, scalar)
        step = _build(law, unit)
        unit.param("hold_init", safe_output(law), "safe output before the first valid step")
        c = _source(unit, law, prefix, sizes, step)
        h = _header(unit, law, prefix, sizes)
    paths = (out / f"{prefix}.h", out / f"{prefix}.c", out / "Makefile")
    for path, text in zip(paths, (h, c, _makefile(prefix)), strict=True):
        path.write_text(text, encoding="ascii")
    is_q = isinstance(law, QuaternionHelpers)
    return GeneratedC(
        prefix,
        scalar,
        out,
        *paths,
        None,
        *sizes,
        np.zeros(4) if is_q else safe_output(law),
        "quaternion" if is_q else "law",
    )


def generate_c(
    law: Any,
    name: str,
    *,
    scalar: str = "double",
    out_dir: str | Path,
    steps: int = 2000,
    rng: np.random.Generator | None = None,
    recording: Any = None,
) -> GeneratedC:
    """Generate the C89 implementation of ``law`` and its reference test program.

    Parameters
    ----------
    law : StateFeedback, IntegralStateFeedback, PID, Observer, SteadyStateKalman,
        KalmanFilter, OutputFeedback (of those), MedianFilter, TiltCorrection, MPC
        (input bounds only, see :mod:`rotorlab.codegen.mpc`) or QuaternionHelpers
        The runtime law (the Python object is the reference).
    name : str
        Prefix of the files, types and functions (sanitized; any text is safe).
    scalar : {"double", "float"}
        C type of signals and parameters.
    out_dir : path
        Directory to write ``<name>.h``, ``<name>.c``, ``Makefile`` and ``test_<name>.c``.
    steps : int
        Number of recorded reference steps when ``recording`` is None.
    rng : numpy.random.Generator, optional
        Source of the reference excitation (default ``default_rng(0)``, reproducible).
    recording : rotorlab.codegen.harness.Recording, optional
        Reference inputs and outputs to embed instead of the default excitation.

    Returns
    -------
    GeneratedC
    """
    from rotorlab.codegen import harness

    gen = generate_sources(law, name, scalar=scalar, out_dir=out_dir)
    if gen.kind == "quaternion":
        test = harness.write_quaternion_test(gen, rng=rng or np.random.default_rng(0))
    else:
        rec = recording
        if rec is None:
            rec = harness.record(
                law, *harness.excitation(law, steps, rng or np.random.default_rng(0))
            )
        test = harness.write_test(gen, rec)
    return GeneratedC(
        gen.prefix,
        gen.scalar,
        gen.directory,
        gen.header,
        gen.source,
        gen.makefile,
        test,
        gen.ny,
        gen.nr,
        gen.nu,
        gen.hold0,
        gen.kind,
    )
