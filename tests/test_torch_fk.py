"""The PyTorch FKs of bench/torch_fk.py compute our FK and its gradient, so bench/bench_fk.py compares like with like.

Skipped when torch (the optional `bench` extra) is absent.
"""

import importlib.util

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch is absent: the optional extra (pip install -e .[bench])")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from conftest import REPO  # noqa: E402
from jaxstyle import kinematics, skeleton  # noqa: E402

_spec = importlib.util.spec_from_file_location("torch_fk", REPO / "bench" / "torch_fk.py")
torch_fk = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(torch_fk)
PARENTS = skeleton.SOURCE_PARENTS


@pytest.mark.parametrize("form", ["joint loop", "by depth"])
def test_torch_fk_matches_ours_forward_and_gradient(form):
    rng = np.random.default_rng(0)
    rot = rng.normal(size=(2, 5, 31, 4))
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    local = rng.normal(size=(2, 5, 31, 3))
    cotangent = rng.normal(size=(2, 5, 31, 3))
    fk = (lambda r, p: torch_fk.fk_joint_loop(r, p, PARENTS)) if form == "joint loop" else \
        torch_fk.make_fk_by_depth(PARENTS)
    r = torch.from_numpy(rot).requires_grad_(True)
    got = fk(r, torch.from_numpy(local))
    (got * torch.from_numpy(cotangent)).sum().backward()
    np.testing.assert_allclose(got.detach().numpy(), kinematics.fk_positions(rot, local, PARENTS), atol=1e-10)
    want = jax.grad(lambda q: jnp.sum(kinematics.fk_positions(q, jnp.asarray(local, jnp.float32), PARENTS)
                                      * cotangent))(jnp.asarray(rot, jnp.float32))  # JAX in float32
    # the matrix of a quaternion and the sandwich product agree on unit quaternions, and so do their gradients
    # along the unit sphere (off it, they are different functions)
    def tangent(g):
        return g - np.sum(g * rot, axis=-1, keepdims=True) * rot
    np.testing.assert_allclose(tangent(r.grad.numpy()), tangent(np.asarray(want, np.float64)),
                               atol=2e-4 * np.abs(want).max())
