"""Planar transforms: known answers, and the single-transform fast path is bit-identical
to the array code."""

import math

import numpy as np

from motiongraph.core import planar


def _random_transforms(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = rng.uniform(-5.0, 5.0, (n, 3))
    t[:, 0] = rng.uniform(-40.0, 40.0, n)  # unwrapped headings too
    t[:5] = [[0.0, -0.0, 0.0], [-0.0, 0.0, -0.0], [math.pi, 1.0, -1.0],
             [-math.pi, 0.0, 0.0], [math.pi / 2, -0.0, 2.0]]
    return t


def test_a_quarter_turn_maps_forward_to_plus_x_then_translates() -> None:
    t = np.array([math.pi / 2, 1.0, 2.0])
    np.testing.assert_allclose(planar.apply_xz(t, np.array([0.0, 1.0])), [2.0, 2.0],
                               atol=1e-15)
    np.testing.assert_allclose(planar.apply(t, np.array([0.0, 0.5, 1.0])), [2.0, 0.5, 2.0],
                               atol=1e-15)


def test_compose_applies_the_right_transform_first() -> None:
    a = np.array([math.pi / 2, 0.0, 0.0])
    b = np.array([0.0, 0.0, 1.0])  # one metre forward
    # b then a: forward one metre, then the quarter turn carries it to +x
    np.testing.assert_allclose(planar.compose(a, b), [math.pi / 2, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(planar.compose(b, a), [math.pi / 2, 0.0, 1.0], atol=1e-15)


def test_compose_with_the_inverse_is_the_identity() -> None:
    t = np.array([2.5, -1.0, 3.0])
    np.testing.assert_allclose(planar.compose(t, planar.inverse(t)), np.zeros(3), atol=1e-14)


def test_single_compose_has_the_bits_of_the_array_code() -> None:
    a = _random_transforms(3000, 1)
    b = _random_transforms(3000, 2)
    batched = planar.compose(a, b)  # (N, 3): the array code
    single = np.array([planar.compose(x, y) for x, y in zip(a, b, strict=True)])
    assert single.tobytes() == batched.tobytes()
    # float32 inputs (graph arrays) are read as float64, as the array code does
    b32 = b.astype(np.float32)
    single32 = np.array([planar.compose(x, y) for x, y in zip(a, b32, strict=True)])
    assert single32.tobytes() == planar.compose(a, b32).tobytes()


def test_single_apply_xz_has_the_bits_of_the_array_code() -> None:
    t = _random_transforms(3000, 3)
    p = np.random.default_rng(4).uniform(-50.0, 50.0, (3000, 2))
    single = np.array([planar.apply_xz(x, y) for x, y in zip(t, p, strict=True)])
    assert single.tobytes() == planar.apply_xz(t, p).tobytes()


def test_single_wrap_has_the_bits_of_the_array_code_and_its_range() -> None:
    x = np.concatenate([np.random.default_rng(5).uniform(-100.0, 100.0, 5000),
                        [0.0, -0.0, math.pi, -math.pi, 3 * math.pi, 1e-300]])
    single = np.array([planar.wrap(float(v)) for v in x])
    single64 = np.array([planar.wrap(v) for v in x])  # numpy float64 scalars
    assert single.tobytes() == planar.wrap(x).tobytes()
    assert single64.tobytes() == planar.wrap(x).tobytes()
    assert np.all((single >= -math.pi) & (single < math.pi))
    assert planar.wrap(math.pi) == -math.pi


def test_wrap_of_a_float32_scalar_stays_float32() -> None:
    assert planar.wrap(np.float32(4.0)).dtype == np.float32


def test_apply_of_one_transform_has_the_bits_of_the_array_code() -> None:
    t = _random_transforms(500, 6)
    pts = np.random.default_rng(7).uniform(-20.0, 20.0, (500, 9, 3))
    for i in range(len(t)):
        single = planar.apply(t[i], pts[i])  # (3,) transform: the fast path
        batched = planar.apply(t[i][None], pts[i][None])[0]  # (1, 3): the array code
        assert single.tobytes() == batched.tobytes()
    one_point = planar.apply(t[7], pts[7, 0])
    assert one_point.shape == (3,)
    assert one_point.tobytes() == planar.apply(t[7][None], pts[7, :1])[0].tobytes()
