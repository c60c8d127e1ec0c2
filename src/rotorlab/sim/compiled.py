"""The compiled closed loop: the loop contract of :mod:`rotorlab.sim.loop`, composed from kernels.

When every part of a bound loop offers a kernel (:mod:`rotorlab.sim.kernels`: the model,
the integrator, the law, the sensors, actuators, disturbances, the reference and the
stop conditions), :func:`compiled_plan` accepts it and :func:`run_compiled` runs it in
one numba function generated for that composition. The generated function is the NumPy
loop's period, line for line (the numbers of the loop contract are its comments):

    1. the disturbances' values summed into the model's channels
    2. y_true = h(x, u_prev) for every run
    3. the sensors at their own rates, held in between
    4. the reference (and its events)
    5. the law (its estimate recorded first)
    6. the actuators in order, then the model's input bounds
       -> record; a non-finite command, then the stop conditions, end runs still going
    7. the integrator over one law period for the runs still going
       -> a non-finite state ends the run as "diverged"

Every part works on the whole batch at once, rows in run order, as the NumPy parts do,
so random parts draw in the NumPy order from the same generator (numba's ``Generator``
methods draw the same numbers); the kernels' arithmetic is the parts' own, so a compiled
run equals its NumPy run to round-off (tests: every kernel, single runs and batches).

The generated source depends only on the structure of the loop (which functions, which
widths are literal), never on the parameter values, which are arguments. It is written
to a cache directory keyed by its hash and by a fingerprint of rotorlab's own sources
(so a changed kernel never runs stale code) and compiled with numba's on-disk cache, so
later processes and campaign workers load instead of compiling.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np

from rotorlab.errors import InvalidOptionError
from rotorlab.sim._assemble import assemble_result, saturation_event
from rotorlab.sim.kernels import Kernel, KernelContext, kernel_of
from rotorlab.sim.result import Event, Outcome, SimResult

if TYPE_CHECKING:
    from rotorlab.sim.bind import BoundLoop

__all__ = [
    "COMPILE_WORTH_S",
    "CompiledPlan",
    "cache_directory",
    "compile_driver",
    "compiled_plan",
    "generated_source",
    "is_built",
    "numpy_estimate_s",
    "run_compiled",
]

_DECORATOR = '@njit(cache=_CACHE, error_model="numpy")'


# ---------------------------------------------------------------- the parts' kernels


@dataclass(frozen=True, eq=False)
class _Parts:
    """The kernels of one bound loop, in the loop's order."""

    model: Kernel
    integrator: Kernel
    law: Kernel
    reference: Kernel
    sensors: tuple[Kernel, ...]
    actuators: tuple[Kernel, ...]
    disturbances: tuple[Kernel, ...]
    stops: tuple[Kernel, ...]

    def all(self) -> list[Kernel]:
        return [
            self.model,
            self.integrator,
            self.law,
            self.reference,
            *self.sensors,
            *self.actuators,
            *self.disturbances,
            *self.stops,
        ]


def _context(bound: BoundLoop, rng: np.random.Generator | None) -> KernelContext:
    x0 = bound.x0 if bound.is_batch else bound.x0[None, :]
    u0 = bound.u0 if bound.is_batch else bound.u0[None, :]
    return KernelContext(n_runs=bound.n_runs, dt=bound.dt, u0=u0, x0=x0, rng=rng, model=bound.model)


def _kernels(bound: BoundLoop, ctx: KernelContext) -> _Parts | str:
    """Every part's kernel, or the first reason why one has none."""
    found: dict[str, Any] = {}
    single = [
        ("model", bound.model, "model"),
        ("law", bound.law, "law"),
        ("reference", bound.reference, "reference"),
    ]
    for key, part, what in single:
        k = kernel_of(part, ctx, what)
        if isinstance(k, str):
            return k
        found[key] = k
    integ = getattr(bound.integrator, "compiled_kernel", None)
    if integ is None:
        return f"integrator {type(bound.integrator).__name__} has no compiled kernel"
    ik = integ(ctx, found["model"])
    if isinstance(ik, str):
        return f"integrator {type(bound.integrator).__name__}: {ik}"
    found["integrator"] = ik
    groups = [
        ("sensors", bound.sensors or (), "sensor"),
        ("actuators", bound.actuators, "actuator"),
        ("disturbances", bound.disturbances, "disturbance"),
        ("stops", bound.stops, "stop condition"),
    ]
    for key, parts, what in groups:
        ks = []
        for part in parts:
            if key == "sensors" and not getattr(part, "hold", True):
                # the generated loop holds every sensor between its samples
                return f"sensor {type(part).__name__} has hold=False (NaN between samples)"
            k = kernel_of(part, ctx, what)
            if isinstance(k, str):
                return k
            ks.append(k)
        found[key] = tuple(ks)
    return _Parts(**found)


