"""ANSI C89 code generation for the runtime laws, checked against the Python laws.

``generate_c(law, name, scalar=..., out_dir=...)`` writes ``<name>.h``, ``<name>.c``, a
``Makefile`` and ``test_<name>.c``; the law's type picks its emitter in a registry
(:mod:`rotorlab.codegen.registry`, emitters in :mod:`rotorlab.codegen.emitters`, model
right-hand sides in :mod:`rotorlab.codegen.models`); :mod:`rotorlab.codegen.harness`
records the Python law, compiles the test program and parses its ``N passed, N failed``
line; :class:`CompiledLaw` loads a compiled law with ctypes for software in the loop.
"""

from rotorlab.codegen.generator import GeneratedC, generate_c, generate_sources, safe_output
from rotorlab.codegen.harness import Recording, TestRun, build, excitation, record, run
from rotorlab.codegen.models import register_model_emitter, registered_models
from rotorlab.codegen.names import c_identifier, c_identifiers, comment_text, law_prefix
from rotorlab.codegen.quaternion import QuaternionHelpers
from rotorlab.codegen.registry import register_emitter, registered_kinds
from rotorlab.codegen.sil import CompiledLaw

__all__ = [
    "CompiledLaw",
    "GeneratedC",
    "QuaternionHelpers",
    "Recording",
    "TestRun",
    "build",
    "c_identifier",
    "c_identifiers",
    "comment_text",
    "excitation",
    "generate_c",
    "generate_sources",
    "law_prefix",
    "record",
    "register_emitter",
    "register_model_emitter",
    "registered_kinds",
    "registered_models",
    "run",
    "safe_output",
]
