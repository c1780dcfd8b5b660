"""Forward kinematics over a skeleton tree, vectorised by tree depth, and inverse kinematics through it.

``fk`` handles every joint of one tree depth in one gather-and-multiply, so a 31-joint CMU skeleton costs 9
vectorised steps instead of 31 (``bench/bench_fk.py``). Like ``quat``, it computes in NumPy when given only NumPy
arrays.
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

    Every parent of a depth-d joint has depth d-1; its slot is its position within level d-1, where ``fk`` finds the
    parent's global transform.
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
    inverse = xp.asarray(np.argsort([j for joints, _ in _levels(parents) for j in joints]))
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


def _anchors(parents: tuple[int, ...], joints: tuple[int, ...], points: np.ndarray) -> list[list[int]]:
    """For each joint, the targets that its rotation moves first: the nearest targeted points below it.

    A joint whose own position is a target (point zero) stops the walk down its
    branch: the joints below it are fitted by that joint's rotation, not by its parent's.
    """
    n = len(parents)
    stops = {j for j, p in zip(joints, points) if not np.any(p)}
    children = [[c for c in range(n) if parents[c] == j] for j in range(n)]
    out = []
    for j in range(n):
        found = [k for k, (t, p) in enumerate(zip(joints, points)) if t == j and np.any(p)]
        stack = list(children[j])
        while stack:
            c = stack.pop()
            found += [k for k, (t, p) in enumerate(zip(joints, points)) if t == c and (not np.any(p) or c not in stops)]
            if c not in stops:
                stack += children[c]
        out.append(sorted(found))
    return out


def _wahba(source: np.ndarray, target: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Rotations [F, 3, 3] taking vectors source [F, K, 3] closest onto target [F, K, 3] (weights [F, K]).

    A small pull towards the identity makes a single vector well posed: it is turned onto its target by the shortest
    arc, its twist kept.
    """
    b = np.einsum("fk,fki,fkj->fij", weights, target, source)
    scale = np.einsum("fk,fk->f", weights, np.linalg.norm(source, axis=-1) * np.linalg.norm(target, axis=-1))
    b = b + 1e-3 * (scale + 1e-12)[:, None, None] * np.eye(3)
    u, _, vt = np.linalg.svd(b)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ (np.eye(3) * np.stack([np.ones_like(d), np.ones_like(d), d], -1)[:, None, :]) @ vt


def fit_rotations(targets: np.ndarray, init_rotations: np.ndarray, local_positions: np.ndarray,
                  parents: Sequence[int], joints: Sequence[int], points: np.ndarray,
                  weights: np.ndarray | None = None) -> np.ndarray:
    """A closed-form warm start for ``inverse_kinematics``: local rotations [F, J, 4] (NumPy).

    Joint by joint from the root down, each joint's rotation is turned so that the nearest targeted points below it
    point at their targets (the best rotation of Wahba's problem, by SVD); joints below keep their local rotations
    from `init_rotations` until their turn. Bone lengths are those of the skeleton, so only the lengths of the
    targets are left for the iterative solver to reconcile.
    """
    parents = tuple(int(p) for p in parents)
    joints = tuple(int(j) for j in joints)
    points = np.asarray(points, np.float64)
    targets = np.asarray(targets, np.float64)
    weights = np.ones(targets.shape[:2]) if weights is None else np.asarray(weights, np.float64)
    rotations = quat.normalize(np.asarray(init_rotations, np.float64)).copy()
    grot, gpos = fk(rotations, np.asarray(local_positions, np.float64), parents)
    idx = np.asarray(joints)
    below = _subtrees(parents)
    for j, anchor in enumerate(_anchors(parents, joints, points)):
        if not anchor:
            continue
        reached = gpos[:, idx[anchor]] + quat.mul_vec(grot[:, idx[anchor]], points[anchor])
        pivot = gpos[:, j:j + 1]
        if len(anchor) == 1:  # the shortest arc (what _wahba tends to for one vector), much cheaper
            turn = quat.between(reached[:, 0] - pivot[:, 0], targets[:, anchor[0]] - pivot[:, 0])
        else:
            turn = quat.from_matrix(_wahba(reached - pivot, targets[:, anchor] - pivot, weights[:, anchor]))
        parent_rot = grot[:, parents[j]] if parents[j] >= 0 else quat.identity((len(turn),), np.float64)
        sub = below[j]  # the joint and everything below it turn about the joint
        grot[:, sub] = quat.mul(turn[:, None], grot[:, sub])
        gpos[:, sub] = pivot + quat.mul_vec(turn[:, None], gpos[:, sub] - pivot)
        rotations[:, j] = quat.mul(quat.inv(parent_rot), grot[:, j])
    return rotations


