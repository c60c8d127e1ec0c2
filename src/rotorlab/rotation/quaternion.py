"""Quaternion algebra, kinematics, exponential map and slerp (reference 000, section VII).

Conventions (docs/conventions.md, reference 000):

- ``q = (q0, q1, q2, q3)`` with the scalar ``q0`` first, ``q = q0 + i q1 + j q2 + k q3``
  with ``i² = j² = k² = ijk = -1`` (Hamilton).
- Unit quaternions represent rotations. The rotation is *active, body -> world*:
  ``[0, v_W] = q ⊗ [0, v_B] ⊗ q*``.
- ``p ⊗ q = Q(p) q = Q̄(q) p`` (000, "Hamilton product"); ``q ⊗ p`` is rotation ``p``
  followed by ``q`` in the absolute (world) frame.

Every function is vectorized over leading dimensions: quaternions are arrays of shape
``(..., 4)``, vectors ``(..., 3)``; leading dimensions broadcast by NumPy rules. No
function loops in Python over batch elements. Analytic functions also accept complex
arrays (complex-step differentiation); see the package docstring.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorlab._arrays import check_finite
from rotorlab.errors import DimensionError, DomainError

__all__ = [
    "Q",
    "Qbar",
    "qcanonical",
    "qconj",
    "qdiff",
    "qdot",
    "qexp",
    "qidentity",
    "qintegrate",
    "qinv",
    "qlog",
    "qmul",
    "qnorm",
    "qnormalize",
    "qrotate",
    "slerp",
]

FloatArray = NDArray[np.float64]

# Below this angle sin(x)/x is evaluated by its Taylor series 1 - x²/6 + x⁴/120 (the
# first omitted term, x⁶/5040 < 2e-28, is far below double precision) instead of the
# closed form, which is accurate for every x > 0 but is 0/0 at x = 0. Both branches agree
# to round-off at the switch, so qexp and qintegrate stay smooth.
_SMALL = 1e-4


# Functions whose formulas are analytic (polynomials, sqrt of sums of squares, exp, sin,
# cos) accept complex arrays and keep them complex, so a model built on them can be
# linearized by complex-step differentiation. The rest (atan2, asin, branch choices)
# refuse complex input instead of silently dropping the imaginary part.
_COMPLEX_OK = (
    "qmul, qconj, qnorm, qnormalize, qinv, qdiff, qcanonical, Q, Qbar, qrotate, qexp, "
    "qdot, qintegrate, to_dcm, from_euler, down_vector, tilt_corrected_altitude, "
    "tilt_horizontal_error"
)


def _as_array(name: str, x: ArrayLike, complex_ok: bool) -> FloatArray:
    """Return ``x`` as a finite float (or, if allowed, complex) array, or raise."""
    a = np.asarray(x)
    if np.iscomplexobj(a):
        if not complex_ok:
            raise DomainError(
                f"{name} is complex, but this function is real-only (it uses atan2, asin or "
                f"branch choices); complex-step differentiation works through {_COMPLEX_OK} - "
                "use central differences here."
            )
        a = a.astype(complex, copy=False)
    else:
        a = a.astype(float, copy=False)
    check_finite(name, a)
    return a


def _as_quat(name: str, q: ArrayLike, *, complex_ok: bool = False) -> FloatArray:
    """Return ``q`` as a finite array of shape (..., 4), or raise."""
    a = _as_array(name, q, complex_ok)
    if a.ndim == 0 or a.shape[-1] != 4:
        raise DimensionError(
            f"{name} must be a quaternion array of shape (..., 4) (scalar first: q0, q1, q2, "
            f"q3), got shape {a.shape}."
        )
    return a


def _as_vec3(name: str, v: ArrayLike, *, complex_ok: bool = False) -> FloatArray:
    """Return ``v`` as a finite array of shape (..., 3), or raise."""
    a = _as_array(name, v, complex_ok)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise DimensionError(
            f"{name} must be a vector array of shape (..., 3), got shape {a.shape}."
        )
    return a


def _as_real(name: str, x: ArrayLike, *, complex_ok: bool = False) -> FloatArray:
    """Return ``x`` as a finite array (any shape)."""
    return _as_array(name, x, complex_ok)


def _sinc_sq(a2: FloatArray) -> FloatArray:
    """sin(a)/a as a function of ``a2 = a²`` (even in a, so analytic in a2; no 0/0)."""
    small = np.abs(a2) < _SMALL * _SMALL
    a = np.sqrt(np.where(small, 1.0, a2))
    return np.where(small, 1.0 - a2 / 6.0 + a2 * a2 / 120.0, np.sin(a) / a)


def _pack(*parts: FloatArray) -> FloatArray:
    """Stack arrays (broadcast together) along a new last axis.

    Writes into one preallocated array (float, or complex if any part is) instead of
    ``np.stack(..., axis=-1)``, avoiding a list of broadcast copies.
    """
    shapes = [np.shape(x) for x in parts]
    dtype = np.result_type(float, *parts)
    if not any(shapes):  # one quaternion or vector: build it directly (less overhead)
        return np.array(parts, dtype=dtype)
    shape = np.broadcast_shapes(*shapes)
    out = np.empty((*shape, len(parts)), dtype=dtype)
    for k, x in enumerate(parts):  # over the 3 or 4 components, not over batch elements
        out[..., k] = x
    return out


def _out(shape: tuple[int, ...], *arrays: FloatArray) -> FloatArray:
    """Uninitialized result array, complex if any input is."""
    return np.empty(shape, dtype=np.result_type(float, *arrays))


# Large batches: the formulas write each output component in place (``out=``, ``+=``) so
# at most a couple of batch-sized temporaries are alive at once; with many live
# temporaries the allocator returns and re-faults memory on every call, which made these
# functions 2-3x slower on 10,000-element batches. Small inputs take plain expressions,
# which have less per-call overhead. Both paths perform the same floating-point
# operations in the same order, so results are bitwise identical.
_INPLACE_MIN = 4096  # output entries (1024 quaternions)


def _mul(p: FloatArray, q: FloatArray) -> FloatArray:
    """Hamilton product without validation (internal hot path)."""
    if p.ndim == 1 and q.ndim == 1 and p.dtype == q.dtype == np.float64:
        # One product: Python floats (IEEE doubles, the same operations in the same order
        # as below, so bitwise equal) avoid ~30 NumPy calls on 0-d arrays.
        a0, a1, a2, a3 = p.tolist()
        b0, b1, b2, b3 = q.tolist()
        return np.array(
            (
                a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
                a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
                a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
                a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
            )
        )
    p0, p1, p2, p3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    shape = np.broadcast_shapes(p.shape, q.shape)
    if math.prod(shape) < _INPLACE_MIN:
        return _pack(
            p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
            p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
            p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
        )
    out = _out(shape, p, q)
    o = out[..., 0]
    np.multiply(p0, q0, out=o)
    o -= p1 * q1
    o -= p2 * q2
    o -= p3 * q3
    o = out[..., 1]
    np.multiply(p0, q1, out=o)
    o += p1 * q0
    o += p2 * q3
    o -= p3 * q2
    o = out[..., 2]
    np.multiply(p0, q2, out=o)
    o -= p1 * q3
    o += p2 * q0
    o += p3 * q1
    o = out[..., 3]
    np.multiply(p0, q3, out=o)
    o += p1 * q2
    o -= p2 * q1
    o += p3 * q0
    return out


def _conj(q: FloatArray) -> FloatArray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _exp_pure(v: FloatArray) -> FloatArray:
    """exp([0, v]) = (cos|v|, sin|v| v/|v|) without validation."""
    a2 = np.sum(v * v, axis=-1)
    k = _sinc_sq(a2)
    # cos is even, so cos(sqrt(a2)) does not depend on the sqrt branch for complex a2.
    return _pack(np.cos(np.sqrt(a2)), k * v[..., 0], k * v[..., 1], k * v[..., 2])


def qidentity(shape: tuple[int, ...] = ()) -> FloatArray:
    """Identity (no-rotation) quaternions ``1_H = (1, 0, 0, 0)`` of shape ``shape + (4,)``.

    Parameters
    ----------
    shape : tuple of int, optional
        Leading (batch) shape; ``()`` gives a single quaternion.
    """
    out = np.zeros((*tuple(shape), 4))
    out[..., 0] = 1.0
    return out


def qmul(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Hamilton product ``p ⊗ q`` (000: ``p ⊗ q = Q(p) q``).

    ``qmul(q, p)`` is the rotation ``p`` followed by ``q`` in the world frame. Not
    commutative. Leading dimensions broadcast.

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Quaternions, scalar first. Need not be unit; ``|p ⊗ q| = |p| |q|``.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    return _mul(_as_quat("p", p, complex_ok=True), _as_quat("q", q, complex_ok=True))


def qconj(q: ArrayLike) -> FloatArray:
    """Conjugate ``q* = (q0, -q1, -q2, -q3)`` (000; the inverse of a unit quaternion)."""
    return _conj(_as_quat("q", q, complex_ok=True))


def qnorm(q: ArrayLike) -> FloatArray:
    """Euclidean norm ``|q| = sqrt(q0² + q1² + q2² + q3²)``, shape (...)."""
    a = _as_quat("q", q, complex_ok=True)
    return np.sqrt(np.sum(a * a, axis=-1))


def qnormalize(q: ArrayLike) -> FloatArray:
    """Unit quaternion ``q / |q|`` (same rotation, 000: all ``αq``, ``α ≠ 0``, are one rotation).

    Raises
    ------
    DomainError
        If any quaternion is zero (it represents no rotation).
    """
    a = _as_quat("q", q, complex_ok=True)
    n = np.sqrt(np.sum(a * a, axis=-1))
    if not np.all(n.real > 0.0):
        bad = np.argwhere(~(n.real > 0.0))[0] if n.ndim else ()
        raise DomainError(
            f"cannot normalize the zero quaternion (at batch index {tuple(int(i) for i in bad)}); "
            "a quaternion must have a nonzero norm to represent a rotation - use "
            "qidentity() for 'no rotation'."
        )
    return a / n[..., None]


def qinv(q: ArrayLike) -> FloatArray:
    """Inverse ``q⁻¹ = q* / |q|²``, so ``q ⊗ q⁻¹ = q⁻¹ ⊗ q = 1_H``.

    000 prints ``p⁻¹ = p*/‖p‖``; the correct denominator is ``‖p‖²`` (the two agree for
    the unit quaternions 000 uses). This function divides by ``‖q‖²``.

    Raises
    ------
    DomainError
        If any quaternion is zero.
    """
    a = _as_quat("q", q, complex_ok=True)
    n2 = np.sum(a * a, axis=-1)
    if not np.all(n2.real > 0.0):
        raise DomainError("the zero quaternion has no inverse; pass nonzero quaternions.")
    return _conj(a) / n2[..., None]


def qdiff(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Quaternion difference ``δ(p, q) = p ⊗ q*`` (000, "the right way").

    ``δ(p, p) = 1_H`` for unit ``p``, and ``δ(p, -p) = -1_H`` is the same (no) rotation,
    unlike the naive ``p - q``. The result rotates ``q`` onto ``p``:
    ``δ(p, q) ⊗ q = p`` for unit ``q``.
    """
    return _mul(_as_quat("p", p, complex_ok=True), _conj(_as_quat("q", q, complex_ok=True)))