# ---------------------------------------------------------------- generating the loop


class _Module:
    """The generated module's text: imports, composed kernel functions, the loop."""

    def __init__(self) -> None:
        self.imports: dict[str, str] = {}
        self.defs: list[str] = []
        self.emitted: dict[tuple[str, str], str] = {}  # (template, children) -> its name

    def ref(self, target: str) -> str:
        """A local name for ``"module:attribute"``."""
        if target not in self.imports:
            module, _, attr = target.partition(":")
            if not module or not attr.isidentifier():
                raise ValueError(f"a kernel function must be 'module:attribute', got {target!r}")
            self.imports[target] = f"_k{len(self.imports)}_{attr}"
        return self.imports[target]

    def kernel(self, k: Kernel) -> SimpleNamespace:
        """Emit a kernel's functions (children first); their names by role function."""
        kids = {f"c{i}": self.kernel(c) for i, c in enumerate(k.children)}
        names: dict[str, str] = {}
        for fn, spec in k.functions.items():
            if "def {name}" in spec:
                key = (spec, repr(sorted((c, vars(ns)) for c, ns in kids.items())))
                if key not in self.emitted:  # the same template on the same children: once
                    label = "".join(ch if ch.isalnum() else "_" for ch in (k.label or "kernel"))
                    name = f"_g{len(self.defs)}_{label}_{fn}"
                    text = spec.strip("\n").format(name=name, **kids)
                    self.defs.append(_DECORATOR + "\n" + text)
                    self.emitted[key] = name
                names[fn] = self.emitted[key]
            else:
                names[fn] = self.ref(spec)
        return SimpleNamespace(**names)

    def text(self, loop: str) -> str:
        lines = [
            '"""Generated by rotorlab.sim.compiled: one closed loop. Do not edit."""',
            "import math",
            "import numpy as np",
            "from numba import njit",
            "from rotorlab.sim.compiled import NUMBA_CACHE as _CACHE",
            "from rotorlab.sim.part_kernels import record_rows as _record",
        ]
        for target, local in self.imports.items():
            module, _, attr = target.partition(":")
            lines.append(f"from {module} import {attr} as {local}")
        return "\n".join(lines) + "\n\n\n" + "\n\n\n".join([*self.defs, loop]) + "\n"


