"""Quaternion maths against SciPy's Rotation, in NumPy and under jit/grad."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from absl.testing import parameterized
from scipy.spatial.transform import Rotation

from jaxstyle import quat


def _same_rotation(a, b, atol):
    """Quaternions a and b are equal up to sign."""
    d = np.minimum(np.abs(np.asarray(a) - b).max(-1), np.abs(np.asarray(a) + b).max(-1))
    np.testing.assert_array_less(d, atol)


def _random_quats(rng, n):
    return Rotation.random(n, random_state=rng).as_quat(scalar_first=True)


def _matrices(q):
    """SciPy's rotation matrices [..., 3, 3] of wxyz quaternions [..., 4]."""
    q = np.asarray(q)
    return Rotation.from_quat(q.reshape(-1, 4), scalar_first=True).as_matrix().reshape(q.shape[:-1] + (3, 3))


@pytest.mark.parametrize("order", quat.EULER_ORDERS)
def test_from_euler_matches_scipy_intrinsic(order):
    rng = np.random.default_rng(1)
    e = rng.uniform(-np.pi, np.pi, (500, 3))
    ref = Rotation.from_euler(order.upper(), e).as_quat(scalar_first=True)
    _same_rotation(quat.from_euler(e, order), ref, 1e-12)


@pytest.mark.parametrize("order", quat.EULER_ORDERS)
def test_to_euler_matches_scipy_and_round_trips(order):
    rng = np.random.default_rng(2)
    q = _random_quats(rng, 500)
    e = quat.to_euler(q, order)
    ref = Rotation.from_quat(q, scalar_first=True).as_euler(order.upper())
    np.testing.assert_allclose(e, ref, atol=1e-9)
    _same_rotation(quat.from_euler(e, order), q, 1e-12)


@pytest.mark.parametrize("order", quat.EULER_ORDERS)
@pytest.mark.parametrize("middle", ["low", "high"])
def test_to_euler_at_gimbal_lock_still_round_trips(order, middle):
    rng = np.random.default_rng(3)
    e = rng.uniform(-np.pi, np.pi, (50, 3))
    e[:, 1] = {"low": -np.pi / 2, "high": np.pi / 2}[middle]
    q = quat.from_euler(e, order)
    _same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, 1e-7)


@pytest.mark.parametrize("order", quat.EULER_ORDERS)
@pytest.mark.parametrize("offset", [1e-6, 3e-7, 1e-9])
def test_to_euler_just_off_gimbal_lock_round_trips_in_float64(order, offset):
    # A middle angle just off the lock used to be treated as locked (threshold 1e-6), which loses
    # about offset * |last angle| / 2 of the rotation.
    rng = np.random.default_rng(11)
    e = rng.uniform(-np.pi, np.pi, (50, 3))
    e[:, 1] = np.pi / 2 - offset
    q = quat.from_euler(e, order)
    _same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, 1e-12)


@pytest.mark.parametrize("order", ["xxy", "xyx"])
def test_unknown_euler_order_is_rejected(order):
    with pytest.raises(ValueError, match=f"unknown Euler order '{order}'"):
        quat.from_euler(np.zeros(3), order)


def test_mul_inv_mul_vec_match_scipy():
    rng = np.random.default_rng(4)
    a, b = _random_quats(rng, 300), _random_quats(rng, 300)
    v = rng.normal(size=(300, 3))
    ra, rb = Rotation.from_quat(a, scalar_first=True), Rotation.from_quat(b, scalar_first=True)
    _same_rotation(quat.mul(a, b), (ra * rb).as_quat(scalar_first=True), 1e-12)
    _same_rotation(quat.inv(a), ra.inv().as_quat(scalar_first=True), 1e-12)
    np.testing.assert_allclose(quat.mul_vec(a, v), ra.apply(v), atol=1e-12)


