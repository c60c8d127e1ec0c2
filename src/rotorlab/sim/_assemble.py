"""From a run's records to its :class:`~rotorlab.sim.SimResult` (both backends, private).

The NumPy loop (:func:`rotorlab.sim.loop.run_numpy`) and the compiled loop
(:func:`rotorlab.sim.compiled.run_compiled`) record the same arrays and end runs the same
way; this module turns those records into the result: NaN tails after a run's end, the
overall outcome of a batch, and the saturation-onset events, worded alike on both paths.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from rotorlab.sim.result import Event, Outcome, SimResult

if TYPE_CHECKING:
    from rotorlab.sim.bind import BoundLoop

__all__ = ["assemble_result", "saturation_event"]


def assemble_result(
    bound: BoundLoop,
    recs: dict[str, np.ndarray | None],
    outcomes: list[Outcome | None],
    lengths: list[int],
    events: list[Event],
    backend: str = "numpy",
) -> SimResult:
    """NaN tails of ended runs, the overall outcome, and the SimResult.

    ``recs`` maps the SimResult array fields to their records (``n_records`` samples;
    written in place for the NaN tails); ``outcomes[i]`` is None for a run that reached
    ``t_final``, and ``lengths[i]`` the number of samples run ``i`` recorded.
    """
    batch, T, N = bound.is_batch, bound.t_final, len(outcomes)
    Kr = bound.n_records
    for i in range(N):
        if batch and lengths[i] < Kr:  # samples after a run ended are NaN
            for a in recs.values():
                if a is not None:
                    a[lengths[i] :, i] = np.nan
        if outcomes[i] is None:
            outcomes[i] = Outcome("completed", f"reached t_final = {T:g} s", T)
            lengths[i] = Kr
    outs = tuple(o for o in outcomes if o is not None)
    overall = _overall(outs, T) if batch else outs[0]
    cut = max(lengths)
    arrays: dict[str, Any] = {k: (None if v is None else v[:cut]) for k, v in recs.items()}
    return SimResult(
        t=bound.record_times[:cut],
        **arrays,
        **bound.names.as_dict(),
        events=tuple(events),
        outcome=overall,
        outcomes=outs if batch else (),
        lengths=tuple(lengths) if batch else (),
        backend=backend,
        backend_note="" if backend == "compiled" else bound.compiled_note,
    )


def _overall(outs: tuple[Outcome, ...], T: float) -> Outcome:
    """The outcome of a batch: completed, or the first run that did not complete."""
    N = len(outs)
    n_bad = sum(o.status != "completed" for o in outs)
    if n_bad == 0:
        return Outcome("completed", f"all {N} runs reached t_final = {T:g} s", T)
    first = min((o for o in outs if o.status != "completed"), key=lambda o: o.t)
    status = "diverged" if any(o.status == "diverged" for o in outs) else "stopped"
    return Outcome(status, f"{n_bad} of {N} runs did not complete; first: {first.reason}", first.t)


def saturation_event(
    v: float,
    j: int,
    lo: np.ndarray,
    hi: np.ndarray,
    inputs: tuple[str, ...],
    t: float,
    run: int | None,
) -> Event:
    """The event of input ``j`` (command ``v``) starting to saturate at time ``t``."""
    side = "upper" if v > hi[j] else "lower"
    bound = hi[j] if side == "upper" else lo[j]
    return Event(
        t,
        "saturation onset",
        f"input {inputs[j]!r} = {v:.6g} clipped to its {side} bound {bound:g}",
        run,
    )