def _loop_source(parts: _Parts, bound: BoundLoop) -> str:
    """The module text of the compiled loop of ``parts`` (structure only, no values)."""
    mod = _Module()
    pm = mod.kernel(parts.model)
    integ = mod.kernel(parts.integrator)
    law = mod.kernel(parts.law)
    ref = mod.kernel(parts.reference)
    sens = [mod.kernel(k) for k in parts.sensors]
    acts = [mod.kernel(k) for k in parts.actuators]
    dists = [mod.kernel(k) for k in parts.disturbances]
    stops = [mod.kernel(k) for k in parts.stops]
    has_est = bound.has_estimate
    if has_est and not hasattr(law, "estimate"):
        raise InvalidOptionError("a law with estimate_of needs an 'estimate' kernel function")
    args = ["X", "U0", "K", "dt", "rec_every", "lo", "hi", "clips", "p_m", "p_i", "p_l", "S_l"]
    args += ["p_r", "S_r"]
    for j in range(len(sens)):
        args += [f"p_s{j}", f"S_s{j}", f"idx_s{j}", f"ratio_s{j}"]
    for j in range(len(acts)):
        args += [f"p_a{j}", f"S_a{j}"]
    for j in range(len(dists)):
        args += [f"p_d{j}", f"S_d{j}", f"idx_d{j}"]
    for j in range(len(stops)):
        args += [f"p_t{j}"]
    args += ["rec_x", "rec_y", "rec_yt", "rec_uc", "rec_u", "rec_r", "rec_d", "rec_e"]
    args += ["sat", "satv", "rev", "code", "k_end", "U_end", "E_end", "W"]
    L: list[str] = [_DECORATOR, f"def run_loop({', '.join(args)}):"]
    a = L.append
    a("    N = X.shape[0]")
    a("    n = X.shape[1]")
    a("    m = U0.shape[1]")
    a("    p = rec_yt.shape[2]")
    a("    nd = rec_d.shape[2]")
    a("    Up = U0.copy()")
    a("    Yt = np.empty((N, p))")
    a("    Y = np.empty((N, rec_y.shape[2]))")
    a("    R = np.empty((N, rec_r.shape[2]))")
    a("    Uc = np.empty((N, m))")
    a("    Ua = np.empty((N, m))")
    a("    D = np.zeros((N, nd))")
    a("    E = np.empty((N, rec_e.shape[2]))")
    a("    EV = np.empty(N, dtype=np.int64)")
    a("    HIT = np.zeros(N, dtype=np.bool_)")
    a("    alive = np.ones(N, dtype=np.bool_)")
    off = 0
    for j in range(len(sens)):
        a(f"    Yin_s{j} = np.empty((N, idx_s{j}.shape[0]))")
        a(f"    H_s{j} = np.empty((N, idx_s{j}.shape[0]))")
    for j in range(len(acts)):
        a(f"    A_a{j} = np.empty((N, m))")
    for j in range(len(dists)):
        a(f"    V_d{j} = np.empty((N, idx_d{j}.shape[0]))")
    a("    for i in range(N):")
    a("        code[i] = 0")
    a("        k_end[i] = K")
    a("    for k in range(K + 1):")
    a("        t = k * dt")
    if dists:
        a("        # 1. disturbances")
        a("        for i in range(N):")
        a("            for c in range(nd):")
        a("                D[i, c] = 0.0")
        for j, d in enumerate(dists):
            a(f"        {d.sample}(p_d{j}, S_d{j}, t, X, V_d{j})")
            a("        for i in range(N):")
            a(f"            for c in range(idx_d{j}.shape[0]):")
            a(f"                D[i, idx_d{j}[c]] += V_d{j}[i, c]")
    a("        # 2. true outputs with the previous applied input")
    a("        for i in range(N):")
    a(f"            {pm.h}(p_m, X[i], Up[i], Yt[i])")
    a("        # 3. sensors at their rates, held in between")
    if not sens:
        a("        for i in range(N):")
        a("            for c in range(p):")
        a("                Y[i, c] = Yt[i, c]")
    for j, s in enumerate(sens):
        a(f"        if k % ratio_s{j} == 0:")
        a("            for i in range(N):")
        a(f"                for c in range(idx_s{j}.shape[0]):")
        a(f"                    Yin_s{j}[i, c] = Yt[i, idx_s{j}[c]]")
        a(f"            {s.measure}(p_s{j}, S_s{j}, t, Yin_s{j}, H_s{j})")
        a("        for i in range(N):")
        a(f"            for c in range(idx_s{j}.shape[0]):")
        a(f"                Y[i, {off} + c] = H_s{j}[i, c]")
        off += len(bound.sensor_index[j])
    a("        # 4. reference")
    a("        for i in range(N):")
    a("            EV[i] = -1")
    a(f"        {ref.step}(p_r, S_r, t, X, R, EV)")
    a("        for i in range(N):")
    a("            rev[k, i] = EV[i]")
    a("        # 5. law")
    if has_est:
        a(f"        {law.estimate}(p_l, S_l, E)")
    a(f"        {law.step}(p_l, S_l, Y, R, Uc)")
    a("        # 6. actuators in order, then the input bounds")
    cur = "Uc"
    for j, act in enumerate(acts):
        a(f"        {act.apply}(p_a{j}, S_a{j}, {cur}, A_a{j}, dt)")
        cur = f"A_a{j}"
    a("        for i in range(N):")
    a("            for j in range(m):")
    a(f"                v = {cur}[i, j]")
    a("                c = min(max(v, lo[j]), hi[j]) if clips else v")
    a("                Ua[i, j] = c")
    a("                sat[k, i, j] = c != v")
    a("                satv[k, i, j] = v")
    a("        # record")
    a("        if k % rec_every == 0:")
    a("            kr = k // rec_every")
    for rec, src in (
        ("rec_x", "X"),
        ("rec_y", "Y"),
        ("rec_yt", "Yt"),
        ("rec_uc", "Uc"),
        ("rec_u", "Ua"),
        ("rec_r", "R"),
        ("rec_d", "D"),
        ("rec_e", "E"),
    ):
        a(f"            _record({rec}, kr, {src})")
    a("        # a non-finite command, then the stop conditions in order")
    for j, st in enumerate(stops):
        judged = "E" if getattr(bound.stops[j], "uses_estimate", False) else "Uc"
        a(f"        {st.check}(p_t{j}, t, X, {judged}, HIT)")
        a("        for i in range(N):")
        a("            if alive[i] and HIT[i] and code[i] == 0:")
        a(f"                code[i] = {10 + j}")
        a("                k_end[i] = k")
    a("        for i in range(N):")
    a("            if not alive[i]:")
    a("                continue")
    a("            bad = False")
    a("            for j in range(m):")
    a("                if not math.isfinite(Uc[i, j]):")
    a("                    bad = True")
    a("            if bad:")
    a("                code[i] = 1")
    a("                k_end[i] = k")
    a("            if code[i] != 0:")
    a("                alive[i] = False")
    a("                for j in range(m):")
    a("                    U_end[i, j] = Uc[i, j]")
    a("                for j in range(E_end.shape[1]):")
    a("                    E_end[i, j] = E[i, j]")
    a("        any_alive = False")
    a("        for i in range(N):")
    a("            if alive[i]:")
    a("                any_alive = True")
    a("        if not any_alive or k == K:")
    a("            break")
    a("        # 7. integrate one law period, the runs still going")
    a("        for i in range(N):")
    a("            if not alive[i]:")
    a("                continue")
    a("            xi = X[i]")
    a(f"            {integ.advance}(p_i, xi, Ua[i], D[i], W)")
    a("            finite = True")
    a("            for c in range(n):")
    a("                if not math.isfinite(xi[c]):")
    a("                    finite = False")
    a("            if not finite:")
    a("                code[i] = 3")
    a("                k_end[i] = k + 1")
    a("                alive[i] = False")
    a("        for i in range(N):")
    a("            for j in range(m):")
    a("                Up[i, j] = Ua[i, j]")
    return mod.text("\n".join(L))


