"""Tests of the shared text helpers: byte-order marks, bounded integers and numbers, quoting."""

from __future__ import annotations

import pytest

from motiongraph.core.errors import FormatError
from motiongraph.mocap.textio import parse_float, parse_int, quote, read_text, text_blocks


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


def _old_read_text(data: bytes) -> str:
    """What reading the whole file gives: BOM dropped, UTF-8 else Latin-1, LF line ends."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return text.replace("\r\n", "\n").replace("\r", "\n")


@pytest.mark.parametrize("ending", [b"\n", b"\r\n", b"\r"])
@pytest.mark.parametrize("chars", [1, 2, 7, 64, 1 << 22])
def test_text_blocks_are_whole_lines_that_join_to_the_whole_text(tmp_path, ending, chars):
    lines = [b"# comment caf\xc3\xa9", b"", b"12", b"root 1.5 2 3", b"x" * 150, b"end"]
    data = b"\xef\xbb\xbf" + ending.join(lines) + ending + b"last"
    path = tmp_path / "t.txt"
    path.write_bytes(data)
    blocks = list(text_blocks(path, "a file", block_chars=chars))
    assert "".join(text for _, text in blocks) == _old_read_text(data)
    line = 1
    for first, text in blocks:
        assert first == line
        assert text.endswith("\n") or text == blocks[-1][1]
        line += text.count("\n")


def test_text_blocks_read_a_file_that_is_not_utf8_as_latin1(tmp_path):
    # valid UTF-8 up to the last megabyte, then one Latin-1 byte: the whole file is Latin-1
    data = b"\xc3\xa9 ok\n" * 300_000 + b"caf\xe9\n"
    path = tmp_path / "latin.txt"
    path.write_bytes(data)
    assert read_text(path, "a file") == data.decode("latin-1")


def test_text_blocks_name_the_line_of_a_nul_byte_anywhere_in_the_file(tmp_path):
    path = tmp_path / "nul.txt"
    path.write_bytes(b"a line\n" * 400_000 + b"bin\x00ary\n")
    with pytest.raises(FormatError, match=r"nul.txt:400001: expected a file, found binary"):
        next(text_blocks(path, "a file"))


def test_text_blocks_refuse_an_empty_file_of_whitespace(tmp_path):
    path = tmp_path / "blank.txt"
    path.write_bytes(b"\xef\xbb\xbf \r\n\t\n")
    with pytest.raises(FormatError, match="found an empty file"):
        next(text_blocks(path, "a file"))
