"""Forward kinematics over a skeleton tree, vectorised by tree depth.

``fk`` is a pure function of arrays and a static ``parents`` tuple. It handles
every joint of one tree depth in one gather-and-multiply, so a 31-joint CMU
skeleton costs 9 vectorised steps instead of 31 unrolled ones; under JAX the
levels run in one ``lax.scan``, which keeps the compile time of the gradient
to a couple of seconds (see ``bench/bench_fk.py``). Like ``quat``, it computes
in NumPy when given only NumPy arrays.
"""

from __future__ import annotations

import dataclasses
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


# -- inverse kinematics -----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class IKResult:
    """Joint rotations recovered from target positions, and how well they reach them.

    rotations: [F, J, 4] local unit quaternions (unrolled over time).
    root_positions: [F, 3] world positions of the root.
    errors: [F, K] distance of each target point from its target, in input units.
    """

    rotations: np.ndarray
    root_positions: np.ndarray
    errors: np.ndarray


def target_points(rotations: Array, local_positions: Array, parents: Sequence[int],
                  joints: Sequence[int], points: Array) -> Array:
    """World positions [..., K, 3] of points fixed in joint frames: joint k's position plus its rotated point k."""
    grot, gpos = fk(rotations, local_positions, parents)
    idx = jnp.asarray(joints)
    return jnp.take(gpos, idx, axis=-2) + quat.mul_vec(jnp.take(grot, idx, axis=-2), points)


def inverse_kinematics(targets: np.ndarray, init_rotations: np.ndarray, local_positions: np.ndarray,
                       parents: Sequence[int], joints: Sequence[int], points: np.ndarray | None = None,
                       *, scale: float, steps: int = 200, learning_rate: float = 0.02,
                       smoothness: float = 0.1, prior: float = 1e-3, method: str = "lbfgs") -> IKResult:
    """Local rotations and root positions whose FK puts joint points on the targets.

    Gradient descent through ``fk`` on one whole clip at once: optax's L-BFGS
    with line search (default; a warm start that already fits stays put), or
    Adam with a cosine-decayed step (``method="adam"``, give it ~600 steps;
    ``learning_rate`` is its first step). The bone lengths stay those
    of the skeleton (``local_positions``); only rotations and the root
    translation move. Rotations are free 4-vectors normalised inside FK, with
    a penalty that keeps their length near one.

    Args:
      targets: [F, K, 3] target positions.
      init_rotations: [F, J, 4] warm start (for example the content clip's own rotations).
      local_positions: [F, J, 3] local translations; the root's row is the start of its trajectory.
      parents: parent of every joint.
      joints: for each target, the joint it belongs to.
      points: [K, 3] the target's point in its joint's frame (zeros: the joint itself).
      scale: a length that makes errors unitless (the skeleton's height).
      smoothness: weight of the squared second difference over time of the rotations
        and of the root trajectory (per unit height).
      prior: weight of staying near the warm start (keeps twists and joints
        without targets where the warm start had them).
      method: "adam" or "lbfgs".
    """
    if method not in ("adam", "lbfgs"):
        raise ValueError(f"method must be 'adam' or 'lbfgs', got {method!r}")
    targets = np.asarray(targets, np.float32)
    frames, k = targets.shape[:2]
    if init_rotations.shape[0] != frames or local_positions.shape[0] != frames:
        raise ValueError(f"targets have {frames} frames, the warm start {init_rotations.shape[0]} and the "
                         f"translations {local_positions.shape[0]}")
    points = np.zeros((k, 3), np.float32) if points is None else np.asarray(points, np.float32)
    parents = tuple(int(p) for p in parents)
    joints = tuple(int(j) for j in joints)
    q0 = quat.unroll(quat.normalize(np.asarray(init_rotations, np.float64)), axis=0).astype(np.float32)
    lpos = np.asarray(local_positions, np.float32)
    roots = tuple(j for j, p in enumerate(parents) if p < 0)
    result = _solve_ik(jnp.asarray(targets), jnp.asarray(q0), jnp.asarray(lpos), jnp.asarray(points),
                       jnp.float32(scale), parents=parents, joints=joints, roots=roots, steps=int(steps),
                       learning_rate=float(learning_rate), smoothness=float(smoothness), prior=float(prior),
                       method=method)
    rot, lpos_out, errors = (np.asarray(x) for x in result)
    rotations = quat.unroll(quat.normalize(rot.astype(np.float64)), axis=0)
    return IKResult(rotations=rotations, root_positions=lpos_out[:, roots[0]].astype(np.float64),
                    errors=errors.astype(np.float64))


@functools.partial(jax.jit, static_argnames=("parents", "joints", "roots", "steps", "learning_rate",
                                             "smoothness", "prior", "method"))
def _solve_ik(targets, q0, lpos, points, scale, *, parents, joints, roots, steps, learning_rate,
              smoothness, prior, method):
    import optax  # imported here so that FK users do not pay for optax

    root_idx = jnp.asarray(roots)

    def unpack(params):
        rot = quat.normalize(params["rot"])
        root = lpos[:, root_idx] + scale * params["root"]
        return rot, lpos.at[:, root_idx].set(root)

    # Sums over frames (not means), so that a parameter's gradient does not shrink with the clip's
    # length; with Adam's eps this keeps a warm start that already fits from drifting on float noise.
    def loss_fn(params):
        rot, local = unpack(params)
        reached = target_points(rot, local, parents, joints, points)
        loss = jnp.sum((reached - targets) ** 2) / scale ** 2
        if smoothness and rot.shape[0] > 2:
            acc = rot[2:] - 2 * rot[1:-1] + rot[:-2]
            root_acc = params["root"][2:] - 2 * params["root"][1:-1] + params["root"][:-2]
            loss += smoothness * (jnp.sum(acc ** 2) + jnp.sum(root_acc ** 2))
        if prior:
            loss += prior * jnp.sum((rot - q0) ** 2)
        return loss

    def objective(params):  # unit quaternion length is free in FK; pin it so the problem is well posed
        return loss_fn(params) + jnp.sum((jnp.sum(params["rot"] ** 2, -1) - 1.0) ** 2)

    params = {"rot": q0, "root": jnp.zeros(lpos[:, root_idx].shape, lpos.dtype)}
    if method == "lbfgs":
        tx = optax.lbfgs()
        value_and_grad = optax.value_and_grad_from_state(objective)

        def step(carry, _):
            params, opt_state = carry
            value, grads = value_and_grad(params, state=opt_state)
            updates, opt_state = tx.update(grads, opt_state, params, value=value, grad=grads,
                                           value_fn=objective)
            return (optax.apply_updates(params, updates), opt_state), None
    else:
        tx = optax.adam(optax.cosine_decay_schedule(learning_rate, max(steps, 1), alpha=0.01), eps=1e-6)

        def step(carry, _):
            params, opt_state = carry
            grads = jax.grad(objective)(params)
            updates, opt_state = tx.update(grads, opt_state, params)
            return (optax.apply_updates(params, updates), opt_state), None

    (params, _), _ = jax.lax.scan(step, (params, tx.init(params)), None, length=steps)
    rot, local = unpack(params)
    errors = jnp.linalg.norm(target_points(rot, local, parents, joints, points) - targets, axis=-1)
    return rot, local, errors
