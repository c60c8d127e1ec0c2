"""rotorlab: model, design, simulate and generate C for quadcopters and lab rigs.

Stages are subpackages (the table in README.md; conventions in docs/conventions.md):
``rotorlab.linear``, ``rotorlab.design``, ``rotorlab.laws``, ``rotorlab.rotation``,
``rotorlab.models``, ``rotorlab.modeling``, ``rotorlab.planning``, ``rotorlab.sim``,
``rotorlab.metrics``, ``rotorlab.campaign``, ``rotorlab.codegen``, ``rotorlab.report``,
``rotorlab.scenarios``.
Importing ``rotorlab`` loads nothing heavy and has no side effects.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
