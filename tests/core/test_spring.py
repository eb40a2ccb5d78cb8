"""Critically damped springs: the closed-form decay, and one (D,) spring stepped in
floats has the bits of the array code."""

import numpy as np

from motiongraph.core.spring import critical_spring


def test_a_spring_from_rest_keeps_the_closed_form_error_after_one_halflife() -> None:
    x, v = critical_spring(np.array([1.0, -2.0]), np.zeros(2), np.zeros(2), 0.2, 0.2)
    # from rest the error after t is (1 + y t) e^(-y t) of the start, with damping
    # y = 2 ln 2 / halflife: after one half-life (1 + 2 ln 2) / 4 ≈ 0.597
    np.testing.assert_allclose(x / np.array([1.0, -2.0]), 0.25 * (1 + 2 * np.log(2)),
                               rtol=1e-3)
    assert np.all(v * np.array([1.0, -2.0]) < 0)  # moving toward the goal


def test_one_spring_has_the_bits_of_the_batched_code() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        x, v, g = rng.normal(size=(3, 2))
        dt = float(rng.uniform(0.0, 0.1))
        one = critical_spring(x, v, g, 0.15, dt)
        batched = critical_spring(x[None], v[None], g[None], 0.15, dt)  # (1, 2): arrays
        assert one[0].tobytes() == batched[0][0].tobytes()
        assert one[1].tobytes() == batched[1][0].tobytes()