def generated_source(bound: BoundLoop) -> str:
    """The text of the generated compiled loop of a bound loop (to read; raises if none)."""
    parts = _kernels(bound, _context(bound, None))
    if isinstance(parts, str):
        raise InvalidOptionError(f"this loop has no compiled form: {parts}")
    return _loop_source(parts, bound)


def compile_driver(kernel: Kernel, driver: str) -> Any:
    """A compiled function ``run_loop`` that drives one kernel outside the closed loop.

    ``driver`` is the source of ``def run_loop(...)`` (no decorator) that calls the
    kernel's role functions as ``{k.<role>}`` (e.g. ``{k.predict}(p, S, Y, U)``); the
    kernel's functions are composed and the module cached exactly like a closed loop
    (:func:`_load`: keyed by the text and rotorlab's sources, numba's disk cache), so the
    kernel's parameter values, which are arguments, never trigger a compile. Used by
    :func:`rotorlab.laws.replay.replay_estimator` (an estimator over recorded data).
    """
    mod = _Module()
    names = mod.kernel(kernel)
    loop = _DECORATOR + "\n" + driver.strip("\n").format(k=names)
    return _load(mod.text(loop))


# ---------------------------------------------------------------- the on-disk cache


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=d):
            return True
    except OSError:
        return False


def cache_directory() -> Path | None:
    """Where the generated loops and numba's cache of them live (None: in memory only).

    ``ROTORLAB_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/rotorlab`` (``~/.cache/rotorlab``).
    """
    env = os.environ.get("ROTORLAB_CACHE_DIR")
    if env:
        base = Path(env)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        base = Path(xdg) / "rotorlab"
    d = base / "loops"
    return d if _writable(d) else None


_CACHE_DIR = cache_directory()
#: numba's ``cache=`` for the kernels and the generated loops (False: no writable cache).
NUMBA_CACHE = _CACHE_DIR is not None or _writable(Path(__file__).resolve().parent / "__pycache__")
_LOCK = threading.Lock()
_LOADED: dict[str, Any] = {}
_FINGERPRINT: list[str] = []


