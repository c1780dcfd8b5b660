"""Forward kinematics: values against an independent NumPy FK, jit/vmap/grad behaviour."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaxstyle import kinematics, quat, skeleton
from reference_fk import world_positions as reference_positions

PARENTS = skeleton.MODEL_PARENTS


def _random_pose(rng, frames, joints, degrees=60.0):
    euler = rng.uniform(-degrees, degrees, (frames, joints, 3))
    offsets = rng.normal(size=(joints, 3))
    root = rng.normal(size=(frames, 3)) * 10
    return euler, offsets, root


def _reference(euler, offsets, root, parents):
    frames, joints = euler.shape[:2]
    channels = [("Xposition", "Yposition", "Zposition") * (j == 0) + ("Zrotation", "Yrotation", "Xrotation")
                for j in range(joints)]
    values = np.concatenate([root] + [euler[:, j] for j in range(joints)], axis=1)
    return reference_positions([str(j) for j in range(joints)], parents, offsets, channels, values)


def _local(euler, offsets, root):
    rot = quat.from_euler(np.radians(euler), "zyx")
    lpos = np.broadcast_to(offsets, euler.shape[:2] + (3,)).copy()
    lpos[:, 0] = root
    return rot, lpos


def test_fk_matches_independent_numpy_fk():
    rng = np.random.default_rng(0)
    euler, offsets, root = _random_pose(rng, 40, 21)
    rot, lpos = _local(euler, offsets, root)
    want = _reference(euler, offsets, root, PARENTS)
    got_rot, got = kinematics.fk(rot, lpos, PARENTS)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    got32 = jax.jit(kinematics.fk_positions, static_argnums=2)(
        jnp.asarray(rot, jnp.float32), jnp.asarray(lpos, jnp.float32), PARENTS)
    np.testing.assert_allclose(got32, want, rtol=1e-4, atol=1e-4)
    # Global rotations are the product of the chain.
    r = Rotation.from_quat(got_rot[7, 4], scalar_first=True).as_matrix()
    chain = np.eye(3)
    for j in (0, 1, 2, 3, 4):
        chain = chain @ Rotation.from_quat(rot[7, j], scalar_first=True).as_matrix()
    np.testing.assert_allclose(r, chain, atol=1e-12)


@pytest.mark.parametrize("parents", [skeleton.MODEL_PARENTS, skeleton.SOURCE_PARENTS, (-1,), (-1, 0, -1, 2)])
def test_scan_and_unrolled_paths_agree(parents):
    rng = np.random.default_rng(11)
    euler, offsets, root = _random_pose(rng, 6, len(parents))
    rot, lpos = _local(euler, offsets, root)
    want_rot, want_pos = kinematics.fk(rot, lpos, parents)
    for unroll in (False, True):
        got_rot, got_pos = jax.jit(lambda r, p: kinematics.fk(r, p, parents, unroll=unroll))(
            jnp.asarray(rot, jnp.float32), jnp.asarray(lpos, jnp.float32))
        np.testing.assert_allclose(got_pos, want_pos, atol=1e-4 * np.abs(want_pos).max())
        np.testing.assert_allclose(np.abs(np.sum(np.asarray(got_rot) * want_rot, -1)), 1.0, atol=1e-5)


def test_fk_accepts_unsorted_depths_and_several_roots():
    parents = (-1, 0, -1, 2, 1, 3, 0)
    rng = np.random.default_rng(1)
    euler, offsets, root = _random_pose(rng, 5, len(parents))
    rot, lpos = _local(euler, offsets, root)
    lpos[:, 2] = root * 0.5  # the second root's world position
    want = np.zeros((5, len(parents), 3))
    for j, p in enumerate(parents):
        want[:, j] = lpos[:, j] if p < 0 else None
    # Reference: per joint chain walk.
    for f in range(5):
        for j in range(len(parents)):
            chain, r, p = [], j, parents[j]
            while r >= 0:
                chain.append(r)
                r = parents[r]
            chain = chain[::-1]
            g = np.eye(3)
            x = np.zeros(3)
            for c in chain:
                x = x + g @ lpos[f, c]
                g = g @ Rotation.from_quat(rot[f, c], scalar_first=True).as_matrix()
            want[f, j] = x
    np.testing.assert_allclose(kinematics.fk_positions(rot, lpos, parents), want, atol=1e-10)


def test_fk_rejects_children_before_parents():
    with pytest.raises(ValueError, match="parents must list every parent before its child"):
        kinematics.fk(np.zeros((2, 4)), np.zeros((2, 3)), (1, -1))


def test_fk_under_vmap_equals_batched_call():
    rng = np.random.default_rng(2)
    euler, offsets, root = _random_pose(rng, 8, 21)
    rot, lpos = _local(euler, offsets, root)
    rot, lpos = jnp.asarray(rot, jnp.float32), jnp.asarray(lpos, jnp.float32)
    batched = jax.jit(kinematics.fk_positions, static_argnums=2)(rot, lpos, PARENTS)
    mapped = jax.jit(jax.vmap(lambda r, p: kinematics.fk_positions(r, p, PARENTS)))(rot, lpos)
    np.testing.assert_allclose(batched, mapped, atol=1e-5)


def test_fk_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    euler, offsets, root = _random_pose(rng, 3, 21)
    weights = rng.normal(size=(3, 21, 3))
    with jax.enable_x64(True):
        def loss(angles):
            rot = quat.from_euler(angles, "zyx")
            lpos = jnp.broadcast_to(jnp.asarray(offsets), angles.shape[:2] + (3,))
            lpos = lpos.at[:, 0].set(jnp.asarray(root))
            return jnp.sum(kinematics.fk_positions(rot, lpos, PARENTS) * weights)

        angles = jnp.asarray(np.radians(euler))
        g = np.asarray(jax.jit(jax.grad(loss))(angles))
        loss = jax.jit(loss)
        eps = 1e-6
        for idx in [(0, 0, 0), (1, 3, 1), (2, 15, 2), (0, 20, 0), (1, 10, 2), (2, 11, 1)]:
            d = np.zeros(angles.shape)
            d[idx] = eps
            fd = (loss(angles + d) - loss(angles - d)) / (2 * eps)
            np.testing.assert_allclose(g[idx], fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("angle", [0.0, np.pi])
def test_fk_gradient_is_finite_at_identity_and_half_turn(angle):
    offsets = jnp.asarray(np.random.default_rng(4).normal(size=(21, 3)), jnp.float32)

    def loss(q):
        return jnp.sum(kinematics.fk_positions(quat.normalize(q), offsets, PARENTS) ** 2)

    q = jnp.tile(jnp.asarray([np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0], jnp.float32), (21, 1))
    g = jax.jit(jax.grad(loss))(q)
    assert np.all(np.isfinite(np.asarray(g)))
    assert np.abs(np.asarray(g)).sum() > 0


def _to_local(global_rotations, parents):
    """Each joint's rotation relative to its parent's (roots keep theirs): the inverse of fk's rotations."""
    return np.stack([g if p < 0 else quat.mul(quat.inv(global_rotations[..., p, :]), g)
                     for p, g in zip(parents, np.moveaxis(global_rotations, -2, 0))], axis=-2)


