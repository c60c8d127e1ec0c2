"""The identification workflow of ``rotorlab identify``: logs in, parameters and a report out.

:func:`identify` fits a rig's free parameters to training logs
(:func:`rotorlab.ident.estimate`, 002's high-pass prefilter by default) and compares the
result on validation logs; :func:`write_identification` writes what the command
promises under a directory::

    identified.toml        the rig's parameters, identified ones with standard errors
    report.json            parameters, intervals, correlations, fit % per log and output
    report.txt             the same as text
    fit_training.png       measured vs simulated per training log, fit % in the legend
    fit_validation.png     the same on the validation logs (when given)
    residuals.png          residual autocorrelation (training)
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rotorlab.errors import ParameterError
from rotorlab.ident.greybox import RigGreyBox
from rotorlab.ident.logs import ExperimentLog, read_log
from rotorlab.ident.pem import Estimate, estimate, initial_state_fit
from rotorlab.ident.preprocess import highpass_002
from rotorlab.ident.rigs import params_toml, rig
from rotorlab.ident.validation import Comparison, compare

__all__ = ["Identification", "identify", "read_noise", "read_rig_logs", "write_identification"]


_METHOD = {
    "simulation": "simulation-error PEM",
    "kalman": "EKF one-step-ahead prediction-error PEM",
}


@dataclasses.dataclass(frozen=True, eq=False)
class Identification:
    """An identification: the rig, the estimate, training and validation comparisons."""

    rig: str
    estimate: Estimate
    training: tuple[Comparison, ...]
    validation: tuple[Comparison, ...]
    prefilter: str
    x0: str
    units: dict[str, str]
    tied: tuple[str, ...] = ()
    free_x0: tuple[str, ...] = ()
    predictor: str = "simulation"

    def report(self) -> dict[str, Any]:
        """JSON-serializable report."""
        return {
            "rig": self.rig,
            "prefilter": self.prefilter,
            "initial_state": self.x0,
            "free_initial_states": list(self.free_x0),
            "predictor": self.predictor,
            **self.estimate.to_dict(),
            "validation": [c.to_dict() for c in self.validation],
        }

    def text(self) -> str:
        """The report as text: parameter table, then fit % per log and output."""
        est = self.estimate
        lo, hi = est.interval(0.95)
        x0 = self.x0 + (f", free {','.join(self.free_x0)}" if self.free_x0 else "")
        lines = [
            f"identification of the {self.rig} ({_METHOD[self.predictor]}, prefilter "
            f"{self.prefilter}, x0 {x0}): {'converged' if est.success else 'NOT converged'} "
            f"after {est.nfev} evaluations",
            f"{'parameter':<10} {'initial':>12} {'estimate':>12} {'std error':>10}  95 % interval",
        ]
        for i, n in enumerate(est.names):
            unit = est.units.get(n, "?")
            lines.append(
                f"{n:<10} {est.initial[i]:>12.5g} {est.theta[i]:>12.6g} {est.std_errors[i]:>10.3g}"
                f"  {lo[i]:.6g} .. {hi[i]:.6g} {unit}"
            )
        big = [
            (est.names[i], est.names[j], est.correlation[i, j])
            for i in range(len(est.names))
            for j in range(i + 1, len(est.names))
            if abs(est.correlation[i, j]) > 0.9
        ]
        for a, b, r in big:
            lines.append(f"strongly correlated: {a} and {b} (r = {r:+.3f})")
        if est.x0_names:
            xlo, xhi = est.x0_interval(0.95)
            lines.append(f"{'initial state':<24} {'estimate':>12} {'std error':>10}  95 % interval")
            for i, n in enumerate(est.x0_names):
                lines.append(
                    f"{n:<24} {est.x0_values[i]:>12.6g} {est.x0_std_errors[i]:>10.3g}"
                    f"  {xlo[i]:.6g} .. {xhi[i]:.6g} {est.x0_units.get(n, '?')}"
                )
        ahead = ", one step ahead" if self.predictor == "kalman" else ""
        for label, comps in (("training", self.training), ("validation", self.validation)):
            for c in comps:
                fits = ", ".join(f"{o} {f:.1f} %" for o, f in zip(c.outputs, c.fit, strict=True))
                lines.append(f"fit ({label}{ahead}) {c.name}: {fits}")
        return "\n".join(lines) + "\n"


def read_noise(path: str | Path, rig_name: str, outputs: Sequence[str] | None = None) -> tuple:
    """``(Qw, Rv[, P0])`` of the Kalman predictor from a TOML file.

    Keys ``Qw`` (per-sample process-noise covariance on the rig's states, n x n, state
    units squared), ``Rv`` (measurement covariance of the fitted outputs, p x p, output
    units squared) and optionally ``P0`` (n x n); each a matrix (list of rows) or its
    diagonal (a list). Example for the pendulum (states alpha, beta, alpha_dot,
    beta_dot; outputs alpha, beta)::

        Qw = [1e-8, 1e-8, 5e-4, 6e-4]
        Rv = [1.2e-6, 1.2e-6]
    """
    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"noise file {str(p)!r} does not exist.")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{p.name} is not valid TOML: {exc}") from exc
    model = rig(rig_name).factory(None)
    n = len(model.states)
    npo = len(model.outputs if outputs is None else outputs)
    unknown = sorted(set(data) - {"Qw", "Rv", "P0"})
    if unknown or "Qw" not in data or "Rv" not in data:
        raise ParameterError(
            f"{p.name} must hold Qw ({n} x {n} or its diagonal) and Rv ({npo} x {npo} or its "
            f"diagonal), optionally P0; got keys {sorted(data)}."
        )
    out = []
    for key, size in (("Qw", n), ("Rv", npo), ("P0", n)):
        if key not in data:
            continue
        try:
            a = np.asarray(data[key], dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"{p.name}: {key} must be numbers: {exc}") from exc
        a = np.diag(a) if a.ndim == 1 else a
        if a.shape != (size, size):
            raise ParameterError(
                f"{p.name}: {key} must be {size} x {size} or {size} diagonal entries, got "
                f"shape {a.shape}."
            )
        out.append(a)
    return tuple(out)


def read_rig_logs(rig_name: str, paths: Sequence[str | Path]) -> list[ExperimentLog]:
    """Read CSV logs with the rig's input and output columns (units checked)."""
    model = rig(rig_name).factory(None)
    units = dict(getattr(model, "units", {}) or {})
    return [
        read_log(p, inputs=tuple(model.inputs), outputs=tuple(model.outputs), units=units)
        for p in paths
    ]


