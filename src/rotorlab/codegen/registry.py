"""The registry of C emitters: one emitter class per law type, found through the law's MRO.

An emitter owns everything the generator needs to know about one kind of law: the sizes
and names of ``y``, ``r`` and ``u``, the safe output held before the first valid step,
a one-line description, the C of its step and the default excitation of its test
vectors. The generic generator (:mod:`rotorlab.codegen.generator`) asks the registry for
the emitter of a law and never names a law type itself::

    @register_emitter(MyLaw)
    class MyLawEmitter(ControllerEmitter):
        def controller(self, unit, c, measured): ...

Roles (base classes):

- :class:`Emitter`: a law generated on its own (filters such as the median filter);
- :class:`ControllerEmitter`: a controller, also usable inside an
  :class:`~rotorlab.laws.OutputFeedback` (it emits a ``<P>_<c>step`` function and returns
  the C statement that calls it);
- :class:`EstimatorEmitter`: an estimator, on its own or inside an OutputFeedback (it
  emits ``estimate`` and ``advance`` halves, :class:`EstimatorCode`);
- :class:`ActuatorEmitter`: the memoryless ``saturate`` of an actuator, for
  ``OutputFeedback.applied`` (never generated on its own).

Why a dict keyed by type and not :func:`functools.singledispatch`: an emitter is
several answers about one law (sizes, names, safe output, code, excitation, role), so
the unit of registration is a class, not one function; singledispatch would need one
dispatcher per question, each registered separately for every law type. A dict of
classes keeps one place per law type, gives the role of each kind (which kinds can be a
controller, an estimator, an applied map) for the error messages, and looks up
subclasses through the MRO exactly as singledispatch does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import numpy as np

from rotorlab.codegen.stimuli import closed_loop_state_feedback
from rotorlab.codegen.unit import Unit
from rotorlab.errors import InvalidOptionError

__all__ = [
    "ActuatorEmitter",
    "ControllerEmitter",
    "Emitter",
    "EstimatorCode",
    "EstimatorEmitter",
    "StepCode",
    "emitter_for",
    "find_emitter",
    "register_emitter",
    "registered_kinds",
]

_EMITTERS: dict[type, type[Emitter]] = {}

E = TypeVar("E", bound="type[Emitter]")


@dataclass(frozen=True)
class StepCode:
    """The public step of a generated law (after the input check).

    Attributes
    ----------
    body : list of str
        Statements (``s``, ``y``, ``r``, ``u`` and the int ``i`` are in scope; a fault
        calls ``<P>_fail(s, u, code)`` and returns).
    locals : list of str
        Declarations of the step's locals (unused ones are dropped).
    estimate : list of str or None
        Body of ``void <P>_estimate(const <P>_state *s, <P>_scalar *xhat)``: the estimate
        held in the state (what the Python law's ``estimate_of`` returns), or None.
    nestimate : int
        Size of that estimate.
    """

    body: list[str]
    locals: list[str] = field(default_factory=list)
    estimate: list[str] | None = None
    nestimate: int = 0


@dataclass(frozen=True)
class EstimatorCode:
    """What an estimator emitter wrote: C statements to call its two halves.

    Attributes
    ----------
    estimate : str
        Statement computing the estimate used at time k into ``{xhat}`` from ``{y}`` (and
        ``{u}``, the applied command, for a stand-alone estimator; a null pointer inside an
        OutputFeedback, which refuses estimators whose estimate needs u).
    advance : str
        Statement advancing the state to k + 1 with ``{y}`` and the applied ``{u}``.
    held : list of str
        Statements writing the estimate held in the state (``estimate_of``) into ``out``
        from the const state ``s`` (``i`` is in scope).
    nheld : int
        Size of that estimate.
    gain : str or None
        Expression, non-zero on a numerical fault (fault 2, state unchanged), evaluated
        first in the step (the time-varying Kalman gain); None if the estimator cannot fail.
    estimate_mutates : bool
        True if ``estimate`` writes the state (a controller that faults afterwards must
        restore it).
    uses_command : bool
        False if ``advance`` ignores ``{u}`` (the applied command is then not computed).
    """

    estimate: str
    advance: str
    held: list[str]
    nheld: int
    gain: str | None = None
    estimate_mutates: bool = False
    uses_command: bool = True


class Emitter:
    """C for one law object; subclass per law type and register with :func:`register_emitter`.

    ``self.law`` is the law. Subclasses implement :meth:`sizes`, :meth:`signals`,
    :meth:`safe_output` and :meth:`step`, and may refine the rest.
    """

    kind: ClassVar[str] = "law"
    top_level: ClassVar[bool] = True  # may be generated on its own
    product: ClassVar[str] = "law"  # what generate_sources writes ("law" or "quaternion")

    def __init__(self, law: Any) -> None:
        self.law = law

    def sizes(self) -> tuple[int, int, int]:
        """(ny, nr, nu) of the generated step."""
        raise NotImplementedError

    def signals(self) -> tuple[list[str], list[str], list[str]]:
        """Names of y, r and u."""
        raise NotImplementedError

    def safe_output(self) -> np.ndarray:
        """The output held before the first valid step."""
        raise NotImplementedError

    def describe(self) -> str:
        """One line for the header comment."""
        return type(self.law).__name__

    def step(self, unit: Unit) -> StepCode:
        """Emit the law's functions into ``unit`` and return the public step."""
        raise NotImplementedError

    def input_checks(self, unit: Unit) -> list[str]:
        """Extra C statements of ``<P>_inputs_ok`` (``return 0;`` on an invalid input)."""
        return []

    def input_fault(self, y: np.ndarray, r: np.ndarray) -> bool:
        """The Python mirror of :meth:`input_checks` for finite inputs (default: none)."""
        return False

    def excitation(
        self, steps: int, rng: np.random.Generator, plant: Any
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Default test inputs (Y, R), or None for random levels (the harness's default)."""
        return None

    def sources(self, prefix: str, scalar: str) -> tuple[str, str] | None:
        """(header, source) written by the emitter itself, or None for the law layout."""
        return None


class ControllerEmitter(Emitter):
    """A controller ``(x, r) -> u``; usable on its own and inside an OutputFeedback."""

    kind: ClassVar[str] = "controller"
    fault_code: ClassVar[int | None] = None  # a step that refuses its inputs (MPC target: 3)
    top_prefix: ClassVar[str] = "c_"  # name prefix when generated on its own

    def controller(self, unit: Unit, c: str, measured: bool) -> str:
        """Emit ``<P>_<c>...`` functions; return the C statement calling the controller.

        The statement has the fields ``{x}`` (state or estimate), ``{r}``, ``{u}`` (the
        command written), ``{y}`` (the measurement, for integrators of measured outputs
        when ``measured``) and, if :attr:`fault_code` is set, ``{fail}`` (statements
        that report the fault and return; the state must be untouched by then).
        """
        raise NotImplementedError

    def sizes(self) -> tuple[int, int, int]:
        return self.law.nin, self.law.nref, self.law.nout

    def step(self, unit: Unit) -> StepCode:
        call = self.controller(unit, self.top_prefix, False)
        fail = f"{unit.P}_fail(s, u, {self.fault_code}); return;"
        return StepCode([call.format(x="y", r="r", u="u", y="y", fail=fail)])

    def excitation(
        self, steps: int, rng: np.random.Generator, plant: Any
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """In closed loop with a discrete ``plant`` (``y = x``) when one is given."""
        if plant is None:
            return None
        return closed_loop_state_feedback(self.law, plant, steps, rng)


class EstimatorEmitter(Emitter):
    """An estimator ``(y, u) -> x̂``; on its own ``r`` is the applied command, ``u`` x̂."""

    kind: ClassVar[str] = "estimator"

    def estimator(self, unit: Unit, e: str) -> EstimatorCode:
        """Emit ``<P>_<e>...`` functions and state fields ``<e>...``."""
        raise NotImplementedError

    def linear_model(self) -> Any:
        """The estimator's discrete linear model (a StateSpace), or None without one."""
        return None

    def sizes(self) -> tuple[int, int, int]:
        return self.law.noutputs, self.law.ninputs, self.law.nstates

    def safe_output(self) -> np.ndarray:
        """The initial estimate (the first ``nstates`` entries of ``estimate_of(init())``)."""
        x = np.asarray(self.law.estimate_of(self.law.init()), dtype=float)
        return x[: self.law.nstates].copy()

    def step(self, unit: Unit) -> StepCode:
        est = self.estimator(unit, "e_")
        body = []
        if est.gain is not None:
            body.append(f"if ({est.gain}) {{ {unit.P}_fail(s, u, 2); return; }}")
        body.append(est.estimate.format(y="y", u="r", xhat="u"))
        body.append(est.advance.format(y="y", u="r"))
        return StepCode(body, estimate=est.held, nestimate=est.nheld)


class ActuatorEmitter(Emitter):
    """The memoryless ``saturate(u) -> u_applied`` of an actuator (``OutputFeedback.applied``)."""

    kind: ClassVar[str] = "applied command"
    top_level: ClassVar[bool] = False

    def applied(self, unit: Unit, a: str, m: int) -> str:
        """Emit ``<P>_<a>...``; return the statement writing ``{ua}`` from ``{u}`` (m entries)."""
        raise NotImplementedError

    def describe(self) -> str:
        return type(self.law).__name__


def register_emitter(*law_types: type) -> Callable[[E], E]:
    """Class decorator: the decorated Emitter subclass generates C for ``law_types``."""

    def deco(cls: E) -> E:
        if not (isinstance(cls, type) and issubclass(cls, Emitter)):
            raise TypeError(f"register_emitter decorates Emitter subclasses, got {cls!r}.")
        for t in law_types:
            if t in _EMITTERS and _EMITTERS[t] is not cls:
                raise ValueError(f"{t.__name__} already has the C emitter {_EMITTERS[t].__name__}.")
            _EMITTERS[t] = cls
        return cls

    return deco


def registered_kinds(role: type[Emitter] = Emitter) -> tuple[str, ...]:
    """Names of the law types with an emitter of ``role`` (sorted); top-level ones for Emitter."""
    names = {
        t.__name__
        for t, cls in _EMITTERS.items()
        if issubclass(cls, role) and (role is not Emitter or cls.top_level)
    }
    return tuple(sorted(names))


def find_emitter(obj: Any) -> Emitter | None:
    """The emitter of ``obj`` (the first registered type of its MRO), or None."""
    for t in type(obj).__mro__:
        cls = _EMITTERS.get(t)
        if cls is not None:
            return cls(obj)
    return None


def emitter_for(obj: Any, role: type[Emitter] = Emitter, what: str = "") -> Emitter:
    """The emitter of ``obj`` in ``role``; InvalidOptionError listing the registered kinds.

    ``what`` names the place of ``obj`` in a composition for the message (e.g. "the
    estimator of an OutputFeedback").
    """
    em = find_emitter(obj)
    ok = em is not None and isinstance(em, role) and (role is not Emitter or em.top_level)
    if not ok:
        where = f" as {what}" if what else ""
        kinds = ", ".join(registered_kinds(role))
        label = "registered kinds" if role is Emitter else f"registered {role.kind} kinds"
        why = (
            "no C emitter is registered for it"
            if em is None
            else f"its C emitter is {type(em).kind} code, not {role.kind} code"
        )
        raise InvalidOptionError(
            f"cannot generate C for {type(obj).__name__}{where}: {why}; {label}: {kinds} "
            "(add one with rotorlab.codegen.register_emitter)."
        )
    assert em is not None
    return em
