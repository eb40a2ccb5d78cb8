"""Scripts and path files are read with bounded size and nesting: one clear error line."""

from __future__ import annotations

import os

import pytest

from motiongraph.core.errors import ScriptError
from motiongraph.sim.jsonfile import MAX_JSON_DEPTH, nesting_depth, read_json_file
from motiongraph.sim.pathfollow import load_path
from motiongraph.sim.script import load_script


def test_nesting_depth_counts_brackets_outside_strings_only():
    assert nesting_depth('{"a": [[1], {"b": "[[[{"}]}') == 3
    assert nesting_depth(r'["a \" [[[", "\\"]') == 1
    assert nesting_depth("") == 0
    assert nesting_depth("[" * 5000) == 5000


@pytest.mark.parametrize("load", [load_script, load_path])
def test_a_deeply_nested_file_is_refused_in_one_line(tmp_path, load):
    f = tmp_path / "deep.json"
    f.write_text('{"events": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(ScriptError, match=f"nests 100001 levels deep; at most {MAX_JSON_DEPTH}"):
        load(f)


def test_a_file_over_the_byte_limit_is_refused_before_parsing(tmp_path):
    f = tmp_path / "big.json"
    f.write_text('{"duration": 1, "events": []}' + " " * 100)
    with pytest.raises(ScriptError, match="is 129 bytes; at most 50"):
        read_json_file(f, "script", max_bytes=50)
    assert read_json_file(f, "script") == {"duration": 1, "events": []}


def test_a_fifo_in_place_of_a_script_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "pipe.json")
    with pytest.raises(ScriptError, match="expected a script file, found a special file"):
        load_script(tmp_path / "pipe.json")


def test_a_folder_in_place_of_a_path_file_is_refused(tmp_path):
    with pytest.raises(ScriptError, match="expected a path file, found a folder"):
        load_path(tmp_path)


def test_an_integer_of_thousands_of_digits_is_a_clean_error(tmp_path):
    f = tmp_path / "digits.json"
    f.write_text('{"duration": ' + "9" * 5000 + ', "events": []}')
    with pytest.raises(ScriptError, match="cannot read the script"):
        load_script(f)


def test_a_missing_file_and_bad_utf8_are_one_line_errors(tmp_path):
    with pytest.raises(ScriptError, match="no such script file"):
        load_script(tmp_path / "none.json")
    f = tmp_path / "bad.json"
    f.write_bytes(b'{"points": "\xff"}')
    with pytest.raises(ScriptError, match="expected UTF-8 text, found byte 12"):
        load_path(f)


def test_a_script_with_a_byte_order_mark_is_read(tmp_path):
    f = tmp_path / "bom.json"
    f.write_bytes(b'\xef\xbb\xbf{"duration": 2, "events": [{"t": 0, "key": "up"}]}')
    assert load_script(f).duration == 2.0


@pytest.mark.parametrize("text, found", [
    ("notjson\n", "found 'notjson'"),
    ('{"points": [[0, 0],', "found the end of the file"),
    ('{"duration": 5, oops}', "found 'oops}'"),
])
def test_malformed_json_says_what_was_found_where(tmp_path, text, found):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ScriptError, match="expected JSON") as info:
        read_json_file(path, "script")
    message = str(info.value)
    assert found in message and str(path) in message and "\n" not in message
