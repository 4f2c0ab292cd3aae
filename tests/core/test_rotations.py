"""gaitfit.core.rotations against scipy's Rotation: the elementary rotations, the
documented order of torso_rotation (R_yaw @ R_roll @ R_pitch), its anatomical signs, the
numpy twins and the broadcast products."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gaitfit.core import rotations as rt

ANGLES = np.array([-2.7, -1.0, -0.3, 0.0, 0.05, 0.9, 1.6, 3.1])
EX, EY, EZ = np.eye(3)


def _scipy(axis: str, a) -> np.ndarray:
    """scipy's matrix of a rotation by ``a`` (scalar or array) about ``axis``."""
    a = np.asarray(a, float)
    return Rotation.from_euler(axis, a.reshape(-1, 1)).as_matrix().reshape(a.shape + (3, 3))


@pytest.mark.parametrize(("fn", "axis"), [(rt.rot_x, "x"), (rt.rot_y, "y"), (rt.rot_z, "z")])
def test_elementary_rotations_match_scipy(fn, axis):
    for a in ANGLES:
        np.testing.assert_allclose(np.asarray(fn(jnp.asarray(a))), _scipy(axis, a), atol=1e-14)


def test_rot_y_batches():
    got = np.asarray(rt.rot_y(jnp.asarray(ANGLES)))
    assert got.shape == (len(ANGLES), 3, 3)
    np.testing.assert_allclose(got, _scipy("y", ANGLES), atol=1e-14)


def test_torso_rotation_order_and_orthonormality():
    rng = np.random.default_rng(0)
    for roll, yaw, pitch in rng.uniform(-1.5, 1.5, (20, 3)):
        R = np.asarray(rt.torso_rotation(roll, yaw, pitch))
        # R = R_yaw @ R_roll @ R_pitch with roll about -x, yaw about y, pitch about -z;
        # scipy's intrinsic "YXZ" applies the same product left to right
        ref = Rotation.from_euler("YXZ", [yaw, -roll, -pitch]).as_matrix()
        np.testing.assert_allclose(R, ref, atol=1e-14)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        # the numpy twin
        np.testing.assert_allclose(rt.rotation_matrix_np(roll, yaw, pitch), R, atol=1e-14)
    # the order matters: a different product differs
    R = np.asarray(rt.torso_rotation(0.4, 0.7, 0.5))
    other = _scipy("x", -0.4) @ _scipy("y", 0.7) @ _scipy("z", -0.5)
    assert np.max(np.abs(R - other)) > 0.05


def test_torso_rotation_anatomical_signs():
    """Body axes x forward, y up, z right (the walker's model): roll > 0 lifts the right
    side, yaw > 0 brings it forward, pitch > 0 tips the top forward."""
    a = 0.2
    right = np.asarray(rt.torso_rotation(a, 0.0, 0.0)) @ EZ
    assert right[1] == pytest.approx(np.sin(a)) and right[0] == pytest.approx(0.0, abs=1e-15)
    right = np.asarray(rt.torso_rotation(0.0, a, 0.0)) @ EZ
    assert right[0] == pytest.approx(np.sin(a)) and right[1] == pytest.approx(0.0, abs=1e-15)
    top = np.asarray(rt.torso_rotation(0.0, 0.0, a)) @ EY
    assert top[0] == pytest.approx(np.sin(a)) and top[2] == pytest.approx(0.0, abs=1e-15)
    # with this order the shoulder line's horizontal angle is exactly the yaw and its
    # elevation exactly the roll, whatever the pitch (the indices read them back)
    roll, yaw, pitch = 0.15, -0.35, 0.6
    v = np.asarray(rt.torso_rotation(roll, yaw, pitch)) @ EZ
    assert np.arctan2(v[0], v[2]) == pytest.approx(yaw, abs=1e-14)
    assert np.arcsin(v[1]) == pytest.approx(roll, abs=1e-14)


def test_rotation_matrix_np_broadcasts():
    rng = np.random.default_rng(1)
    roll, yaw, pitch = rng.uniform(-1, 1, (3, 4, 5))
    R = rt.rotation_matrix_np(roll, yaw, pitch)
    assert R.shape == (4, 5, 3, 3)
    ref = Rotation.from_euler("YXZ", np.stack([yaw, -roll, -pitch], -1).reshape(-1, 3))
    np.testing.assert_allclose(R.reshape(-1, 3, 3), ref.as_matrix(), atol=1e-14)
    # a scalar broadcasts against an array
    np.testing.assert_allclose(rt.rotation_matrix_np(0.0, yaw, 0.0), _scipy("y", yaw), atol=1e-14)


def test_limb_rotation_and_tilt():
    for tx, tz in [(0.1, -0.6), (-0.4, 0.3), (0.0, 1.2)]:
        L = np.asarray(rt.limb_rotation(tx, tz))
        np.testing.assert_allclose(L, _scipy("x", tx) @ _scipy("z", -tz), atol=1e-14)
        T = np.asarray(rt.tilt(jnp.asarray(tx), jnp.asarray(tz)))
        np.testing.assert_allclose(T, _scipy("z", tz) @ _scipy("x", tx), atol=1e-14)
        np.testing.assert_allclose(rt.tilt_np(tx, tz), T, atol=1e-14)
        for M in (L, T):
            np.testing.assert_allclose(M @ M.T, np.eye(3), atol=1e-14)


def test_broadcast_products_equal_matmul():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(7, 3, 3))
    B = rng.normal(size=(7, 3, 3))
    v = rng.normal(size=(7, 3))
    np.testing.assert_allclose(np.asarray(rt.matmul3(A, B)), A @ B, atol=1e-12)
    np.testing.assert_allclose(
        np.asarray(rt.matvec3(A, v)), np.einsum("nij,nj->ni", A, v), atol=1e-12
    )
    np.testing.assert_allclose(np.asarray(rt.matmul3(A[0], B)), A[0] @ B, atol=1e-12)
