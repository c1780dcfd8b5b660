"""Quaternion maths against SciPy's Rotation, in NumPy and under jit/grad."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from absl.testing import parameterized
from scipy.spatial.transform import Rotation, Slerp

from jaxstyle import quat


def _same_rotation(a, b, atol):
    """Quaternions a and b are equal up to sign."""
    d = np.minimum(np.abs(np.asarray(a) - b).max(-1), np.abs(np.asarray(a) + b).max(-1))
    np.testing.assert_array_less(d, atol)


def _random_quats(rng, n):
    return Rotation.random(n, random_state=rng).as_quat(scalar_first=True)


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
    proper = order[0] == order[2]
    e[:, 1] = {("low", True): 0.0, ("high", True): np.pi,
               ("low", False): -np.pi / 2, ("high", False): np.pi / 2}[(middle, proper)]
    q = quat.from_euler(e, order)
    _same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, 1e-7)


@pytest.mark.parametrize("order", quat.EULER_ORDERS)
@pytest.mark.parametrize("offset", [1e-6, 3e-7, 1e-9])
def test_to_euler_just_off_gimbal_lock_round_trips_in_float64(order, offset):
    # A middle angle just off the lock used to be treated as locked (threshold 1e-6), which loses
    # about offset * |last angle| / 2 of the rotation: 1.2e-7 for (0.25, 1e-6, 1e-6) in 'xyx'.
    rng = np.random.default_rng(11)
    e = rng.uniform(-np.pi, np.pi, (50, 3))
    e[:, 1] = offset if order[0] == order[2] else np.pi / 2 - offset
    q = quat.from_euler(e, order)
    _same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, 1e-12)


def test_unknown_euler_order_is_rejected():
    with pytest.raises(ValueError, match="unknown Euler order 'xxy'"):
        quat.from_euler(np.zeros(3), "xxy")


def test_mul_inv_mul_vec_match_scipy():
    rng = np.random.default_rng(4)
    a, b = _random_quats(rng, 300), _random_quats(rng, 300)
    v = rng.normal(size=(300, 3))
    ra, rb = Rotation.from_quat(a, scalar_first=True), Rotation.from_quat(b, scalar_first=True)
    _same_rotation(quat.mul(a, b), (ra * rb).as_quat(scalar_first=True), 1e-12)
    _same_rotation(quat.inv(a), ra.inv().as_quat(scalar_first=True), 1e-12)
    np.testing.assert_allclose(quat.mul_vec(a, v), ra.apply(v), atol=1e-12)


def test_matrix_round_trip_matches_scipy():
    rng = np.random.default_rng(5)
    q = _random_quats(rng, 300)
    m = quat.to_matrix(q)
    np.testing.assert_allclose(m, Rotation.from_quat(q, scalar_first=True).as_matrix(), atol=1e-12)
    back = quat.from_matrix(m)
    assert np.all(back[:, 0] >= 0)
    _same_rotation(back, q, 1e-7)
    # Exact 180° turns, where w = 0 and naive formulas divide by zero.
    flips = np.array([[0.0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    _same_rotation(quat.from_matrix(quat.to_matrix(flips)), flips, 1e-7)


def test_slerp_matches_scipy():
    rng = np.random.default_rng(6)
    a, b = _random_quats(rng, 100), _random_quats(rng, 100)
    t = rng.uniform(size=100)
    out = quat.slerp(a, b, t)
    for i in range(0, 100, 7):
        s = Slerp([0, 1], Rotation.from_quat(np.stack([a[i], b[i]]), scalar_first=True))
        _same_rotation(out[i], s([t[i]]).as_quat(scalar_first=True)[0], 1e-9)
    _same_rotation(quat.slerp(a, b, np.zeros(100)), a, 1e-12)
    _same_rotation(quat.slerp(a, b, np.ones(100)), b, 1e-12)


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
    assert quat.to_matrix(a).shape == (2, 3, 3, 3)


class JaxPathTest(chex.TestCase):
    """The JAX path gives the NumPy path's values, with and without jit."""

    @chex.variants(with_jit=True, without_jit=True)
    @parameterized.parameters("zyx", "xyz", "zxz")
    def test_jax_equals_numpy(self, order):
        rng = np.random.default_rng(9)
        e = rng.uniform(-3, 3, (64, 3))
        v = rng.normal(size=(64, 3))

        @self.variant
        def f(e, v):
            q = quat.from_euler(e, order)
            return q, quat.mul_vec(q, v), quat.to_euler(q, order), quat.from_matrix(quat.to_matrix(q))

        got = f(jnp.asarray(e, jnp.float32), jnp.asarray(v, jnp.float32))
        q = quat.from_euler(e, order)
        want = (q, quat.mul_vec(q, v), quat.to_euler(q, order), quat.from_matrix(quat.to_matrix(q)))
        chex.assert_trees_all_close(got[1], want[1], atol=1e-4)
        _same_rotation(got[0], want[0], 1e-5)
        _same_rotation(got[3], want[3], 1e-5)
        _same_rotation(np.asarray(quat.from_euler(np.asarray(got[2], np.float64), order)), q, 1e-4)