def qcanonical(q: ArrayLike) -> FloatArray:
    """Representative with ``q0 >= 0`` of the pair ``±q`` (both are the same rotation).

    When ``q0 == 0`` the sign is fixed by the first nonzero component among ``q1, q2, q3``
    (made positive), so the representative is unique. For complex input the choice
    looks at the real parts only.
    """
    a = _as_quat("q", q, complex_ok=True)
    r = a.real
    lead = np.select(
        [r[..., 0] != 0.0, r[..., 1] != 0.0, r[..., 2] != 0.0],
        [r[..., 0], r[..., 1], r[..., 2]],
        r[..., 3],
    )
    return np.where((lead < 0.0)[..., None], -a, a)


def Q(p: ArrayLike) -> FloatArray:
    """Left-multiplication matrix ``Q(p)`` of 000: ``p ⊗ q = Q(p) q``.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``[[p0, -p1, -p2, -p3], [p1, p0, -p3, p2], [p2, p3, p0, -p1], [p3, -p2, p1, p0]]``.
    """
    a = _as_quat("p", p, complex_ok=True)
    p0, p1, p2, p3 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    rows = (
        (p0, -p1, -p2, -p3),
        (p1, p0, -p3, p2),
        (p2, p3, p0, -p1),
        (p3, -p2, p1, p0),
    )
    return np.stack([_pack(*r) for r in rows], axis=-2)


