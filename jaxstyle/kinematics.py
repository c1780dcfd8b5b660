"""Forward kinematics over a skeleton tree, vectorised by tree depth.

``fk`` is a pure function of arrays and a static ``parents`` tuple. It handles
every joint of one tree depth in one gather-and-multiply, so a 31-joint CMU
skeleton costs 9 vectorised steps instead of 31 unrolled ones; under JAX the
levels run in one ``lax.scan``, which keeps the compile time of the gradient
to a couple of seconds (see ``bench/bench_fk.py``). Like ``quat``, it computes
in NumPy when given only NumPy arrays.
"""

from __future__ import annotations

import functools
from typing import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from jaxstyle import quat
from jaxstyle.quat import Array, _xp


@functools.lru_cache(maxsize=None)
def _levels(parents: tuple[int, ...]) -> tuple[tuple[tuple[int, ...], tuple[int, ...]], ...]:
    """Groups joints by depth: for each level, (joint indices, parent slots).

    Every parent of a depth-d joint has depth d-1; its slot is its position
    within level d-1, where ``fk`` finds the parent's global transform.
    """
    n = len(parents)
    depth = [0] * n
    for j, p in enumerate(parents):
        if p >= j:
            raise ValueError(
                f"parents must list every parent before its child; joint {j} has parent {p}")
        depth[j] = 0 if p < 0 else depth[p] + 1
    slot = {}
    levels = []
    for d in range(max(depth) + 1 if n else 0):
        joints = tuple(j for j in range(n) if depth[j] == d)
        parent_slots = tuple(slot[parents[j]] for j in joints) if d > 0 else ()
        levels.append((joints, parent_slots))
        slot = {j: k for k, j in enumerate(joints)}
    return tuple(levels)


@functools.lru_cache(maxsize=None)
def _inverse_order(parents: tuple[int, ...]) -> tuple[int, ...]:
    order = [j for joints, _ in _levels(parents) for j in joints]
    inverse = [0] * len(order)
    for position, j in enumerate(order):
        inverse[j] = position
    return tuple(inverse)


def fk(local_rotations: Array, local_positions: Array, parents: Sequence[int],
       *, unroll: bool = False) -> tuple[Array, Array]:
    """Global rotations [..., J, 4] and positions [..., J, 3] of a skeleton.

    Args:
      local_rotations: [..., J, 4] unit quaternions, each joint relative to its parent.
      local_positions: [..., J, 3] each joint's translation in its parent's frame
        (the bone offset, or the joint's position channels); for a root, its
        world position. Broadcasts against the rotations.
      parents: the parent index of every joint, -1 for a root; parents come
        before their children. Pass a tuple: it is static under ``jit``.
      unroll: JAX only. False (default) runs the tree levels in one
        ``lax.scan`` over levels padded to the widest one: the gradient
        compiles in about 2 s. True writes one step per level: about twice
        as fast to run, about three times slower to compile. NumPy inputs
        always take the unrolled path.
    """
    parents = tuple(int(p) for p in parents)
    xp = _xp(local_rotations, local_positions)
    local_positions = xp.broadcast_to(local_positions, local_rotations.shape[:-1] + (3,))
    if xp is np or unroll or len(_levels(parents)) < 2:
        return _fk_unrolled(local_rotations, local_positions, parents, xp)
    return _fk_scan(local_rotations, local_positions, parents)


def _fk_unrolled(local_rotations, local_positions, parents, xp):
    rotations, positions = [], []
    for level, (joints, parent_slots) in enumerate(_levels(parents)):
        idx = xp.asarray(joints)
        lrot = xp.take(local_rotations, idx, axis=-2)
        lpos = xp.take(local_positions, idx, axis=-2)
        if level == 0:
            rotations.append(lrot)
            positions.append(lpos)
            continue
        slots = xp.asarray(parent_slots)
        prot = xp.take(rotations[-1], slots, axis=-2)
        ppos = xp.take(positions[-1], slots, axis=-2)
        rotations.append(quat.mul(prot, lrot))
        positions.append(ppos + quat.mul_vec(prot, lpos))
    inverse = xp.asarray(_inverse_order(parents))
    grot = xp.take(xp.concatenate(rotations, axis=-2), inverse, axis=-2)
    gpos = xp.take(xp.concatenate(positions, axis=-2), inverse, axis=-2)
    return grot, gpos


@functools.lru_cache(maxsize=None)
def _padded_levels(parents: tuple[int, ...]):
    """Levels padded to the widest: joint ids [L, W], parent slots [L, W], and where each joint lands in L*W."""
    levels = _levels(parents)
    width = max(len(joints) for joints, _ in levels)
    joint_ids = np.zeros((len(levels), width), np.int32)
    slots = np.zeros((len(levels), width), np.int32)
    flat = np.zeros(len(parents), np.int32)
    for level, (joints, parent_slots) in enumerate(levels):
        joint_ids[level, :len(joints)] = joints
        if level:
            slots[level, :len(joints)] = parent_slots
        for k, j in enumerate(joints):
            flat[j] = level * width + k
    return joint_ids, slots, flat


def _fk_scan(local_rotations, local_positions, parents):
    joint_ids, slots, flat = _padded_levels(parents)
    num_levels, width = joint_ids.shape
    batch = local_rotations.shape[:-2]

    def by_level(x):  # [..., J, C] -> [L, ..., W, C]
        x = jnp.take(x, jnp.asarray(joint_ids.reshape(-1)), axis=-2)
        return jnp.moveaxis(x.reshape(batch + (num_levels, width, x.shape[-1])), -3, 0)

    lrot, lpos = by_level(local_rotations), by_level(local_positions)

    def level_step(parent, inputs):
        parent_rot, parent_pos = parent
        rot, pos, slot = inputs
        prot = jnp.take(parent_rot, slot, axis=-2)
        ppos = jnp.take(parent_pos, slot, axis=-2)
        out = (quat.mul(prot, rot), ppos + quat.mul_vec(prot, pos))
        return out, out

    _, (rots, poss) = jax.lax.scan(level_step, (lrot[0], lpos[0]),
                                   (lrot[1:], lpos[1:], jnp.asarray(slots[1:])))

    def by_joint(first, rest):  # [L, ..., W, C] -> [..., J, C]
        x = jnp.concatenate([first[None], rest], axis=0)
        x = jnp.moveaxis(x, 0, -3).reshape(batch + (num_levels * width, x.shape[-1]))
        return jnp.take(x, jnp.asarray(flat), axis=-2)

    return by_joint(lrot[0], rots), by_joint(lpos[0], poss)


def fk_positions(local_rotations: Array, local_positions: Array,
                 parents: Sequence[int], *, unroll: bool = False) -> Array:
    """World positions [..., J, 3] of a skeleton (``fk`` without the rotations)."""
    return fk(local_rotations, local_positions, parents, unroll=unroll)[1]


def to_local(global_rotations: Array, parents: Sequence[int]) -> Array:
    """Local rotations [..., J, 4] from global rotations [..., J, 4] (inverse of the rotation part of ``fk``)."""
    xp = _xp(global_rotations)
    parents = tuple(int(p) for p in parents)
    parent_idx = xp.asarray([max(p, 0) for p in parents])
    parent_rot = xp.take(global_rotations, parent_idx, axis=-2)
    is_root = xp.asarray([p < 0 for p in parents])[:, None]
    parent_rot = xp.where(is_root, xp.asarray([1.0, 0.0, 0.0, 0.0], dtype=global_rotations.dtype),
                          parent_rot)
    return quat.mul(quat.inv(parent_rot), global_rotations)
