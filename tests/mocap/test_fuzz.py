"""Fuzzing the readers with mutated real files: the only exception allowed is FormatError.

Each example takes a bundled file (or a small fixture), applies one to four mutations
(truncation, byte flips, inserted or deleted bytes, tokens replaced by junk, numbers replaced
by huge, tiny, non-finite or thousand-digit ones, lines deleted or repeated, CRLF line
endings, a byte-order mark) and reads it. Every error must be one line of bounded length.
Hypothesis runs derandomized (a fixed sequence of examples) and without its example
database, so every run tries the same inputs.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motiongraph.core.errors import FormatError
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.asf import read_asf
from motiongraph.mocap.bvh import read_bvh
from tests.paths import DATA, ROOT

ROOT = ROOT / "assets" / "mocap"
DATA = DATA
SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

JUNK = [b"nan", b"NaN", b"inf", b"-inf", b"1e999", b"", b"-", b"--1", b"+", b".", b"1.2.3",
        b"0x10", b"\xc2\xb2", b"\xd9\xa3", b"\xff\xfe", b"\x00", b"\x07", b"{", b"}", b"(",
        b")", b"((", b"#", b":", b"root", b"begin", b"end", b"End", b"Site", b"JOINT",
        b"ROOT", b"OFFSET", b"CHANNELS", b"MOTION", b"Frames:", b"Frame Time:", b":root",
        b":bonedata", b":hierarchy", b"dof", b"limits", b"l", b"tx", b"Xrotation", b"\r",
        b"\r\n", b"\n", b"\t", b"99999999999999999999999", b"-0", b"1e-320", b"7"]
#: Replacements for numbers: out of every bound the readers set, and of any length.
NUMBERS = [b"1e300", b"-1e300", b"5e-324", b"1e9", b"1000000001", b"nan", b"inf", b"-inf",
           b"9" * 5000, b"1" * 4300, b"-" + b"8" * 400, b"0", b"0.0", b"1e-5", b"4294967296"]


def _head_amc(frames: int) -> bytes:
    lines = (ROOT / "cmu16" / "16_15.amc").read_bytes().split(b"\n")
    return b"\n".join(lines[: 3 + 30 * frames]) + b"\n"


def _head_bvh(frames: int) -> bytes:
    text = (ROOT / "bvh" / "16_15.bvh").read_bytes()
    head, body = text.split(b"MOTION", 1)
    rows = body.strip().split(b"\n")[2 : 2 + frames]
    return head + b"MOTION\nFrames: %d\nFrame Time: 0.00833333\n" % frames + b"\n".join(rows)


SOURCES = {
    "asf": [(ROOT / "cmu16" / "16.asf").read_bytes(), (DATA / "slide.asf").read_bytes()],
    "amc": [_head_amc(6), (DATA / "slide.amc").read_bytes()],
    "bvh": [_head_bvh(6), (DATA / "odd_channels.bvh").read_bytes()],
}

_op = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("flip"), st.floats(0, 1), st.integers(0, 255)),
    st.tuples(st.just("insert"), st.floats(0, 1), st.sampled_from(JUNK)),
    st.tuples(st.just("insert_bytes"), st.floats(0, 1), st.binary(min_size=1, max_size=8)),
    st.tuples(st.just("delete"), st.floats(0, 1), st.integers(1, 40)),
    st.tuples(st.just("token"), st.floats(0, 1), st.sampled_from(JUNK)),
    st.tuples(st.just("drop_line"), st.floats(0, 1)),
    st.tuples(st.just("repeat_line"), st.floats(0, 1)),
    st.tuples(st.just("number"), st.floats(0, 1), st.sampled_from(NUMBERS)),
    st.tuples(st.just("crlf"), st.just(0.0)),
    st.tuples(st.just("bom"), st.just(0.0)),
)
_NUMBER = re.compile(rb"-?[0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?")


def mutate(data: bytes, ops: list[tuple]) -> bytes:
    """Apply mutations; positions are fractions of the current length."""
    for op in ops:
        kind, frac = op[0], op[1]
        at = int(frac * len(data))
        if kind == "truncate":
            data = data[:at]
        elif kind == "flip" and data:
            at = min(at, len(data) - 1)
            data = data[:at] + bytes([op[2]]) + data[at + 1 :]
        elif kind in ("insert", "insert_bytes"):
            data = data[:at] + op[2] + data[at:]
        elif kind == "delete":
            data = data[:at] + data[at + op[2] :]
        elif kind == "number":
            spans = [m.span() for m in _NUMBER.finditer(data)]
            if spans:
                lo, hi = spans[min(int(frac * len(spans)), len(spans) - 1)]
                data = data[:lo] + op[2] + data[hi:]
        elif kind == "crlf":
            data = data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n")
        elif kind == "bom":
            data = b"\xef\xbb\xbf" + data
        elif kind == "token":
            tokens = data.split(b" ")
            tokens[min(int(frac * len(tokens)), len(tokens) - 1)] = op[2]
            data = b" ".join(tokens)
        else:
            lines = data.split(b"\n")
            k = min(int(frac * len(lines)), len(lines) - 1)
            lines[k : k + 1] = [] if kind == "drop_line" else [lines[k], lines[k]]
            data = b"\n".join(lines)
    return data


mutations = st.lists(_op, min_size=1, max_size=4)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def skeleton():
    return read_asf(ROOT / "cmu16" / "16.asf")


@pytest.fixture(scope="module")
def slide_skeleton():
    return read_asf(DATA / "slide.asf")


def check_motion(m) -> None:
    assert np.all(np.isfinite(m.root_positions)) and np.all(np.isfinite(m.rotations))
    assert m.translations is None or np.all(np.isfinite(m.translations))
    assert np.isfinite(m.fps) and m.fps > 0


def check_error(exc: FormatError, path: Path) -> None:
    """One line, naming the file first, with what is quoted kept short."""
    message = str(exc)
    assert message.startswith(str(path))
    assert "\n" not in message
    assert len(message) < len(str(path)) + 300


@SETTINGS
@given(source=st.integers(0, 1), ops=mutations)
def test_mutated_asf_raises_only_format_error(scratch, source, ops):
    path = scratch / "fuzz.asf"
    path.write_bytes(mutate(SOURCES["asf"][source], ops))
    try:
        asf = read_asf(path)
    except FormatError as exc:
        check_error(exc, path)
        return
    assert np.all(np.isfinite(asf.skeleton.offsets))


@SETTINGS
@given(source=st.integers(0, 1), ops=mutations)
def test_mutated_amc_raises_only_format_error(scratch, skeleton, slide_skeleton, source, ops):
    path = scratch / "fuzz.amc"
    path.write_bytes(mutate(SOURCES["amc"][source], ops))
    try:
        m = read_amc(path, skeleton if source == 0 else slide_skeleton)
    except FormatError as exc:
        check_error(exc, path)
        return
    check_motion(m)


@SETTINGS
@given(source=st.integers(0, 1), ops=mutations)
def test_mutated_bvh_raises_only_format_error(scratch, source, ops):
    path = scratch / "fuzz.bvh"
    path.write_bytes(mutate(SOURCES["bvh"][source], ops))
    try:
        m = read_bvh(path)
    except FormatError as exc:
        check_error(exc, path)
        return
    check_motion(m)


@SETTINGS
@given(ops=mutations)
def test_mutated_asf_under_an_amc_raises_only_format_error(scratch, ops):
    asf_path = scratch / "fuzz_skel.asf"
    asf_path.write_bytes(mutate(SOURCES["asf"][1], ops))
    try:
        m = read_amc(DATA / "slide.amc", asf_path)
    except FormatError:
        return
    check_motion(m)


@SETTINGS
@given(frames=st.one_of(st.integers(0, 12).map(lambda n: b"%d" % n),
                        st.sampled_from([b"10000000", b"999999999", b"9" * 5000])),
       rows=st.integers(0, 8))
def test_bvh_frame_counts_that_lie_are_format_errors(scratch, frames, rows):
    path = scratch / "count.bvh"
    head, body = SOURCES["bvh"][0].split(b"MOTION", 1)
    lines = body.strip().split(b"\n")[2 : 2 + rows]
    text = head + b"MOTION\nFrames: " + frames + b"\nFrame Time: 0.00833333\n" + b"\n".join(lines)
    path.write_bytes(text)
    try:
        m = read_bvh(path)
    except FormatError as exc:
        check_error(exc, path)
        assert frames != b"%d" % len(lines)
        return
    assert frames == b"%d" % len(lines) == b"%d" % m.num_frames
    check_motion(m)