def Qbar(q: ArrayLike) -> FloatArray:
    """Right-multiplication matrix ``Q̄(q)`` of 000: ``p ⊗ q = Q̄(q) p``.

    Satisfies ``Q̄(q*) = Q̄(q)ᵀ`` and, for unit ``p``, the rotation matrix acting on
    ``[0, P]`` is ``Q(p) Q̄(p)ᵀ`` (000, "Rotating objects using quaternions").

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``[[q0, -q1, -q2, -q3], [q1, q0, q3, -q2], [q2, -q3, q0, q1], [q3, q2, -q1, q0]]``.
    """
    a = _as_quat("q", q, complex_ok=True)
    q0, q1, q2, q3 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    rows = (
        (q0, -q1, -q2, -q3),
        (q1, q0, q3, -q2),
        (q2, -q3, q0, q1),
        (q3, q2, -q1, q0),
    )
    return np.stack([_pack(*r) for r in rows], axis=-2)


def qrotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vectors: ``[0, v'] = q ⊗ [0, v] ⊗ q*`` (active; body -> world).

    With ``q`` the attitude, ``qrotate(q, v_B)`` is the world-frame coordinates of the
    body-frame vector ``v_B``; ``qrotate(qconj(q), v_W)`` goes back. This is the
    opposite of MATLAB's ``quatrotate(q, v)``, which applies ``q*`` (000).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions (not re-normalized here, for speed: normalize first with
        :func:`qnormalize` if needed; a non-unit ``q`` scales ``v`` by ``|q|²``).
    v : array_like, shape (..., 3)
        Vectors; leading dimensions broadcast with those of ``q``.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    a = _as_quat("q", q, complex_ok=True)
    x = _as_vec3("v", v, complex_ok=True)
    if a.ndim == 1 and x.ndim == 1 and a.dtype == x.dtype == np.float64:
        # One vector: Python floats, the same operations in the same order (bitwise equal).
        c0, c1, c2, c3 = a.tolist()
        y1, y2, y3 = x.tolist()
        s1 = (c2 * y3 - c3 * y2) * 2.0
        s2 = (c3 * y1 - c1 * y3) * 2.0
        s3 = (c1 * y2 - c2 * y1) * 2.0
        return np.array(
            (
                c0 * s1 + y1 + c2 * s3 - c3 * s2,
                c0 * s2 + y2 + c3 * s1 - c1 * s3,
                c0 * s3 + y3 + c1 * s2 - c2 * s1,
            )
        )
    w0 = a[..., 0]
    w1, w2, w3 = a[..., 1], a[..., 2], a[..., 3]
    x1, x2, x3 = x[..., 0], x[..., 1], x[..., 2]
    # Unit q: v' = v + w0 t + w × t with t = 2 w × v (expanded q ⊗ [0, v] ⊗ q*).
    shape = (*np.broadcast_shapes(a.shape[:-1], x.shape[:-1]), 3)
    if math.prod(shape) < _INPLACE_MIN:
        t1 = (w2 * x3 - w3 * x2) * 2.0
        t2 = (w3 * x1 - w1 * x3) * 2.0
        t3 = (w1 * x2 - w2 * x1) * 2.0
        return _pack(
            w0 * t1 + x1 + w2 * t3 - w3 * t2,
            w0 * t2 + x2 + w3 * t1 - w1 * t3,
            w0 * t3 + x3 + w1 * t2 - w2 * t1,
        )
    t1 = w2 * x3
    t1 -= w3 * x2
    t1 *= 2.0
    t2 = w3 * x1
    t2 -= w1 * x3
    t2 *= 2.0
    t3 = w1 * x2
    t3 -= w2 * x1
    t3 *= 2.0
    out = _out(shape, a, x)
    o = out[..., 0]
    np.multiply(w0, t1, out=o)
    o += x1
    o += w2 * t3
    o -= w3 * t2
    o = out[..., 1]
    np.multiply(w0, t2, out=o)
    o += x2
    o += w3 * t1
    o -= w1 * t3
    o = out[..., 2]
    np.multiply(w0, t3, out=o)
    o += x3
    o += w1 * t2
    o -= w2 * t1
    return out


