"""The BVH reader works a block at a time: the same clip, and the same messages, whatever
the block size, and nothing allocated for frames that are not in the file."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core.errors import FormatError
from motiongraph.mocap import bvh
from motiongraph.mocap.bvh import read_bvh
from tests.paths import ROOT

BVH_16_15 = ROOT / "assets" / "mocap" / "bvh" / "16_15.bvh"
TEXT = BVH_16_15.read_text()
HEAD, _, MOTION = TEXT.partition("MOTION\n")
FRAME_LINES = [line for line in MOTION.split("\n")[2:] if line.strip()]


@pytest.fixture(scope="module")
def whole():
    return read_bvh(BVH_16_15)


def clip(frames: list[str], count: int | None = None) -> str:
    n = len(frames) if count is None else count
    return (HEAD + f"MOTION\nFrames: {n}\nFrame Time: 0.008333\n" + "\n".join(frames)
            + "\n")


@pytest.mark.parametrize("chars", [50, 999, 20_000, 1 << 22])
def test_small_blocks_read_the_same_clip(monkeypatch, tmp_path, whole, chars):
    p = tmp_path / "c.bvh"
    p.write_text(clip(FRAME_LINES))
    monkeypatch.setattr(bvh, "BLOCK_CHARS", chars)
    m = read_bvh(p)
    assert np.array_equal(m.raw.values, whole.raw.values)
    assert np.array_equal(m.rotations, whole.rotations)


@pytest.mark.parametrize("chars", [50, 20_000, 1 << 22])
def test_a_short_row_is_named_at_its_line_whatever_the_block(monkeypatch, tmp_path, chars):
    rows = list(FRAME_LINES[:300])
    rows[250] = " ".join(rows[250].split()[:-1])
    p = tmp_path / "c.bvh"
    p.write_text(clip(rows))
    monkeypatch.setattr(bvh, "BLOCK_CHARS", chars)
    with pytest.raises(FormatError, match="channel values a frame") as e:
        read_bvh(p)
    assert e.value.line == HEAD.count("\n") + 3 + 251


@pytest.mark.parametrize("chars", [50, 20_000, 1 << 22])
def test_more_rows_than_frames_says_are_named_at_the_first_extra(monkeypatch, tmp_path,
                                                                  chars):
    p = tmp_path / "c.bvh"
    p.write_text(clip(FRAME_LINES[:300], count=200))
    monkeypatch.setattr(bvh, "BLOCK_CHARS", chars)
    with pytest.raises(FormatError, match="200 frames as 'Frames:' says, found more data") as e:
        read_bvh(p)
    assert e.value.line == HEAD.count("\n") + 3 + 201


@pytest.mark.parametrize("chars", [50, 1 << 22])
def test_a_truncated_file_names_its_last_row(monkeypatch, tmp_path, chars):
    p = tmp_path / "c.bvh"
    p.write_text(clip(FRAME_LINES[:120], count=400_000) + "\n\n")
    monkeypatch.setattr(bvh, "BLOCK_CHARS", chars)
    with pytest.raises(FormatError, match=r"400000 frames as 'Frames:' says, found 120 "
                       r"\(truncated file\?\)") as e:
        read_bvh(p)
    assert e.value.line == HEAD.count("\n") + 3 + 120


def test_a_hierarchy_without_end_is_refused_at_the_bound(monkeypatch, tmp_path):
    monkeypatch.setattr(bvh, "BLOCK_CHARS", 1000)
    monkeypatch.setattr(bvh, "MAX_HIERARCHY_CHARS", 5000)
    p = tmp_path / "c.bvh"
    p.write_text(HEAD * 3)
    with pytest.raises(FormatError, match="MOTION within 5000 characters of hierarchy"):
        read_bvh(p)
