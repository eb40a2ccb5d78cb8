"""Plain-float 3×3 matrices agree with NumPy and with the batched quaternion code."""

from __future__ import annotations

import numpy as np

from motiongraph.core import mat3, quat


def random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    return quat.to_matrix(quat.normalize(rng.normal(size=(n, 4))))


def test_products_and_vectors_match_numpy():
    rng = np.random.default_rng(3)
    a, b = random_rotations(rng, 2)
    v = rng.normal(size=3)
    np.testing.assert_allclose(np.reshape(mat3.mul(mat3.flat(a), mat3.flat(b)), (3, 3)), a @ b,
                               atol=1e-15)
    np.testing.assert_allclose(np.reshape(mat3.tmul(mat3.flat(a), mat3.flat(b)), (3, 3)),
                               a.T @ b, atol=1e-15)
    np.testing.assert_allclose(mat3.mul_vec(mat3.flat(a), tuple(v)), a @ v, atol=1e-15)
    assert mat3.mul(mat3.EYE, mat3.flat(a)) == mat3.flat(a)


def test_axis_angle_turns_plus_z_to_plus_x_about_plus_y():
    m = mat3.axis_angle(0.0, 1.0, 0.0, np.pi / 2)
    np.testing.assert_allclose(mat3.mul_vec(m, (0.0, 0.0, 1.0)), (1.0, 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(np.reshape(m, (3, 3)), quat.to_matrix(quat.from_yaw(np.pi / 2)),
                               atol=1e-15)


def test_to_quat_matches_from_matrix_up_to_sign_on_every_branch():
    rng = np.random.default_rng(8)
    q = quat.normalize(rng.normal(size=(200, 4)))
    q[:4] = np.eye(4)  # w, x, y and z the largest term in turn
    for m, ref in zip(quat.to_matrix(q), quat.from_matrix(quat.to_matrix(q)), strict=True):
        got = np.array(mat3.to_quat(mat3.flat(m)))
        assert abs(abs(got @ ref) - 1.0) < 1e-12
        assert abs(np.linalg.norm(got) - 1.0) < 1e-15