def qexp(q: ArrayLike) -> FloatArray:
    """Quaternion exponential ``exp(q) = e^{q0} (cos|w|, sin|w| w/|w|)``, ``w = (q1, q2, q3)``.

    For a pure quaternion ``[0, θ/2 n]`` (``|n| = 1``) this is the unit quaternion of the
    rotation by angle ``θ`` about ``n``. ``sin|w|/|w|`` uses its Taylor series for
    ``|w| < 1e-4``, so ``exp`` is smooth and exact at ``w = 0``.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 4)
    """
    a = _as_quat("q", q, complex_ok=True)
    return np.exp(a[..., 0])[..., None] * _exp_pure(a[..., 1:])


def qlog(q: ArrayLike) -> FloatArray:
    """Quaternion logarithm ``log q = (ln|q|, atan2(|w|, q0) w/|w|)``, inverse of :func:`qexp`.

    For a unit quaternion the result is the pure quaternion ``[0, θ/2 n]`` with
    ``θ/2 ∈ [0, π]`` (the principal value); ``2 * qlog(q)[..., 1:]`` is the rotation
    vector when ``q0 >= 0``. At ``w = 0`` the vector part is 0 for ``q0 > 0``; for the
    negative real quaternion (``q0 < 0``, ``w = 0``, rotation by 2π) the axis is
    undefined and the x axis is returned: ``(ln|q|, π, 0, 0)``.

    Raises
    ------
    DomainError
        If any quaternion is zero (``log 0`` is undefined).
    """
    a = _as_quat("q", q)
    q0 = a[..., 0]
    w = a[..., 1:]
    s = np.sqrt(np.sum(w * w, axis=-1))
    n2 = q0 * q0 + s * s
    if not np.all(n2 > 0.0):
        raise DomainError("the logarithm of the zero quaternion is undefined; pass nonzero q.")
    ang = np.arctan2(s, q0)
    pos = s > 0.0
    # atan2(s, q0)/s: exact division where s > 0; its limit 1/q0 where s == 0 and q0 > 0.
    scale = np.where(pos, ang / np.where(pos, s, 1.0), 1.0 / np.where(q0 > 0.0, q0, 1.0))
    vec = scale[..., None] * w
    neg_real = (~pos) & (q0 < 0.0)
    vec = np.where(neg_real[..., None], np.array([np.pi, 0.0, 0.0]), vec)
    return _pack(0.5 * np.log(n2), vec[..., 0], vec[..., 1], vec[..., 2])