def _fingerprint() -> str:
    """A hash of rotorlab's own sources (the kernels a generated loop imports)."""
    if not _FINGERPRINT:
        root = Path(__file__).resolve().parent.parent
        h = hashlib.sha256()
        for p in sorted(root.rglob("*.py")):
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
        import numba

        h.update(numba.__version__.encode())
        _FINGERPRINT.append(h.hexdigest()[:16])
    return _FINGERPRINT[0]


def _key(source: str) -> str:
    return hashlib.sha256((_fingerprint() + source).encode()).hexdigest()[:24]


def is_built(source: str) -> bool:
    """True when the loop of this generated text is compiled: in this process, or in the
    disk cache (numba's index of ``run_loop`` is there), so running it costs no compile."""
    key = _key(source)
    if key in _LOADED:
        return True
    if _CACHE_DIR is None:
        return False
    return any((_CACHE_DIR / "__pycache__").glob(f"rotorlab_loop_{key}.run_loop-*.nbi"))


def _load(source: str) -> Any:
    """The compiled ``run_loop`` of a generated module text (written once, then imported)."""
    key = _key(source)
    with _LOCK:
        fn = _LOADED.get(key)
        if fn is not None:
            return fn
        name = f"rotorlab_loop_{key}"
        directory = _CACHE_DIR or Path(tempfile.mkdtemp(prefix="rotorlab-loops-"))
        path = directory / f"{name}.py"
        if not path.exists():
            tmp = directory / f".{name}.{os.getpid()}.tmp"
            tmp.write_text(source)
            os.replace(tmp, path)  # atomic: concurrent workers see a whole file
        spec = importlib.util.spec_from_file_location(name, path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # numba's cache re-imports the module by name
        spec.loader.exec_module(module)
        _LOADED[key] = module.run_loop
        return module.run_loop


# ---------------------------------------------------------------- plan and run


@dataclass(frozen=True, eq=False)
class CompiledPlan:
    """A bound loop that the compiled loop runs: the kernels' labels, in loop order.

    ``source`` is the generated loop's text (it depends on the loop's structure only).
    The kernels built for the plan (with the generator given to :func:`compiled_plan`)
    are kept for the first run with that same generator; any other run builds them
    again, since a run updates their state in place.
    """

    labels: tuple[str, ...]
    built: bool = False
    source: str = ""
    _parts: Any = field(default=None, repr=False)
    _rng: Any = field(default=None, repr=False)
    _unused: list[bool] = field(default_factory=lambda: [True], repr=False)

    def describe(self) -> str:
        return "compiled loop of " + ", ".join(self.labels)

    def take_parts(self, rng: np.random.Generator | None) -> Any:
        """The kept kernels if they were built with ``rng`` and no run used them, else None."""
        with _LOCK:
            if self._parts is None or not self._unused[0] or rng is not self._rng:
                return None
            self._unused[0] = False
            return self._parts


def compiled_plan(bound: BoundLoop, rng: np.random.Generator | None = None) -> CompiledPlan | str:
    """The compiled plan of a bound loop, or a sentence saying why it cannot run compiled.

    ``built`` says whether the loop is already compiled (:func:`is_built`). With the
    run's generator ``rng`` the kernels built here are reused by the first run with it
    (:func:`run_compiled`), so a short run builds them once.
    """
    parts = _kernels(bound, _context(bound, rng))
    if isinstance(parts, str):
        return parts
    source = _loop_source(parts, bound)
    keep = rng is not None or not _needs_generator(parts)
    return CompiledPlan(
        tuple(k.label for k in parts.all()),
        is_built(source),
        source,
        parts if keep else None,
        rng,
    )


def _needs_generator(parts: _Parts) -> bool:
    """True when a kernel holds generators (the placeholder of binding must not run)."""
    from numba import typed

    def holds(k: Kernel) -> bool:
        if any(isinstance(d, typed.List) for d in k.data):
            return True
        return any(holds(c) for c in k.children)

    return any(holds(k) for k in parts.all())


#: Compiling a new loop costs about 10-60 s (numba, once; later runs and processes load
#: it from the disk cache in well under a second). With ``fast=None`` a loop that is not
#: built yet is compiled only when the NumPy loop is expected to take longer than this.
COMPILE_WORTH_S = 10.0


def numpy_estimate_s(bound: BoundLoop) -> float:
    """A rough estimate of the NumPy loop's wall time for a bound loop, in s.

    Per law step about 25 µs per part (law, reference, each sensor, actuator,
    disturbance, stop) plus 12 µs per right-hand side evaluation (4 per RK4 substep),
    times the number of runs (the NumPy loop vectorizes some parts over a batch, but
    per-run sensors, references and laws with Python loops go run by run). On the
    project's single runs it is low by a factor of 1-4 (laws with a model inside, like
    the nonlinear-prediction filter, cost more); for a batch it is an upper bound.
    """
    parts = 4 + len(bound.sensors or ()) + len(bound.actuators)
    parts += len(bound.disturbances) + len(bound.stops)
    dt_int = getattr(bound.integrator, "dt", bound.dt)
    sub = max(1, int(np.ceil(bound.dt / dt_int - 1e-9)))
    per_step = 25e-6 * parts + 12e-6 * 4 * sub
    return float(bound.n_steps * per_step * bound.n_runs)


def run_compiled(bound: BoundLoop, rng: np.random.Generator | None = None) -> SimResult:
    """Run a bound loop in the compiled loop and build the NumPy loop's SimResult.

    Parameters
    ----------
    bound : BoundLoop
        From :func:`rotorlab.sim.bind` with a compiled plan (``bound.compiled``).
    rng : numpy.random.Generator, optional
        Required when a sensor or a disturbance is random; the kernels draw from it in
        the NumPy loop's order.

    Returns
    -------
    SimResult
        Equal to :func:`rotorlab.sim.run_numpy` of the same bound loop to round-off.
    """
    if bound.compiled is None:
        raise InvalidOptionError(
            f"this bound loop has no compiled plan ({bound.compiled_note or 'fast=False'}); "
            "run it with rotorlab.sim.run_numpy or rotorlab.sim.run."
        )
    bound.require_rng(rng)
    ctx = _context(bound, rng)
    plan = bound.compiled
    parts = plan.take_parts(rng)
    if parts is None:
        parts = _kernels(bound, ctx)
    if isinstance(parts, str):  # a part changed its mind with the real generator
        raise InvalidOptionError(f"the compiled loop cannot run this loop: {parts}")
    run_loop = _load(plan.source or _loop_source(parts, bound))
    out = _call(run_loop, bound, parts, ctx)
    return _result(bound, parts, out)


def _call(run_loop: Any, bound: BoundLoop, parts: _Parts, ctx: KernelContext) -> dict[str, Any]:
    nm = bound.names
    N, K, Kr = bound.n_runs, bound.n_steps, bound.n_records
    n, m = len(nm.states), len(nm.inputs)
    X = np.array(ctx.x0, dtype=float, order="C")
    rec = {
        "x": np.empty((Kr, N, n)),
        "y": np.empty((Kr, N, len(nm.measurements))),
        "y_true": np.empty((Kr, N, len(nm.outputs))),
        "u_cmd": np.empty((Kr, N, m)),
        "u": np.empty((Kr, N, m)),
        "r": np.empty((Kr, N, len(nm.references))),
        "d": np.zeros((Kr, N, len(nm.disturbances))),
        "estimates": np.empty((Kr, N, len(nm.estimate_names) if bound.has_estimate else 0)),
    }
    out = {
        "sat": np.zeros((K + 1, N, m), dtype=np.bool_),
        "satv": np.zeros((K + 1, N, m)),
        "rev": np.full((K + 1, N), -1, dtype=np.int64),
        "code": np.zeros(N, dtype=np.int64),
        "k_end": np.zeros(N, dtype=np.int64),
        "U_end": np.zeros((N, m)),
        "E_end": np.zeros((N, rec["estimates"].shape[2])),
    }
    args: list[Any] = [
        X,
        np.array(ctx.u0, dtype=float, order="C"),
        K,
        float(bound.dt),
        int(bound.record_every),
        np.array(bound.lower, dtype=float),
        np.array(bound.upper, dtype=float),
        bool(bound.clips),
        parts.model.full_data(),
        parts.integrator.full_data(),
        parts.law.full_data(),
        parts.law.state.copy(),
        parts.reference.full_data(),
        parts.reference.state.copy(),
    ]
    for k, idx, ratio in zip(parts.sensors, bound.sensor_index, bound.sensor_ratio, strict=True):
        args += [k.full_data(), k.state.copy(), np.array(idx, dtype=np.int64), int(ratio)]
    for k in parts.actuators:
        args += [k.full_data(), k.state.copy()]
    for k, idx in zip(parts.disturbances, bound.disturbance_index, strict=True):
        args += [k.full_data(), k.state.copy(), np.array(idx, dtype=np.int64)]
    for k in parts.stops:
        args += [k.full_data()]
    args += [rec["x"], rec["y"], rec["y_true"], rec["u_cmd"], rec["u"], rec["r"], rec["d"]]
    args += [rec["estimates"]]
    args += [out["sat"], out["satv"], out["rev"], out["code"], out["k_end"]]
    args += [out["U_end"], out["E_end"], np.empty((5, n))]
    run_loop(*args)
    out["x_end"] = X
    out["records"] = rec
    return out


def _result(bound: BoundLoop, parts: _Parts, out: dict[str, Any]) -> SimResult:
    rec = out["records"]
    batch = bound.is_batch
    recs: dict[str, np.ndarray | None] = {}
    for key, a in rec.items():
        recs[key] = a if batch else a[:, 0]
    if not bound.has_estimate:
        recs["estimates"] = None
    outcomes, lengths, events = _endings(bound, parts, out)
    return assemble_result(bound, recs, outcomes, lengths, events, backend="compiled")


def _endings(
    bound: BoundLoop, parts: _Parts, out: dict[str, Any]
) -> tuple[list[Outcome | None], list[int], list[Event]]:
    """Outcomes, recorded lengths and events, in the NumPy loop's order.

    Per law step k: divergence found after the previous integration (phase 0), the
    reference's events (1), saturation onsets (2), ends at t_k (3).
    """
    N, dt, batch = bound.n_runs, bound.dt, bound.is_batch
    codes, k_ends = out["code"], out["k_end"]
    lasts = np.where(codes == 3, k_ends - 1, k_ends)
    keyed: list[tuple[int, int, int, int, Event]] = []
    event_of = parts.reference.info.get("event")
    if event_of is not None:
        for k, i in np.argwhere(out["rev"] >= 0):
            run = int(i) if batch else None
            ev = event_of(int(out["rev"][k, i]), k * dt, run)
            if ev.run is None or k <= lasts[i]:  # as the NumPy loop: no events of ended runs
                keyed.append((int(k), 1, int(i), 0, ev))
    if bound.clips:
        sat = out["sat"]
        onset = sat.copy()
        onset[1:] &= ~sat[:-1]
        inputs = bound.names.inputs
        for k, i, j in np.argwhere(onset):
            if k <= lasts[i]:
                v = float(out["satv"][k, i, j])
                run = int(i) if batch else None
                ev = saturation_event(v, int(j), bound.lower, bound.upper, inputs, k * dt, run)
                keyed.append((int(k), 2, int(i), int(j), ev))
    outcomes: list[Outcome | None] = [None] * N
    lengths = [bound.n_records] * N
    X, U, E = out["x_end"], out["U_end"], out["E_end"]
    for i in range(N):
        code, k_end = int(codes[i]), int(k_ends[i])
        if code == 0:
            continue
        t = k_end * dt
        row = i if batch else None
        x_at = X if batch else X[0]
        u_at = U if batch else U[0]
        if code == 1:
            status = "diverged"
            why = f"law produced a non-finite command (NaN or inf) at t = {t:g} s"
            phase = 3
        elif code == 3:
            status, why, phase = "diverged", bound.nonfinite.reason(t, x_at, u_at, row), 0
        else:
            c = bound.stops[code - 10]
            judged = (E if batch else E[0]) if getattr(c, "uses_estimate", False) else u_at
            status, why, phase = c.status, c.reason(t, x_at, judged, row), 3
        outcomes[i] = Outcome(status, why, t)
        lengths[i] = int(lasts[i]) // bound.record_every + 1
        keyed.append((k_end, phase, i, 0, Event(t, status, why, row)))
    keyed.sort(key=lambda e: e[:4])
    return outcomes, lengths, [e[4] for e in keyed]