@pytest.mark.parametrize("where", ["identity", "half_turn"])
def test_gradients_are_finite_at_identity_and_half_turn(where):
    q0 = jnp.array([1.0, 0, 0, 0]) if where == "identity" else jnp.array([0.0, 0, 1, 0])

    def loss(q):
        return (jnp.sum(quat.normalize(q)) + quat.angle(q) + jnp.sum(quat.slerp(q, q0, 0.3))
                + jnp.sum(quat.from_matrix(quat.to_matrix(q))) + jnp.sum(quat.to_euler(quat.normalize(q))))

    g = jax.grad(loss)(q0)
    assert np.all(np.isfinite(np.asarray(g))), g
    assert np.all(np.isfinite(np.asarray(jax.grad(lambda q: jnp.sum(quat.normalize(q)))(jnp.zeros(4)))))


def test_slerp_gradient_matches_finite_differences():
    rng = np.random.default_rng(10)
    a, b = _random_quats(rng, 1)[0], _random_quats(rng, 1)[0]
    w = rng.normal(size=4)
    with jax.enable_x64(True):
        f = lambda t: jnp.dot(quat.slerp(jnp.asarray(a), jnp.asarray(b), t), w)
        g = jax.grad(f)(jnp.float64(0.4))
        fd = (f(0.4 + 1e-6) - f(0.4 - 1e-6)) / 2e-6
        np.testing.assert_allclose(g, fd, rtol=1e-6)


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
    ref = Rotation.from_euler(order.upper(), e).as_matrix()
    np.testing.assert_allclose(quat.to_matrix(q), ref, atol=1e-12)


@PROPERTY
@given(_raw_quats, _raw_quats, _raw_quats, hnp.arrays(np.float64, (5, 3), elements=st.floats(-10, 10)))
def test_property_product_is_associative_and_rotates_like_matrices(a, b, c, v):
    a, b, c = quat.normalize(a), quat.normalize(b), quat.normalize(c)
    _same_rotation(quat.mul(quat.mul(a, b), c), quat.mul(a, quat.mul(b, c)), 1e-12)
    _same_rotation(quat.mul(a, quat.inv(a)), quat.identity((5,), np.float64), 1e-12)
    np.testing.assert_allclose(quat.mul_vec(quat.mul(a, b), v), quat.mul_vec(a, quat.mul_vec(b, v)), atol=1e-9)
    np.testing.assert_allclose(quat.mul_vec(a, v), np.einsum("nij,nj->ni", quat.to_matrix(a), v), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(quat.mul_vec(a, v), axis=-1), np.linalg.norm(v, axis=-1),
                               atol=1e-9)
    _same_rotation(quat.from_matrix(quat.to_matrix(a)), a, 1e-7)


@PROPERTY
@given(_raw_quats, _raw_quats, hnp.arrays(np.float64, (5,), elements=st.floats(0.0, 1.0)))
def test_property_slerp_moves_at_constant_angular_speed(a, b, t):
    a, b = quat.normalize(a), quat.normalize(b)
    b = np.where((np.sum(a * b, -1) < 0)[:, None], -b, b)  # the short way round, as slerp takes it
    total = quat.angle(quat.mul(quat.inv(a), b))
    mid = quat.slerp(a, b, t)
    np.testing.assert_allclose(quat.angle(quat.mul(quat.inv(a), mid)), t * total, atol=1e-6)
    np.testing.assert_allclose(quat.angle(quat.mul(quat.inv(mid), b)), (1 - t) * total, atol=1e-6)