def test_from_matrix_matches_scipy():
    rng = np.random.default_rng(5)
    q = _random_quats(rng, 300)
    back = quat.from_matrix(_matrices(q))
    assert np.all(back[:, 0] >= 0)
    _same_rotation(back, q, 1e-7)
    # Exact 180° turns, where w = 0 and naive formulas divide by zero.
    flips = np.array([[0.0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    _same_rotation(quat.from_matrix(_matrices(flips)), flips, 1e-7)


def test_to_matrix_matches_scipy_and_inverts_from_matrix():
    rng = np.random.default_rng(6)
    q = _random_quats(rng, 300).reshape(3, 100, 4)
    m = quat.to_matrix(q)
    np.testing.assert_allclose(m, _matrices(q), atol=1e-12)
    v = rng.normal(size=(3, 100, 3))
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", m, v), quat.mul_vec(q, v), atol=1e-12)
    _same_rotation(quat.from_matrix(m), q, 1e-7)
    jitted = jax.jit(quat.to_matrix)(jnp.asarray(q, jnp.float32))
    np.testing.assert_allclose(np.asarray(jitted), _matrices(q), atol=1e-5)


def test_between_rotates_u_onto_v_including_opposite_directions():
    rng = np.random.default_rng(7)
    u, v = rng.normal(size=(200, 3)), rng.normal(size=(200, 3))
    v[:10] = -u[:10] * 3.0  # opposite
    v[10:20] = u[10:20] * 2.0  # parallel
    q = quat.between(u, v)
    got = quat.mul_vec(q, u / np.linalg.norm(u, axis=-1, keepdims=True))
    np.testing.assert_allclose(got, v / np.linalg.norm(v, axis=-1, keepdims=True), atol=1e-9)


def test_broadcasting_over_leading_axes():
    rng = np.random.default_rng(8)
    a = _random_quats(rng, 6).reshape(2, 3, 4)
    b = _random_quats(rng, 3).reshape(1, 3, 4)
    v = rng.normal(size=(5, 1, 1, 3))
    assert quat.mul(a, b).shape == (2, 3, 4)
    assert quat.mul_vec(a, v).shape == (5, 2, 3, 3)
    assert quat.from_euler(rng.normal(size=(4, 5, 6, 3)), "xzy").shape == (4, 5, 6, 4)
    assert quat.from_matrix(_matrices(a)).shape == (2, 3, 4)


class JaxPathTest(chex.TestCase):
    """The JAX path gives the NumPy path's values, with and without jit."""

    @chex.variants(with_jit=True, without_jit=True)
    @parameterized.parameters("zyx", "xyz", "yzx")
    def test_jax_equals_numpy(self, order):
        rng = np.random.default_rng(9)
        e = rng.uniform(-3, 3, (64, 3))
        v = rng.normal(size=(64, 3))

        @self.variant
        def f(e, v, m):
            q = quat.from_euler(e, order)
            return q, quat.mul_vec(q, v), quat.to_euler(q, order), quat.from_matrix(m)

        q = quat.from_euler(e, order)
        m = _matrices(q)
        got = f(jnp.asarray(e, jnp.float32), jnp.asarray(v, jnp.float32), jnp.asarray(m, jnp.float32))
        want = (q, quat.mul_vec(q, v), quat.to_euler(q, order), quat.from_matrix(m))
        chex.assert_trees_all_close(got[1], want[1], atol=1e-4)
        _same_rotation(got[0], want[0], 1e-5)
        _same_rotation(got[3], want[3], 1e-5)
        _same_rotation(np.asarray(quat.from_euler(np.asarray(got[2], np.float64), order)), q, 1e-4)


@pytest.mark.parametrize("where", ["identity", "half_turn"])
def test_gradients_are_finite_at_identity_and_half_turn(where):
    q0 = jnp.array([1.0, 0, 0, 0]) if where == "identity" else jnp.array([0.0, 0, 1, 0])

    def loss(q):
        return jnp.sum(quat.normalize(q)) + jnp.sum(quat.to_euler(quat.normalize(q)))

    g = jax.grad(loss)(q0)
    assert np.all(np.isfinite(np.asarray(g))), g
    m0 = jnp.asarray(_matrices(np.asarray(q0, np.float64)), jnp.float32)
    g = jax.grad(lambda m: jnp.sum(quat.from_matrix(m)))(m0)
    assert np.all(np.isfinite(np.asarray(g))), g
    assert np.all(np.isfinite(np.asarray(jax.grad(lambda q: jnp.sum(quat.normalize(q)))(jnp.zeros(4)))))


# -- properties over random inputs (hypothesis) ------------------------------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

PROPERTY = settings(max_examples=40, deadline=None, derandomize=True)
_angles = hnp.arrays(np.float64, (5, 3), elements=st.floats(-np.pi, np.pi))
_raw_quats = hnp.arrays(np.float64, (5, 4), elements=st.floats(-1.0, 1.0)).filter(
    lambda q: (np.linalg.norm(q, axis=-1) > 1e-2).all())


@PROPERTY
@given(_angles, st.sampled_from(quat.EULER_ORDERS))
def test_property_euler_round_trip_is_the_same_rotation(e, order):
    q = quat.from_euler(e, order)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
    _same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, 1e-7)
    _same_rotation(q, Rotation.from_euler(order.upper(), e).as_quat(scalar_first=True), 1e-12)


@PROPERTY
@given(_raw_quats, _raw_quats, _raw_quats, hnp.arrays(np.float64, (5, 3), elements=st.floats(-10, 10)))
def test_property_product_is_associative_and_rotates_like_matrices(a, b, c, v):
    a, b, c = quat.normalize(a), quat.normalize(b), quat.normalize(c)
    _same_rotation(quat.mul(quat.mul(a, b), c), quat.mul(a, quat.mul(b, c)), 1e-12)
    _same_rotation(quat.mul(a, quat.inv(a)), quat.identity((5,), np.float64), 1e-12)
    np.testing.assert_allclose(quat.mul_vec(quat.mul(a, b), v), quat.mul_vec(a, quat.mul_vec(b, v)), atol=1e-9)
    np.testing.assert_allclose(quat.mul_vec(a, v), np.einsum("nij,nj->ni", _matrices(a), v), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(quat.mul_vec(a, v), axis=-1), np.linalg.norm(v, axis=-1),
                               atol=1e-9)
    _same_rotation(quat.from_matrix(_matrices(a)), a, 1e-7)