@functools.lru_cache(maxsize=None)
def _subtrees(parents: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """For each joint, the indices of the joint and all its descendants."""
    below = [[j] for j in range(len(parents))]
    for j in reversed(range(len(parents))):
        if parents[j] >= 0:
            below[parents[j]] += below[j]
    return tuple(np.asarray(sorted(b)) for b in below)


def bucket_frames(frames: int, minimum: int = 32) -> int:
    """The frame count an IK problem is padded to: a quarter-octave step, so one compile serves many lengths."""
    if frames <= minimum:
        return minimum
    step = 2 ** (int(np.log2(frames)) - 2)
    return -(-frames // step) * step


def inverse_kinematics(targets: np.ndarray, init_rotations: np.ndarray, local_positions: np.ndarray,
                       parents: Sequence[int], joints: Sequence[int], points: np.ndarray | None = None,
                       *, scale: float, steps: int = 200, weights: np.ndarray | None = None,
                       smoothness: float = 0.1, prior: float = 1e-3) -> IKResult:
    """Local rotations and root positions whose FK puts joint points on the targets.

    Gradient descent through ``fk`` on one whole clip at once (optax's L-BFGS with line search), returning its
    best iterate, so a warm start that already fits stays put. The bone lengths stay the skeleton's; only the
    rotations (free 4-vectors normalised inside FK, their length held near one) and the root translation move. The
    clip is padded to ``bucket_frames`` frames (weight zero), so clips of similar lengths share one compile.

    Args:
      targets [F, K, 3]; init_rotations [F, J, 4], the warm start (e.g. ``fit_rotations``);
      local_positions [F, J, 3], the root's row the start of its trajectory; joints: each target's joint;
      points [K, 3]: each target's point in its joint's frame (default zeros: the joint itself);
      scale: a length that makes errors unitless (the skeleton's height); weights [F, K] of the squared
      errors (default ones); smoothness: weight of the squared second differences over time of the
      rotations and the root path; prior: weight of staying near the warm start (keeps twists and
      joints without targets). Raises ValueError when the frame counts or the weights' shape disagree.
    """
    targets = np.asarray(targets, np.float32)
    frames, k = targets.shape[:2]
    if init_rotations.shape[0] != frames or local_positions.shape[0] != frames:
        raise ValueError(f"targets have {frames} frames, the warm start {init_rotations.shape[0]} and the "
                         f"translations {local_positions.shape[0]}")
    weights = np.ones((frames, k), np.float32) if weights is None else np.asarray(weights, np.float32)
    if weights.shape != (frames, k):
        raise ValueError(f"weights have shape {weights.shape}, the targets need ({frames}, {k})")
    points = np.zeros((k, 3), np.float32) if points is None else np.asarray(points, np.float32)
    parents = tuple(int(p) for p in parents)
    joints = tuple(int(j) for j in joints)
    q0 = quat.unroll(quat.normalize(np.asarray(init_rotations, np.float64)), axis=0).astype(np.float32)
    padded = bucket_frames(frames)

    def pad(x):
        return np.concatenate([x, np.repeat(x[-1:], padded - frames, axis=0)]) if padded > frames else x

    roots = tuple(j for j, p in enumerate(parents) if p < 0)
    weights = np.concatenate([weights, np.zeros((padded - frames, k), np.float32)])
    # NumPy in: jit transfers them without compiling a conversion per shape
    arrays = [pad(x) for x in (targets, q0, np.asarray(local_positions, np.float32))]
    scalars = [np.int32(frames), np.int32(steps)] + [np.float32(x) for x in (smoothness, prior)]
    result = _solve_ik(*arrays, weights, points, np.float32(scale), *scalars,
                       parents=parents, joints=joints, roots=roots)
    rot, lpos_out, errors = (np.asarray(x)[:frames] for x in result)
    rotations = quat.unroll(quat.normalize(rot.astype(np.float64)), axis=0)
    return IKResult(rotations=rotations, root_positions=lpos_out[:, roots[0]].astype(np.float64),
                    errors=errors.astype(np.float64))


@functools.partial(jax.jit, static_argnames=("parents", "joints", "roots"))
def _solve_ik(targets, q0, lpos, weights, points, scale, frames, steps, smoothness, prior, *,
              parents, joints, roots):
    """The solver on a padded clip: frames (the real ones), steps and the weights are traced, so changing
    them does not recompile; frames past `frames` take no part in the smoothness terms."""
    import optax  # imported here so that FK users do not pay for optax

    root_idx = jnp.asarray(roots)
    smooth_mask = (jnp.arange(targets.shape[0] - 2) + 2 < frames)[:, None, None].astype(targets.dtype)

    def unpack(params):
        rot = quat.normalize(params["rot"])
        root = lpos[:, root_idx] + scale * params["root"]
        return rot, lpos.at[:, root_idx].set(root)

    # Sums over frames (not means), so that a parameter's gradient does not shrink with the clip's length.
    def objective(params):
        rot, local = unpack(params)
        reached = target_points(rot, local, parents, joints, points)
        loss = jnp.sum(weights * jnp.sum((reached - targets) ** 2, axis=-1)) / scale ** 2
        acc = rot[2:] - 2 * rot[1:-1] + rot[:-2]
        root_acc = params["root"][2:] - 2 * params["root"][1:-1] + params["root"][:-2]
        loss += smoothness * (jnp.sum(smooth_mask * acc ** 2) + jnp.sum(smooth_mask * root_acc ** 2))
        loss += prior * jnp.sum((rot - q0) ** 2)
        # unit quaternion length is free in FK; pin it so the problem is well posed
        return loss + jnp.sum((jnp.sum(params["rot"] ** 2, -1) - 1.0) ** 2)

    params = {"rot": q0, "root": jnp.zeros(lpos[:, root_idx].shape, lpos.dtype)}
    tx = optax.lbfgs()
    value_and_grad = optax.value_and_grad_from_state(objective)

    def keep_best(best, params, value):
        better = value < best[1]  # False for NaN: a step that breaks down never replaces a good iterate
        return jax.tree.map(lambda b, p: jnp.where(better, p, b), best[0], params), jnp.where(better, value, best[1])

    def step(_, carry):
        params, opt_state, best = carry
        value, grads = value_and_grad(params, state=opt_state)
        best = keep_best(best, params, value)
        updates, opt_state = tx.update(grads, opt_state, params, value=value, grad=grads, value_fn=objective)
        return optax.apply_updates(params, updates), opt_state, best

    # The best iterate, not the last: once the fit is exact to float precision, L-BFGS's curvature pairs are
    # rounding noise, and further steps can wander off or turn into NaN.
    best = (params, jnp.asarray(jnp.inf, targets.dtype))
    params, _, best = jax.lax.fori_loop(0, steps, step, (params, tx.init(params), best))
    params, _ = keep_best(best, params, objective(params))
    rot, local = unpack(params)
    errors = jnp.linalg.norm(target_points(rot, local, parents, joints, points) - targets, axis=-1)
    return rot, local, errors
