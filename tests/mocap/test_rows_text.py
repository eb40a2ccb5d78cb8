"""The block formatter prints every number exactly as format_rows does."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motiongraph.core import quat
from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import make_skeleton
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.amc_writer import write_amc
from motiongraph.mocap.asf import read_asf
from motiongraph.mocap.channel_values import format_rows
from motiongraph.mocap.rows_text import percent_codes, rows_text


def reference(values: np.ndarray, precision: int) -> str:
    return "".join(" ".join(row) + "\n" for row in format_rows(values, precision))


def edge_values(precision: int) -> np.ndarray:
    """Powers of ten and their neighbours, rounding ties and carries, huge and tiny."""
    powers = 10.0 ** np.arange(-20, 23)
    half = 0.5 * 10.0**-precision
    parts = [powers, -powers, np.nextafter(powers, 0), np.nextafter(powers, np.inf),
             powers * (1 - half), 1 - half * np.array([1, 0.999999, 1.000001]),
             [9.9999995, 99.9999995, 0.5, 1.0, -1.0, 0.0, -0.0, 5e-324, 2.0**53,
              2.0**53 - 1, 2.0**60, 1e300, -1e300, 10.0 ** -(precision + 3),
              -(10.0 ** -(precision + 3)), 0.9999999999, 123456.7890125]]
    return np.concatenate([np.ravel(p) for p in parts])[:, None]


@pytest.mark.parametrize("precision", range(16))
def test_edge_values_are_printed_as_format_rows_prints_them(precision):
    values = edge_values(precision)
    assert rows_text(values, precision) == reference(values, precision)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=40),
       st.integers(0, 15), st.integers(1, 4))
def test_any_finite_numbers_are_printed_as_format_rows_prints_them(numbers, precision, cols):
    values = np.array(numbers[: len(numbers) // cols * cols] or numbers[:1], dtype=float)
    values = values.reshape(-1, cols if values.size % cols == 0 else 1)
    assert rows_text(values, precision) == reference(values, precision)


def test_percent_codes_pair_each_value_with_its_code():
    codes, numbers = percent_codes(np.array([[20.0, -0.0628092], [1234.5, 4.5e-15]]))
    assert codes == [["%.8g", "%.6g"], ["%.10g", "%.6g"]]
    assert numbers == [20.0, -0.0628092, 1234.5, 0.0]


def test_no_rows_give_no_text():
    assert rows_text(np.zeros((0, 3))) == ""


def test_a_bone_name_with_a_percent_sign_is_written_as_it_is(tmp_path):
    sk = make_skeleton(["root", "50%bend"], [-1, 0], np.array([[0, 0, 0], [0, 0.1, 0.0]]))
    rotations = quat.from_euler(np.array([[[0, 0, 0], [10, 20, 30.0]]] * 3), "xyz",
                                degrees=True)
    motion = Motion(sk, np.zeros((3, 3)), rotations, 30.0)
    write_amc(tmp_path / "p.amc", motion, tmp_path / "p.asf")
    back = read_amc(tmp_path / "p.amc", read_asf(tmp_path / "p.asf"))
    j = back.skeleton.index("50%bend")
    np.testing.assert_allclose(back.positions()[:, j], motion.positions()[:, 1], atol=1e-6)
    np.testing.assert_allclose(back.rotations[:, j], motion.rotations[:, 1], atol=1e-6)
