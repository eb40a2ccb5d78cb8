"""Tests of the shared text helpers: byte-order marks, bounded integers and numbers, quoting."""

from __future__ import annotations

import pytest

from motiongraph.core.errors import FormatError
from motiongraph.mocap.textio import parse_float, parse_int, quote, read_text


def test_read_text_drops_a_utf8_byte_order_mark(tmp_path):
    path = tmp_path / "bom.txt"
    path.write_bytes(b"\xef\xbb\xbfHIERARCHY\r\n")
    assert read_text(path, "a file") == "HIERARCHY\n"


def test_quote_cuts_long_text_with_an_ellipsis_and_keeps_short_text():
    assert quote("short") == "short"
    cut = quote("x" * 5000)
    assert len(cut) == 40 and cut.endswith("...")
    assert quote("a\nb") == "a\\nb"


def test_parse_int_caps_the_digits_before_converting():
    assert parse_int("-0000000000000012", "f", 1, "an id") == -12
    with pytest.raises(FormatError, match=r"f:3: expected an id of at most 9 digits, "
                       r"found 10000 digits"):
        parse_int("1" * 10_000, "f", 3, "an id")
    with pytest.raises(FormatError, match=r"f:3: expected an id of at most 40 digits, "
                       r"found 41 digits"):
        parse_int("1" * 41, "f", 3, "an id", digits=40)


def test_parse_int_checks_the_form_and_the_range():
    with pytest.raises(FormatError, match=r"f:1: expected a count, found '--5'"):
        parse_int("--5", "f", 1, "a count")
    with pytest.raises(FormatError, match=r"f:1: expected a count from 0 to 6, found 7"):
        parse_int("7", "f", 1, "a count", low=0, high=6)


def test_parse_float_rejects_non_finite_and_out_of_bound_numbers():
    assert parse_float("-2.5", "f", 1, "a value") == -2.5
    with pytest.raises(FormatError, match=r"f:1: expected a value \(finite\), found 'nan'"):
        parse_float("nan", "f", 1, "a value")
    with pytest.raises(FormatError, match=r"f:1: expected a value within ±1e\+09, found 2e9"):
        parse_float("2e9", "f", 1, "a value")
    with pytest.raises(FormatError, match=r"f:1: expected a value within ±10, found 11"):
        parse_float("11", "f", 1, "a value", limit=10)