def identify(
    rig_name: str,
    logs: Sequence[ExperimentLog],
    free: Sequence[str],
    *,
    validate: Sequence[ExperimentLog] = (),
    initial: Any = None,
    highpass: bool = True,
    x0: str = "zero",
    free_x0: Sequence[str] = (),
    outputs: Sequence[str] | None = None,
    predictor: str = "simulation",
    noise: Sequence[Any] | None = None,
) -> Identification:
    """Fit ``free`` parameters of rig ``rig_name`` to ``logs``; compare on ``validate``.

    ``initial`` is the rig's Params to start from (default its defaults); ``highpass``
    applies 002's filter at the logs' period to measured and simulated outputs; ``x0``
    is ``"zero"`` (experiments from rest) or ``"measured"`` (e.g. a drop test), the
    starting value of the states named in ``free_x0``, which are estimated per training
    log (:func:`rotorlab.ident.estimate`; validation logs then use their own estimated
    initial state, the parameters fixed, as MATLAB's ``compare`` does). The rig's ties
    (the pendulum's J1 = m1 L1^2) hold unless the tied parameter is itself free
    (``free`` J1: J1 is identified on its own). ``predictor`` is ``"simulation"``
    (output error) or ``"kalman"`` (the rig's EKF one-step-ahead predictions with
    ``noise = (Qw, Rv[, P0])``, :class:`rotorlab.ident.RigGreyBox`); the validation fits
    are then one-step-ahead fits too.
    """
    spec = rig(rig_name)
    model = spec.factory(initial)
    ties = {k: v for k, v in spec.ties.items() if k not in free}
    gb = RigGreyBox(model, free, ties=ties, outputs=outputs, predictor=predictor, noise=noise)
    logs = list(logs)
    if not logs:
        raise ParameterError("identify needs at least one training log.")
    dts = {round(log.dt, 12) for log in (*logs, *validate)}
    if len(dts) != 1:
        raise ParameterError(
            f"all logs must share one sample period, got {sorted(dts)} s; resample them "
            "(rotorlab.ident.resample)."
        )
    filt = highpass_002(logs[0].dt) if highpass else None
    free = tuple(free_x0)
    est = estimate(gb, logs, prefilter=filt, x0=x0, free_x0=free or None)
    val: list[Comparison] = []
    if validate and free:
        starts = [
            initial_state_fit(gb, est.theta, log, free, prefilter=filt, x0=x0) for log in validate
        ]
        val = compare(gb, est.theta, list(validate), prefilter=filt, x0=starts)
    elif validate:
        val = compare(gb, est.theta, list(validate), prefilter=filt, x0=x0)
    units = {**dict(getattr(model, "units", {}) or {})}
    return Identification(
        rig=rig_name,
        estimate=est,
        training=est.fits,
        validation=tuple(val),
        prefilter=repr(filt) if filt is not None else "none",
        x0=x0,
        units=units,
        tied=tuple(ties),
        free_x0=free,
        predictor=predictor,
    )


def write_identification(
    ident: Identification, out: Path, *, plots: bool = True, logs: Sequence[str] = ()
) -> dict[str, str]:
    """Write the files of the module docstring under ``out``; return ``{role: path}``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "parameters": out / "identified.toml",
        "report_json": out / "report.json",
        "report_text": out / "report.txt",
    }
    files["parameters"].write_text(
        params_toml(ident.estimate, logs=logs, tied=ident.tied, predictor=ident.predictor)
    )
    files["report_json"].write_text(json.dumps(ident.report(), indent=2) + "\n")
    files["report_text"].write_text(ident.text())
    written = {k: str(v) for k, v in files.items()}
    if plots:
        from rotorlab.report.ident_figures import comparison_figure, residual_figure

        ahead = " (one step ahead)" if ident.predictor == "kalman" else ""
        comparison_figure(
            out / "fit_training.png", ident.training, title="training" + ahead, units=ident.units
        )
        written["figure_training"] = str(out / "fit_training.png")
        if ident.validation:
            comparison_figure(
                out / "fit_validation.png",
                ident.validation,
                title="validation" + ahead,
                units=ident.units,
            )
            written["figure_validation"] = str(out / "fit_validation.png")
        residual_figure(out / "residuals.png", ident.training, title="training residuals")
        written["figure_residuals"] = str(out / "residuals.png")
    return written
