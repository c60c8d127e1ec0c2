"""Software in the loop: a compiled generated law behind the Python law protocol.

``CompiledLaw(law, name, build_dir=...)`` generates the C of ``law``, compiles it into a
shared library with the C89 flags and loads it with :mod:`ctypes`. It has the same
``init() -> s`` / ``step(s, y, r) -> (u, s')`` protocol (and ``nin``, ``nref``,
``nout``) as the Python law, so :func:`rotorlab.sim.simulate` runs it in place of the
Python law. The state is a copy of the C state struct (a ctypes buffer): ``step``
copies it before calling ``<name>_step``, so, like the Python law, it is pure. A law
with an estimator also has ``estimate_of`` (the generated ``<name>_estimate``), so
simulate records its estimates as it does for the Python law. Single runs only (no batch
axis).
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.codegen.generator import GeneratedC, generate_sources
from rotorlab.codegen.harness import CFLAGS
from rotorlab.errors import DimensionError, InvalidOptionError
from rotorlab.sim.bind import estimate_names_of

__all__ = ["CompiledLaw"]


class CompiledLaw:
    """A generated, compiled law callable from Python (software in the loop).

    Parameters
    ----------
    law : runtime law
        Anything :func:`rotorlab.codegen.generate_c` accepts except QuaternionHelpers.
    name : str
        C prefix of the generated code.
    build_dir : path
        Where the sources and ``lib<name>.so`` are written.
    scalar : {"double", "float"}
    cc : str
        C compiler (default gcc).

    Attributes
    ----------
    generated : GeneratedC
    library : Path
    state_size : int
        ``sizeof(<name>_state)`` in bytes.
    """

    def __init__(
        self,
        law: Any,
        name: str = "law",
        *,
        build_dir: str | Path,
        scalar: str = "double",
        cc: str = "gcc",
    ) -> None:
        if shutil.which(cc) is None:
            raise FileNotFoundError(f"C compiler {cc!r} not found; install it or pass cc=...")
        gen = generate_sources(law, name, scalar=scalar, out_dir=build_dir)
        if gen.kind != "law":
            raise InvalidOptionError("CompiledLaw needs a law with init/step, not helpers.")
        P = gen.prefix
        # a law with an estimator exports <P>_estimate (what the Python law's estimate_of
        # returns), so simulate records estimates as it does for the Python law
        n_est = gen.nestimate
        glue = gen.directory / f"sil_{P}.c"
        glue.write_text(
            f'#include "{P}.h"\n'
            f"/** sizeof the state struct (for the Python side). */\n"
            f"unsigned long {P}_sil_state_size(void);\n"
            f"unsigned long {P}_sil_state_size(void)\n"
            f"{{ return (unsigned long)sizeof({P}_state); }}\n"
            f"/** The fault flag of a state. */\n"
            f"int {P}_sil_fault(const {P}_state *s);\n"
            f"int {P}_sil_fault(const {P}_state *s) {{ return s->fault; }}\n",
            encoding="ascii",
        )
        lib = gen.directory / f"lib{P}_sil.so"
        cmd = [cc, *CFLAGS, "-fPIC", "-shared", "-o", str(lib), str(gen.source), str(glue), "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if res.returncode != 0:
            raise RuntimeError(f"compilation failed ({' '.join(cmd)}):\n{res.stderr}")
        self.generated: GeneratedC = gen
        self.library = lib
        self._dll = ctypes.CDLL(str(lib))
        self._dtype = np.float64 if scalar == "double" else np.float32
        self._init = getattr(self._dll, f"{P}_init")
        self._init.argtypes = [ctypes.c_void_p]
        self._init.restype = None
        self._step = getattr(self._dll, f"{P}_step")
        self._step.argtypes = [ctypes.c_void_p] * 4
        self._step.restype = None
        size = getattr(self._dll, f"{P}_sil_state_size")
        size.restype = ctypes.c_ulong
        self.state_size = int(size())
        self._fault = getattr(self._dll, f"{P}_sil_fault")
        self._fault.argtypes = [ctypes.c_void_p]
        self._fault.restype = ctypes.c_int
        self._r0 = np.zeros(max(gen.nr, 1), dtype=self._dtype)
        if n_est:
            self._n_est = n_est
            self._estimate = getattr(self._dll, f"{P}_estimate")
            self._estimate.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
            self._estimate.restype = None
            # an instance attribute: simulate records estimates of laws that have one
            self.estimate_of = self._estimate_of
            # named as the Python law's (a stop condition on the estimate finds them)
            self.estimate_names = estimate_names_of(law)
        self.references = tuple(getattr(law, "references", ()) or ())

    @property
    def nin(self) -> int:
        """Size of ``y``."""
        return self.generated.ny

    @property
    def nref(self) -> int:
        """Size of ``r``."""
        return self.generated.nr

    @property
    def nout(self) -> int:
        """Size of ``u``."""
        return self.generated.nu

    def init(self) -> ctypes.Array[ctypes.c_char]:
        """A fresh C state, set by ``<name>_init``."""
        s = ctypes.create_string_buffer(self.state_size)
        self._init(ctypes.addressof(s))
        return s

    def _estimate_of(self, state: ctypes.Array[ctypes.c_char]) -> np.ndarray:
        """The state estimate held in ``state`` (laws with an estimator only)."""
        out = np.empty(self._n_est, dtype=self._dtype)
        self._estimate(ctypes.addressof(state), out.ctypes.data)
        return out.astype(np.float64, copy=False)

    def fault(self, state: ctypes.Array[ctypes.c_char]) -> int:
        """The fault flag of ``state`` (0 valid, 1 invalid input, 2 numerical fault)."""
        return int(self._fault(ctypes.addressof(state)))

    def step(
        self, state: ctypes.Array[ctypes.c_char], y: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, ctypes.Array[ctypes.c_char]]:
        """One C step on a copy of ``state``: ``(u, state')``."""
        ya = np.ascontiguousarray(y, dtype=self._dtype)
        if ya.shape != (self.nin,):
            raise DimensionError(
                f"CompiledLaw runs single runs: y must have shape ({self.nin},), got {ya.shape}."
            )
        ra = self._r0 if self.nref == 0 else np.ascontiguousarray(r, dtype=self._dtype)
        if ra.shape != (max(self.nref, 1),):
            raise DimensionError(f"r must have shape ({self.nref},), got {ra.shape}.")
        new = ctypes.create_string_buffer(state.raw, self.state_size)
        u = np.empty(self.nout, dtype=self._dtype)
        self._step(ctypes.addressof(new), ya.ctypes.data, ra.ctypes.data, u.ctypes.data)
        return u.astype(np.float64, copy=False), new
