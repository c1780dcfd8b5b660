"""Quaternion maths: wxyz on the last axis, any leading batch axes.

Given only NumPy inputs a function computes in NumPy (float64 stays float64); given any JAX array it uses
``jax.numpy`` and is safe under ``jit``, ``vmap`` and ``grad`` (square roots are masked with the double-``where``
trick, so gradients stay finite at the identity and at 180°).

Euler angles follow BVH: for ``order="zyx"``, ``e[..., 0..2]`` rotate about z, y, x and compose as ``R = Rz @ Ry @
Rx`` (intrinsic), SciPy's ``Rotation.from_euler("ZYX", e)``. Only the six Tait-Bryan orders exist: a BVH joint
cannot repeat a channel.
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
import numpy as np

Array = Any  # a numpy.ndarray or a jax.Array

_AXES = {"x": 0, "y": 1, "z": 2}
EULER_ORDERS = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx")


def _xp(*arrays: Array):
    """The array namespace of the inputs: NumPy if all are NumPy, else jax.numpy."""
    for a in arrays:
        if not isinstance(a, (np.ndarray, np.generic, float, int)):
            return jnp
    return np


def _check_order(order: str) -> str:
    order = order.lower()
    if order not in EULER_ORDERS:
        raise ValueError(
                f"unknown Euler order {order!r}; expected one of {', '.join(EULER_ORDERS)}")
    return order


def identity(shape: tuple[int, ...] = (), dtype=np.float32) -> np.ndarray:
    """Identity quaternions of shape [*shape, 4]."""
    q = np.zeros(tuple(shape) + (4,), dtype=dtype)
    q[..., 0] = 1.0
    return q


def mul(a: Array, b: Array) -> Array:
    """Hamilton product a·b of [..., 4] quaternions (broadcasting)."""
    xp = _xp(a, b)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return xp.stack([
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def inv(q: Array) -> Array:
    """Inverse of unit quaternions [..., 4] (the conjugate)."""
    xp = _xp(q)
    return q * xp.asarray([1.0, -1.0, -1.0, -1.0], dtype=q.dtype)


def mul_vec(q: Array, v: Array) -> Array:
    """Rotates vectors v [..., 3] by unit quaternions q [..., 4]."""
    xp = _xp(q, v)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * xp.cross(u, v)
    return v + w * t + xp.cross(u, t)


def _safe_norm(x: Array) -> Array:
    """Euclidean norm [..., 1] over the last axis whose gradient is finite (zero) at x = 0."""
    xp = _xp(x)
    sq = xp.sum(x * x, axis=-1, keepdims=True)
    positive = sq > 0
    return xp.where(positive, xp.sqrt(xp.where(positive, sq, 1.0)), 0.0)


def normalize(q: Array, eps: float = 1e-8) -> Array:
    """Scales [..., 4] quaternions to unit length (gradient-safe at zero)."""
    xp = _xp(q)
    return q / xp.maximum(_safe_norm(q), eps)


def abs(q: Array) -> Array:  # noqa: A001  (Holden's name: the w >= 0 hemisphere)
    """The same rotations with w >= 0 (q and -q are the same rotation)."""
    xp = _xp(q)
    return xp.where(q[..., :1] < 0, -q, q)


def unroll(q: Array, axis: int = 0) -> Array:
    """Flips signs along `axis` (time) so consecutive quaternions stay in one hemisphere."""
    q = np.asarray(q)
    q = np.moveaxis(q, axis, 0).copy()
    for t in range(1, q.shape[0]):
        flip = np.sum(q[t] * q[t - 1], axis=-1, keepdims=True) < 0
        q[t] = np.where(flip, -q[t], q[t])
    return np.moveaxis(q, 0, axis)


def from_axis_angle(axis: Array, angle: Array) -> Array:
    """Quaternions [..., 4] from unit axes [..., 3] and angles [...] in radians."""
    xp = _xp(axis, angle)
    half = 0.5 * xp.asarray(angle)
    return xp.concatenate([xp.cos(half)[..., None], xp.sin(half)[..., None] * axis], axis=-1)


def _about_axis(angle: Array, axis_index: int, xp) -> Array:
    half = 0.5 * angle
    zero = xp.zeros_like(half)
    parts = [xp.cos(half), zero, zero, zero]
    parts[1 + axis_index] = xp.sin(half)
    return xp.stack(parts, axis=-1)


def from_euler(e: Array, order: str = "zyx") -> Array:
    """Quaternions [..., 4] from Euler angles [..., 3] in radians, composed in `order`."""
    order = _check_order(order)
    xp = _xp(e)
    q0 = _about_axis(e[..., 0], _AXES[order[0]], xp)
    q1 = _about_axis(e[..., 1], _AXES[order[1]], xp)
    q2 = _about_axis(e[..., 2], _AXES[order[2]], xp)
    return mul(mul(q0, q1), q2)


def to_euler(q: Array, order: str = "zyx") -> Array:
    """Euler angles [..., 3] in radians (composed in `order`) of unit quaternions [..., 4].

    The first and last angles lie in (-pi, pi], the middle one in [-pi/2, pi/2]. At gimbal lock the last angle is
    set to zero.
    """
    order = _check_order(order)
    xp = _xp(q)
    # An intrinsic sequence (a, b, c) equals the extrinsic sequence (c, b, a);
    # solve the extrinsic one (Bernardes & Viollet 2022) and reverse the angles.
    i, j, k = (_AXES[c] for c in reversed(order))
    sign = float((i - j) * (j - k) * (k - i) / 2)
    w, v = q[..., 0], [q[..., 1], q[..., 2], q[..., 3]]
    a, b, c, d = w - v[j], v[i] + v[k] * sign, v[j] + w, v[k] * sign - v[i]
    middle = 2.0 * xp.arctan2(xp.hypot(c, d), xp.hypot(a, b))
    half_sum = xp.arctan2(b, a)
    half_diff = xp.arctan2(d, c)
    # Gimbal lock: the middle angle is so close to 0 (or pi) that only the sum (or difference) of
    # the outer angles is defined; then the last angle is set to zero. Below the threshold the
    # general formula and the locked one differ by up to about threshold * pi / 2 in the rotation,
    # so the threshold follows the precision: 1e-6 would cost float64 round trips 1e-7.
    eps = 1e-12 if middle.dtype == np.float64 else 1e-6
    locked_low = xp.abs(middle) < eps
    locked_high = xp.abs(middle - np.pi) < eps
    first = xp.where(locked_low, 2.0 * half_sum,
                                      xp.where(locked_high, -2.0 * half_diff, half_sum - half_diff))
    last = xp.where(locked_low | locked_high, 0.0 * first, half_sum + half_diff) * sign
    middle = middle - np.pi / 2
    first = (first + np.pi) % (2 * np.pi) - np.pi
    last = (last + np.pi) % (2 * np.pi) - np.pi
    # Extrinsic angles (first, middle, last) -> intrinsic order reversed.
    return xp.stack([last, middle, first], axis=-1)


def to_matrix(q: Array) -> Array:
    """Rotation matrices [..., 3, 3] of unit quaternions [..., 4]: ``to_matrix(q) @ v == mul_vec(q, v)``."""
    xp = _xp(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return xp.stack([xp.stack(row, axis=-1) for row in rows], axis=-2)


def from_matrix(m: Array) -> Array:
    """Unit quaternions [..., 4] (w >= 0) of rotation matrices [..., 3, 3].

    Computes the four candidate solutions and keeps, per element, the one with the largest diagonal term
    (numerically stable, no branch under jit).
    """
    xp = _xp(m)
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    candidates = xp.stack([
            xp.stack([1 + m00 + m11 + m22, m21 - m12, m02 - m20, m10 - m01], axis=-1),
            xp.stack([m21 - m12, 1 + m00 - m11 - m22, m01 + m10, m02 + m20], axis=-1),
            xp.stack([m02 - m20, m01 + m10, 1 - m00 + m11 - m22, m12 + m21], axis=-1),
            xp.stack([m10 - m01, m02 + m20, m12 + m21, 1 - m00 - m11 + m22], axis=-1),
    ], axis=-2)  # [..., 4, 4]: row r has 4*q_r*q as its entries
    diag = xp.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                                      1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=-1)
    best = xp.argmax(diag, axis=-1)
    chosen = xp.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    return abs(normalize(chosen))


def between(u: Array, v: Array) -> Array:
    """The shortest-arc unit quaternions [..., 4] rotating directions u onto v [..., 3]."""
    xp = _xp(u, v)
    u = u / xp.maximum(_safe_norm(u), 1e-12)
    v = v / xp.maximum(_safe_norm(v), 1e-12)
    w = 1.0 + xp.sum(u * v, axis=-1, keepdims=True)
    axis = xp.cross(u, v)
    # Opposite directions: any axis orthogonal to u.
    opposite = w[..., 0] < 1e-8
    ortho = xp.cross(u, xp.broadcast_to(xp.asarray([1.0, 0.0, 0.0], dtype=u.dtype), u.shape))
    ortho = xp.where(_safe_norm(ortho) < 1e-6,
                                      xp.cross(u, xp.broadcast_to(xp.asarray([0.0, 1.0, 0.0], dtype=u.dtype), u.shape)),
                                      ortho)
    q = xp.concatenate([w, axis], axis=-1)
    q = xp.where(opposite[..., None], xp.concatenate([0.0 * w, ortho], axis=-1), q)
    return normalize(q)