def slerp(p: ArrayLike, q: ArrayLike, t: ArrayLike, *, shortest: bool = True) -> FloatArray:
    """Spherical linear interpolation ``p ⊗ exp(t log(p* ⊗ q))`` between unit quaternions.

    ``t = 0`` gives ``p``, ``t = 1`` gives ``q`` (or ``-q``, the same rotation, when the
    shortest arc is taken); the angular velocity is constant in between.

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Unit quaternions (end points).
    t : array_like, shape (...)
        Interpolation parameter (usually in [0, 1]); broadcasts with the leading
        dimensions of ``p`` and ``q``.
    shortest : bool, keyword-only
        If True (default) interpolate along the shorter of the two arcs (rotation angle
        <= π), i.e. replace ``q`` by ``-q`` when ``p · q < 0``.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    a = _as_quat("p", p)
    b = _as_quat("q", q)
    tt = _as_real("t", t)
    d = _mul(_conj(a), b)
    if shortest:
        d = np.where((d[..., 0] < 0.0)[..., None], -d, d)
    lg = qlog(d)[..., 1:]
    return _mul(a, _exp_pure(tt[..., None] * lg))


def qdot(q: ArrayLike, omega: ArrayLike) -> FloatArray:
    """Attitude kinematics ``q̇ = ½ q ⊗ [0, ω]``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Attitude (body -> world), unit.
    omega : array_like, shape (..., 3)
        Body angular rates ``(p, q, r)`` in rad/s, body frame.

    Returns
    -------
    ndarray, shape (..., 4)
        ``dq/dt`` in 1/s.
    """
    a = _as_quat("q", q, complex_ok=True)
    w = _as_vec3("omega", omega, complex_ok=True)
    return 0.5 * _mul(a, _pack(np.zeros(w.shape[:-1]), w[..., 0], w[..., 1], w[..., 2]))


def qintegrate(q: ArrayLike, omega: ArrayLike, dt: ArrayLike) -> FloatArray:
    """Exponential-map step ``q⁺ = q ⊗ exp([0, ω dt / 2])`` of ``q̇ = ½ q ⊗ [0, ω]``.

    Exact for body rates ``ω`` constant over the step (a zero-order hold on ``ω``), and
    norm preserving: the increment is a unit quaternion, and the product is divided by its
    norm to remove the round-off drift (otherwise ~5e-12 after 1e5 steps), so ``q⁺`` is
    unit to ~1e-16 at every step. Passing the mid-step rate gives a second-order scheme
    for time-varying ``ω``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Attitude (body -> world), unit (a non-unit ``q`` is returned normalized).
    omega : array_like, shape (..., 3)
        Body angular rates in rad/s, body frame, held constant over the step.
    dt : array_like, shape (...)
        Step length in seconds (may be negative to integrate backwards).

    Returns
    -------
    ndarray, shape (..., 4)
    """
    a = _as_quat("q", q, complex_ok=True)
    w = _as_vec3("omega", omega, complex_ok=True)
    h = _as_real("dt", dt, complex_ok=True)
    if a.ndim == 1 and w.ndim == 1 and h.ndim == 0 and a.dtype == w.dtype == h.dtype == np.float64:
        return _integrate_one(a, w, float(h))
    out = _mul(a, _exp_pure((0.5 * h)[..., None] * w))
    # The increment is unit only up to round-off; over 1e5 steps that biases |q| by ~5e-12.
    # Dividing by the norm removes the drift (and makes q⁺ unit even if q was not).
    return out / np.sqrt(np.sum(out * out, axis=-1))[..., None]


def _integrate_one(q: FloatArray, w: FloatArray, dt: float) -> FloatArray:
    """qintegrate for one real quaternion: Python floats and scalar ufuncs, performing the
    batch path's operations in the same order (bitwise equal, tested), with less
    per-call overhead."""
    hh = 0.5 * dt
    v1, v2, v3 = (hh * x for x in w.tolist())
    a2 = v1 * v1 + v2 * v2 + v3 * v3
    if abs(a2) < _SMALL * _SMALL:
        k = 1.0 - a2 / 6.0 + a2 * a2 / 120.0
    else:
        ang = math.sqrt(a2)
        k = float(np.sin(ang)) / ang
    e = np.array((float(np.cos(math.sqrt(a2))), k * v1, k * v2, k * v3))
    out = _mul(q, e)
    o0, o1, o2, o3 = out.tolist()
    return out / math.sqrt(o0 * o0 + o1 * o1 + o2 * o2 + o3 * o3)
