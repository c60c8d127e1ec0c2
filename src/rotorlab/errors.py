"""Exceptions raised by rotorlab.

Every class subclasses a builtin (``ValueError`` or ``TypeError``) so callers that
catch the builtin keep working, and :class:`RotorlabError` so callers can catch
everything the toolkit raises on purpose. Messages say what was wrong and what to do.
"""

from __future__ import annotations

__all__ = [
    "ArgumentTypeError",
    "CapabilityError",
    "DimensionError",
    "DomainError",
    "InfeasibleGammaError",
    "InvalidNamesError",
    "InvalidOptionError",
    "InvalidTimeStepError",
    "InvalidWeightError",
    "NoEquilibriumError",
    "NonFiniteError",
    "NotDetectableError",
    "NotStabilizableError",
    "ParameterError",
    "PolePlacementError",
    "RankDeficientTrackingError",
    "RiccatiError",
    "RotorlabError",
]


class RotorlabError(Exception):
    """Base class of every error rotorlab raises deliberately."""


class DimensionError(RotorlabError, ValueError):
    """Arrays whose shapes do not agree (e.g. B has 3 rows but A is 4 x 4)."""


class NonFiniteError(RotorlabError, ValueError):
    """An array holds NaN or infinity where finite numbers are required."""


class InvalidTimeStepError(RotorlabError, ValueError):
    """A sample time that is not None (continuous) or a positive finite number."""


class InvalidNamesError(RotorlabError, ValueError):
    """Signal names that are duplicated, of the wrong count, or unknown."""


class InvalidOptionError(RotorlabError, ValueError):
    """An option (method name, form, ...) outside the documented choices."""


class DomainError(RotorlabError, ValueError):
    """A routine applied to the wrong kind of system (e.g. discretizing a discrete one)."""


class InfeasibleGammaError(RotorlabError, ValueError):
    """An H-infinity level gamma below what any controller of the requested kind achieves;
    the message gives the smallest achievable gamma found by the gamma-iteration."""


class InvalidWeightError(RotorlabError, ValueError):
    """A weight or covariance that is not symmetric, not semidefinite, or singular."""


class NotStabilizableError(RotorlabError, ValueError):
    """(A, B) has an unstable mode that no input can move."""


class NotDetectableError(RotorlabError, ValueError):
    """(C, A) (or (Q^1/2, A) in LQR) has an unstable mode no output sees."""


class RankDeficientTrackingError(RotorlabError, ValueError):
    """The static gain from inputs to the tracked outputs is rank deficient."""


class RiccatiError(RotorlabError, ValueError):
    """The Riccati solver failed or returned a solution that does not check out.

    Raised after the weights, stabilizability and detectability checks passed, so the
    cause is numerical (an ill-conditioned problem): the message gives the residual.
    """


class PolePlacementError(RotorlabError, ValueError):
    """Requested poles cannot be placed (multiplicity, uncontrollable mode, ...)."""


class ParameterError(RotorlabError, ValueError):
    """A physical parameter that is out of range, of the wrong type, or unknown."""


class NoEquilibriumError(RotorlabError, ValueError):
    """Trim found no operating point with a small enough residual."""


class CapabilityError(RotorlabError, ValueError):
    """A scenario or law lacks a capability asked for (a campaign, generated C); the
    message says why and what to use instead."""


class ArgumentTypeError(ParameterError, TypeError):
    """An argument of the wrong Python type (e.g. a list where a StateSpace is needed).

    A :class:`ParameterError` (so a RotorlabError) that is also a
    ``TypeError``, so callers catching the builtin keep working.
    """
