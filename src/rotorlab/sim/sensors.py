"""Sensors: noise, bias, outliers, quantization, dropout and delay on some model outputs.

A :class:`Sensor` follows the sensor protocol (:class:`rotorlab.sim.protocols.SensorLike`;
step 3 of the loop contract in the module docstring of :mod:`rotorlab.sim.loop`)::

    outputs: tuple[str, ...]        # model output names it measures
    dt: float | None                # sample period in s (None: every law step)
    s = sensor.init(rng, batch_shape)
    y_meas, s = sensor.measure(s, t, y_true)     # y_true (..., len(outputs))

``simulate`` calls ``measure`` at the sensor's sample times and holds its output in
between. At each sample, in this order (every parameter is a scalar or one value per
output, broadcast)::

    b_k   = b_{k-1} + sqrt(q (t_k - t_{k-1})) N(0, 1)      random-walk bias, b_0 = 0
    y     = y_true + bias + b_k + sqrt(σ²) N(0, 1)          white noise of variance σ²
    y     = outlier value (or y ± magnitude) with probability outlier_probability
    y     = quantization * round(y / quantization)
    out_k = y_{k - delay_samples}                           (y_0 until the delay has filled)
    out_k = out_{k-1} with probability dropout_probability  (dropout: held, and flagged)

Units: ``y`` is in the output's unit [U] (m, rad, rad/s, ...).

- ``noise_variance`` σ² is the variance per sample, in U². (Not a standard deviation.)
- ``noise_density`` N is the white-noise density in U/√Hz (e.g. a gyro's angle random
  walk in rad/s/√Hz): a sample that averages the noise over the period ``dt`` has
  variance ``σ² = N² / dt`` (needs ``dt``). Example: N = 0.01 U/√Hz at dt = 0.01 s gives
  σ² = 0.01 U².
- ``bias_random_walk`` q is the variance growth rate of the bias, in U²/s: after T
  seconds the bias has variance q T.
- ``outlier_values``: absolute readings an outlier takes (drawn uniformly among them),
  like 000's sonar "altitude measurements of 0 or 5 m while hovering around 1 m";
  ``outlier_magnitude``: an additive spike ``± magnitude`` (random sign) instead.
- Dropout draws one uniform number per sample for the whole sensor, compared with each
  output's probability, so equal probabilities drop all outputs together (a lost packet).
  The first sample is never dropped (there is nothing to hold). ``state.dropped`` flags
  the held outputs of the latest sample.

**Freshness** (``hold``). By default a sensor's reading is held between its samples
(the loop repeats the latest one) and a dropped sample repeats the one before: a law
cannot tell a new reading from an old one. ``hold=False`` makes the reading NaN
whenever it is not new: at the law steps between the sensor's samples (the loop writes
NaN there) and where a sample is dropped. A law that fuses readings once each (a
Kalman filter with a slow camera, :class:`rotorlab.laws.NavigationFilter`, which takes
NaN as "did not arrive") then sees each sample exactly once, at the law step it was
taken. A delayed sample (``delay_samples``) is fresh at the step it is output; until
the delay has filled there is none (NaN, where ``hold=True`` repeats ``y_0``).

Randomness comes only from the Generator given to :meth:`Sensor.init`.

Presets: :func:`sensors_004` (004's σ²_pos = 2.5e-5, σ²_ang = 7.57e-5 on
:class:`rotorlab.models.Quadrotor6DOF`) and the EAGLE sensors of 000
(:func:`eagle_camera`, :func:`eagle_sonar`, :func:`eagle_attitude`, :func:`eagle_gyro`,
:func:`eagle_sensors`, on :class:`rotorlab.models.EagleQuadcopter`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotorlab._arrays import check_dt, make_names
from rotorlab.errors import DimensionError, InvalidOptionError, ParameterError

__all__ = [
    "SONAR_OUTLIERS_000",
    "Sensor",
    "SensorState",
    "eagle_accelerometer",
    "eagle_attitude",
    "eagle_camera",
    "eagle_gyro",
    "eagle_motor_speeds",
    "eagle_sensors",
    "eagle_sonar",
    "sensors_004",
]


class SensorState(NamedTuple):
    """State of a :class:`Sensor` (arrays of shape (*batch_shape, len(outputs))).

    ``rng`` is the Generator given to ``init``; ``samples`` the number of samples taken;
    ``t_last`` the time of the latest one (None before the first); ``walk`` the
    random-walk part of the bias; ``buffer`` the corrupted samples awaiting the delay
    (oldest first); ``last`` the latest output; ``dropped`` which outputs of the latest
    sample were dropped (held).
    """

    rng: np.random.Generator | None
    batch_shape: tuple[int, ...]
    samples: int
    t_last: float | None
    walk: np.ndarray
    buffer: tuple[np.ndarray, ...]
    last: np.ndarray | None
    dropped: np.ndarray


def _per_output(
    name: str,
    value: ArrayLike,
    p: int,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    strict: bool = False,
) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.ndim > 1 or (a.ndim == 1 and a.shape[0] not in (1, p)):
        raise DimensionError(
            f"Sensor {name} must be a scalar or have one entry per output ({p}), got shape "
            f"{a.shape}."
        )
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"Sensor {name} must be finite, got {a}.")
    if minimum is not None and np.any(a <= minimum if strict else a < minimum):
        raise ParameterError(f"Sensor {name} must be {'>' if strict else '>='} {minimum}, got {a}.")
    if maximum is not None and np.any(a > maximum):
        raise ParameterError(f"Sensor {name} must be <= {maximum}, got {a}.")
    out = np.broadcast_to(a, (p,)).copy()
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Sensor:
    """One physical sensor measuring some model outputs (see the module docstring).

    Parameters
    ----------
    outputs : sequence of str
        Model output names it measures.
    dt : float, optional
        Sample period in s (a multiple of the law period); None samples every law step.
    noise_variance : scalar or (p,) array_like, optional
        White-noise variance per sample, U² (>= 0).
    noise_density : scalar or (p,) array_like, optional
        White-noise density, U/√Hz (>= 0); variance per sample ``noise_density² / dt``.
        Give at most one of ``noise_variance`` and ``noise_density``.
    bias : scalar or (p,) array_like
        Constant bias, U.
    bias_random_walk : scalar or (p,) array_like, optional
        Random-walk bias growth, U²/s (>= 0).
    outlier_probability : scalar or (p,) array_like
        Probability per sample and output of an outlier, in [0, 1].
    outlier_values : sequence of float, optional
        Absolute readings of an outlier (e.g. ``(0.0, 5.0)`` m for 000's sonar).
    outlier_magnitude : scalar or (p,) array_like, optional
        Additive spike ``± magnitude`` (U, > 0) instead of absolute readings.
    quantization : scalar or (p,) array_like, optional
        Resolution, U (> 0): readings are rounded to multiples of it.
    dropout_probability : scalar or (p,) array_like
        Probability per sample that the output is lost (held), in [0, 1).
    delay_samples : int
        Transport delay in samples of this sensor (>= 0).
    name : str, optional
        Tag used to disambiguate measurement names when two sensors measure one output.
    hold : bool
        True (default): the reading is held between samples and over a dropout; False:
        it is NaN whenever it is not new (module docstring, "Freshness").
    """

    outputs: tuple[str, ...]
    dt: float | None = None
    noise_variance: ArrayLike | None = None
    noise_density: ArrayLike | None = None
    bias: ArrayLike = 0.0
    bias_random_walk: ArrayLike | None = None
    outlier_probability: ArrayLike = 0.0
    outlier_values: Sequence[float] | None = None
    outlier_magnitude: ArrayLike | None = None
    quantization: ArrayLike | None = None
    dropout_probability: ArrayLike = 0.0
    delay_samples: int = 0
    name: str | None = None
    hold: bool = True
    _std: np.ndarray = field(init=False, repr=False)  # sqrt(variance), per output
    _active: tuple[bool, bool, bool, bool, bool] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        outs = self.outputs
        if isinstance(outs, str):
            outs = (outs,)
        outs = make_names("Sensor output", outs, len(tuple(outs)), "y")
        if not outs:
            raise ParameterError("Sensor needs at least one output name, e.g. ('z',).")
        p = len(outs)
        object.__setattr__(self, "outputs", outs)
        object.__setattr__(self, "dt", check_dt(self.dt))
        if self.noise_variance is not None and self.noise_density is not None:
            raise InvalidOptionError(
                "give the Sensor noise as noise_variance (U² per sample) or noise_density "
                "(U/√Hz, variance = density² / dt), not both."
            )
        if self.noise_variance is not None:
            object.__setattr__(
                self,
                "noise_variance",
                _per_output("noise_variance", self.noise_variance, p, minimum=0.0),
            )
        if self.noise_density is not None:
            if self.dt is None:
                raise InvalidOptionError(
                    "a Sensor with noise_density needs its sample period dt (variance per "
                    "sample = density² / dt); give dt=..., or give noise_variance instead."
                )
            object.__setattr__(
                self,
                "noise_density",
                _per_output("noise_density", self.noise_density, p, minimum=0.0),
            )
        object.__setattr__(self, "bias", _per_output("bias", self.bias, p))
        if self.bias_random_walk is not None:
            object.__setattr__(
                self,
                "bias_random_walk",
                _per_output("bias_random_walk", self.bias_random_walk, p, minimum=0.0),
            )
        po = _per_output(
            "outlier_probability", self.outlier_probability, p, minimum=0.0, maximum=1.0
        )
        object.__setattr__(self, "outlier_probability", po)
        if self.outlier_values is not None and self.outlier_magnitude is not None:
            raise InvalidOptionError(
                "give Sensor outliers as outlier_values (absolute readings) or "
                "outlier_magnitude (± spike), not both."
            )
        if self.outlier_values is not None:
            ov = np.atleast_1d(np.array(self.outlier_values, dtype=float))
            if ov.ndim != 1 or ov.size == 0 or not np.all(np.isfinite(ov)):
                raise ParameterError(
                    f"Sensor outlier_values must be a non-empty sequence of finite readings, "
                    f"got {self.outlier_values!r}."
                )
            ov.setflags(write=False)
            object.__setattr__(self, "outlier_values", ov)
        if self.outlier_magnitude is not None:
            object.__setattr__(
                self,
                "outlier_magnitude",
                _per_output(
                    "outlier_magnitude", self.outlier_magnitude, p, minimum=0.0, strict=True
                ),
            )
        if np.any(po > 0) and self.outlier_values is None and self.outlier_magnitude is None:
            raise InvalidOptionError(
                "Sensor outlier_probability > 0 needs outlier_values (e.g. (0.0, 5.0)) or "
                "outlier_magnitude."
            )
        if self.quantization is not None:
            object.__setattr__(
                self,
                "quantization",
                _per_output("quantization", self.quantization, p, minimum=0.0, strict=True),
            )
        pd = _per_output("dropout_probability", self.dropout_probability, p, minimum=0.0)
        if np.any(pd >= 1.0):
            raise ParameterError(
                f"Sensor dropout_probability must be < 1 (1 would never deliver a new "
                f"sample), got {pd}."
            )
        object.__setattr__(self, "dropout_probability", pd)
        ds = self.delay_samples
        if isinstance(ds, bool) or not isinstance(ds, (int, np.integer)) or ds < 0:
            raise ParameterError(f"Sensor delay_samples must be an integer >= 0, got {ds!r}.")
        object.__setattr__(self, "delay_samples", int(ds))
        if self.name is not None and (not isinstance(self.name, str) or not self.name):
            raise ParameterError(f"Sensor name must be a non-empty string, got {self.name!r}.")
        if not isinstance(self.hold, (bool, np.bool_)):
            raise ParameterError(f"Sensor hold must be True or False, got {self.hold!r}.")
        object.__setattr__(self, "hold", bool(self.hold))
        object.__setattr__(self, "_std", np.sqrt(self.variance))
        # which corruptions run at each sample: bias, walk, noise, outliers, dropout
        walk = self.bias_random_walk is not None and bool(
            np.any(np.asarray(self.bias_random_walk) > 0)
        )
        active = (
            bool(np.any(np.asarray(self.bias) != 0)),
            walk,
            bool(np.any(self._std > 0)),
            bool(np.any(po > 0)),
            bool(np.any(pd > 0)),
        )
        object.__setattr__(self, "_active", active)

    # ------------------------------------------------------------ derived
    @property
    def noise_std(self) -> np.ndarray:
        """White-noise standard deviation per sample and output, U (``sqrt(variance)``)."""
        return self._std

    @property
    def is_white_noise_only(self) -> bool:
        """True if the only corruption is white noise: no bias, random walk, outliers,
        dropout, quantization or delay (the compiled kernel, :meth:`compiled_kernel`,
        covers every corruption, not only these)."""
        has_bias, has_walk, _, has_outliers, has_dropout = self._active
        return not (
            has_bias
            or has_walk
            or has_outliers
            or has_dropout
            or self.quantization is not None
            or self.delay_samples
        )

    @property
    def has_noise(self) -> bool:
        """True if some output has a nonzero noise variance."""
        return self._active[2]

    @property
    def variance(self) -> np.ndarray:
        """White-noise variance per sample and output, U² (``density² / dt`` if a density)."""
        p = len(self.outputs)
        if self.noise_density is not None:
            assert self.dt is not None
            return np.asarray(self.noise_density) ** 2 / self.dt
        if self.noise_variance is not None:
            return np.asarray(self.noise_variance, dtype=float)
        return np.zeros(p)

    @property
    def needs_rng(self) -> bool:
        """True when any noise, random walk, outlier or dropout is active."""
        return bool(
            np.any(self.variance > 0)
            or (self.bias_random_walk is not None and np.any(np.asarray(self.bias_random_walk) > 0))
            or np.any(np.asarray(self.outlier_probability) > 0)
            or np.any(np.asarray(self.dropout_probability) > 0)
        )

    # ------------------------------------------------------------ protocol
    def init(
        self, rng: np.random.Generator | None, batch_shape: tuple[int, ...] = ()
    ) -> SensorState:
        """Fresh state for ``batch_shape`` runs; ``rng`` is required when :attr:`needs_rng`."""
        if self.needs_rng and not isinstance(rng, np.random.Generator):
            raise InvalidOptionError(
                f"Sensor {self.outputs} is random: pass rng=np.random.default_rng(seed), got "
                f"{rng!r}."
            )
        shape = (*tuple(batch_shape), len(self.outputs))
        return SensorState(
            rng=rng,
            batch_shape=tuple(batch_shape),
            samples=0,
            t_last=None,
            walk=np.zeros(shape),
            buffer=(),
            last=None,
            dropped=np.zeros(shape, dtype=bool),
        )

    def compiled_kernel(self, ctx: Any, generators: Any = None) -> Any:
        """The compiled sensor (:func:`rotorlab.sim.part_kernels.sensor_measure`).

        Every corruption of :meth:`measure` in its order (bias, random walk, white noise,
        outliers, quantization, delay, dropout), drawing the same numbers from the same
        generator.

        Parameters
        ----------
        ctx : KernelContext
            The bound loop's context (rows, the loop's generator).
        generators : numba.typed.List, optional
            One generator per run (per-run sensors of a campaign: row ``i`` draws from
            ``generators[i]`` as ``measure`` of run ``i`` alone would); default the loop's
            generator for the whole batch.

        Returns
        -------
        Kernel or str
            Why there is no kernel (``hold=False``), or: data the sensor's parameters and
            flags; state ``(N, 2k + 2 + (delay + 1) k)``:
            the random-walk bias, the latest sample time, the number of samples, the
            latest output and the delay's ring buffer (see ``sensor_measure``).
        """
        from rotorlab.sim.kernels import Kernel, readonly

        if not self.hold:
            return "hold=False (NaN between samples) has no compiled form; the NumPy loop runs"
        rngs = ctx.rngs() if generators is None else generators
        k = len(self.outputs)
        has_bias, has_walk, has_noise, has_outliers, has_dropout = self._active

        def per_output(a: Any, default: float) -> np.ndarray:
            return readonly(np.broadcast_to(default if a is None else np.asarray(a), (k,)))

        values = self.outlier_values
        data = (
            per_output(self.bias, 0.0),
            bool(has_bias),
            per_output(self.bias_random_walk, 0.0),
            bool(has_walk),
            per_output(self._std, 0.0),
            bool(has_noise),
            per_output(self.outlier_probability, 0.0),
            bool(has_outliers),
            readonly(np.zeros(1) if values is None else values),
            values is not None,
            per_output(self.outlier_magnitude, 0.0),
            per_output(self.quantization, 1.0),
            self.quantization is not None,
            per_output(self.dropout_probability, 0.0),
            bool(has_dropout),
            int(self.delay_samples),
            rngs,
        )
        ns = 2 * k + 2 + (self.delay_samples + 1) * k
        return Kernel(
            functions={"measure": "rotorlab.sim.part_kernels:sensor_measure"},
            data=data,
            state=np.zeros((ctx.n_runs, ns)),
            label="Sensor",
        )

    def measure(
        self, state: SensorState, t: float, y_true: np.ndarray
    ) -> tuple[np.ndarray, SensorState]:
        """One sample at time ``t`` (s) of ``y_true`` (..., len(outputs)) -> (y_meas, state)."""
        y = np.array(y_true, dtype=float)
        shape = (*state.batch_shape, len(self.outputs))
        if y.shape != shape:
            raise DimensionError(
                f"Sensor {self.outputs} expects y_true of shape {shape}, got {y.shape}."
            )
        rng = state.rng
        walk = state.walk
        has_bias, has_walk, has_noise, has_outliers, has_dropout = self._active
        if has_walk and state.t_last is not None:
            h = float(t) - state.t_last
            if h < 0:
                raise ParameterError(
                    f"Sensor sampled backwards in time: t = {t} after {state.t_last}."
                )
            assert rng is not None and self.bias_random_walk is not None
            rw = np.asarray(self.bias_random_walk)
            walk = walk + np.sqrt(rw * h) * rng.standard_normal(shape)
        if has_bias:
            y = y + self.bias
        if has_walk:
            y = y + walk
        if has_noise:
            assert rng is not None
            y = y + self._std * rng.standard_normal(shape)
        if has_outliers:
            assert rng is not None
            hit = rng.random(shape) < np.asarray(self.outlier_probability)
            if self.outlier_values is not None:
                vals = np.asarray(self.outlier_values)
                pick = vals[rng.integers(vals.size, size=shape)]
                y = np.where(hit, pick, y)
            else:
                sign = np.where(rng.random(shape) < 0.5, -1.0, 1.0)
                y = np.where(hit, y + sign * np.asarray(self.outlier_magnitude), y)
        if self.quantization is not None:
            q = np.asarray(self.quantization)
            y = q * np.round(y / q)
        if self.delay_samples:
            buffer = (*state.buffer, y)[-(self.delay_samples + 1) :]
            out = buffer[0]
            if not self.hold and state.samples < self.delay_samples:
                out = np.full(shape, np.nan)  # nothing has come through the delay yet
        else:
            buffer, out = (), y
        dropped = state.dropped
        if has_dropout and state.last is not None:
            assert rng is not None
            draw = rng.random((*state.batch_shape, 1))
            dropped = np.broadcast_to(draw < np.asarray(self.dropout_probability), shape)
            # a dropped reading repeats the last one (held) or is not there at all (NaN)
            out = np.where(dropped, state.last if self.hold else np.nan, out)
        new = SensorState(
            rng=rng,
            batch_shape=state.batch_shape,
            samples=state.samples + 1,
            t_last=float(t),
            walk=walk,
            buffer=buffer,
            last=out,
            dropped=dropped,
        )
        return out, new


# ---------------------------------------------------------------- presets
def sensors_004(dt: float | None = None) -> tuple[Sensor, Sensor]:
    """004's measurement noise on :class:`rotorlab.models.Quadrotor6DOF`'s outputs.

    004 (sect. "Kalman filter"): "σ²_pos = 2.5·10⁻⁵ on the position measurements and
    σ²_ang = 7.57·10⁻⁵ on data from the angle sensors" (variances, m² and rad²). Returns
    ``(position, angles)`` sensors for ``(x, y, z)`` and ``(phi, theta, psi)``, white
    Gaussian noise only (004: "white Gaussian noise is assumed"). 004's printed vector
    ``q_var`` lists two σ²_pos and three σ²_ang for its six outputs: a dropped entry;
    all three positions get σ²_pos here. 004's law runs at T_s = 0.05 s; ``dt=None``
    samples at the law rate.
    """
    return (
        Sensor(("x", "y", "z"), dt=dt, noise_variance=2.5e-5, name="position_004"),
        Sensor(("phi", "theta", "psi"), dt=dt, noise_variance=7.57e-5, name="angles_004"),
    )


#: EAGLE sonar outlier readings (000, median-filter slide: "altitude measurements of 0 or
#: 5 m while hovering around 1 m"), m.
SONAR_OUTLIERS_000 = (0.0, 5.0)


def eagle_sonar(dt: float | None = None, *, outlier_probability: float = 0.02) -> Sensor:
    """EAGLE sonar altitude ``z`` (m) with 000's outliers of 0 m or 5 m.

    From 000: the outlier readings 0 m and 5 m. Assumed (000 prints no sonar data):
    noise variance 1e-4 m² (σ = 1 cm, typical of ultrasonic rangers at 1 m),
    quantization 3 mm (an HC-SR04-class ranger's resolution), outlier probability 2 %
    per sample (often enough that an m = 5 median filter is needed, as 000 recommends).
    """
    return Sensor(
        ("z",),
        dt=dt,
        noise_variance=1e-4,
        outlier_probability=outlier_probability,
        outlier_values=SONAR_OUTLIERS_000,
        quantization=3e-3,
        name="sonar",
    )


def eagle_camera(dt: float | None = None) -> Sensor:
    """EAGLE downward camera position ``(x, y)`` (m), 000's "vision module".

    Assumed (000 prints no camera data): noise variance 4e-4 m² (σ = 2 cm at ~1 m
    altitude), a transport delay of 1 sample (image processing), dropout 5 % per frame
    (lost tracking), both coordinates dropped together.
    """
    return Sensor(
        ("x", "y"),
        dt=dt,
        noise_variance=4e-4,
        delay_samples=1,
        dropout_probability=0.05,
        name="camera",
    )


def eagle_attitude(dt: float | None = None) -> Sensor:
    """EAGLE IMU attitude quaternion ``(q0, q1, q2, q3)`` derived from the accelerometer.

    000 fuses the IMU's accelerometer into the attitude (tilt) and prints no noise
    levels. Assumed: per-component noise variance 1.9e-5 (σ ≈ 0.0044, i.e. a 0.5°
    attitude error, since a small rotation by angle a changes the vector part by a/2).
    The noisy quaternion is not re-normalized: the estimator does that.
    """
    return Sensor(("q0", "q1", "q2", "q3"), dt=dt, noise_variance=1.9e-5, name="attitude")


def eagle_gyro(dt: float | None = None) -> Sensor:
    """EAGLE IMU gyro rates ``(wx, wy, wz)`` (rad/s).

    Assumed (000 says only "calibrate the IMU every time before taking off" and asks
    "how accurate are the IMU measurements?"): noise variance 1e-4 (rad/s)² (σ ≈
    0.6 °/s, MEMS gyro with vibration), bias random walk 1e-7 (rad/s)²/s (drift of
    ~0.02 °/s after a minute), quantization 1.064e-3 rad/s (16 bits over ±2000 °/s:
    1/16.4 °/s per count), zero constant bias (calibrated before take-off).
    """
    return Sensor(
        ("wx", "wy", "wz"),
        dt=dt,
        noise_variance=1e-4,
        bias_random_walk=1e-7,
        quantization=math.radians(1.0 / 16.4),
        name="gyro",
    )


def eagle_accelerometer(dt: float | None = None, *, bias: ArrayLike = 0.0) -> Sensor:
    """EAGLE IMU accelerometer: the specific force ``(f_x, f_y, f_z)`` in the body frame (m/s²).

    000's ``a⁽²⁾`` (navigation slides) is this reading rotated to the world frame minus
    gravity (:func:`rotorlab.laws.navigation.navigation_measurement`); level and still it
    reads ``(0, 0, +g)``. :class:`~rotorlab.models.EagleQuadcopter` has no such output:
    feed ``measure`` the specific force ``R(q)ᵀ (v̇ + g e3)`` computed from the states.
    Assumed (000 prints no IMU data): noise variance 4e-3 (m/s²)² (σ ≈ 0.063 m/s²: an
    MPU-6050-class 400 µg/√Hz at 200 Hz, plus frame vibration), quantization 1.2e-3 m/s²
    (16 bits over ±4 g), ``bias`` the residual after calibration (default 0; m/s², body
    frame, a scalar or one per axis).
    """
    return Sensor(
        ("f_x", "f_y", "f_z"),
        dt=dt,
        noise_variance=4e-3,
        bias=bias,
        quantization=8.0 * 9.81 / 65536.0,
        name="accelerometer",
    )


def eagle_motor_speeds(dt: float | None = None) -> Sensor:
    """EAGLE rotor speeds ``(n1..n4)`` (rev/s) as the ESCs report them (000's ``n̂_i``).

    Assumed (000 prints no telemetry): noise variance 0.25 (rev/s)² (σ = 0.5 rev/s, 0.8 %
    of the hover speed n_h ≈ 65.5 rev/s), no bias.
    """
    return Sensor(("n1", "n2", "n3", "n4"), dt=dt, noise_variance=0.25, name="motor_speeds")


def eagle_sensors() -> tuple[Sensor, Sensor, Sensor, Sensor]:
    """All EAGLE sensors in :class:`rotorlab.models.EagleQuadcopter`'s output order.

    ``(camera (x, y), sonar (z), attitude (q0..q3), gyro (wx, wy, wz))``, each sampled
    every law step (pass a ``dt`` to the single presets for slower sensors).
    """
    return (eagle_camera(), eagle_sonar(), eagle_attitude(), eagle_gyro())