def test_global_rotations_compose_the_parents():
    rng = np.random.default_rng(5)
    euler, offsets, root = _random_pose(rng, 4, 21)
    rot, lpos = _local(euler, offsets, root)
    grot, _ = kinematics.fk(rot, lpos, PARENTS)
    back = _to_local(grot, PARENTS)
    d = np.minimum(np.abs(back - rot).max(-1), np.abs(back + rot).max(-1))
    assert d.max() < 1e-10


# -- properties over random skeletons (hypothesis) ---------------------------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def _skeletons(draw):
    """(parents, rotation orders) of a random forest: every parent listed before its child."""
    joints = draw(st.integers(1, 12))
    parents = [-1] + [draw(st.integers(-1 if j > 1 else 0, j - 1)) for j in range(1, joints)]
    orders = [draw(st.sampled_from(quat.EULER_ORDERS)) for _ in range(joints)]
    return tuple(parents), orders


@settings(max_examples=30, deadline=None, derandomize=True)
@given(_skeletons(), st.integers(1, 4), st.integers(0, 2 ** 31 - 1))
def test_property_fk_matches_reference_and_keeps_bone_lengths(skel, frames, seed):
    parents, orders = skel
    joints = len(parents)
    rng = np.random.default_rng(seed)
    euler = rng.uniform(-180, 180, (frames, joints, 3))
    offsets = rng.normal(size=(joints, 3))
    roots = [j for j, p in enumerate(parents) if p < 0]
    root_pos = rng.normal(size=(frames, len(roots), 3)) * 5
    rot = np.stack([quat.from_euler(np.radians(euler[:, j]), orders[j]) for j in range(joints)], axis=1)
    lpos = np.broadcast_to(offsets, (frames, joints, 3)).copy()
    lpos[:, roots] = root_pos
    # The same pose as BVH channels for the independent reference: roots with position channels.
    channels = [(("Xposition", "Yposition", "Zposition") if parents[j] < 0 else ())
                + tuple(f"{a.upper()}rotation" for a in orders[j]) for j in range(joints)]
    values = np.concatenate([np.concatenate([lpos[:, j]] * (parents[j] < 0) + [euler[:, j]], axis=1)
                             for j in range(joints)], axis=1)
    want = reference_positions([str(j) for j in range(joints)], parents, offsets, channels, values)
    grot, got = kinematics.fk(rot, lpos, parents)
    np.testing.assert_allclose(got, want, atol=1e-9 * max(1.0, np.abs(want).max()))
    for j, p in enumerate(parents):
        if p >= 0:  # a child sits at its offset, rotated by the parent's world rotation
            np.testing.assert_allclose(got[:, j] - got[:, p], quat.mul_vec(grot[:, p], lpos[:, j]), atol=1e-9)
            np.testing.assert_allclose(np.linalg.norm(got[:, j] - got[:, p], axis=-1),
                                       np.linalg.norm(offsets[j]), rtol=1e-9)
    _, again = kinematics.fk(_to_local(grot, parents), lpos, parents)
    np.testing.assert_allclose(again, got, atol=1e-9 * max(1.0, np.abs(got).max()))
