"""The AMC reader works a block at a time: the same clip, and the same messages, whatever
the block size, and a bound on the frames it reads before it has read the whole file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motiongraph.core.errors import FormatError
from motiongraph.mocap import amc
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.asf import read_asf
from tests.paths import ROOT

CMU = ROOT / "assets" / "mocap" / "cmu16"
TAKE = (CMU / "16_15.amc").read_text()


@pytest.fixture(scope="module")
def asf():
    return read_asf(CMU / "16.asf")


@pytest.fixture(scope="module")
def whole(asf):
    return read_amc(CMU / "16_15.amc", asf)


def frames_of(text: str) -> tuple[str, list[str]]:
    """The header, and the frames of an AMC text (each a frame-number line and its bones)."""
    lines = text.split("\n")
    start = next(i for i, line in enumerate(lines) if line.strip().isdigit())
    header = "\n".join(lines[:start]) + "\n"
    body, frames = lines[start:], []
    for line in body:
        if line.strip().isdigit():
            frames.append(line + "\n")
        elif line:
            frames[-1] += line + "\n"
    return header, frames


def read_in_blocks(monkeypatch, path: Path, asf, chars: int, piece: int | None = None):
    monkeypatch.setattr(amc, "BLOCK_CHARS", chars)
    if piece is not None:
        monkeypatch.setattr(amc, "BODY_PIECE_CHARS", piece)
    return read_amc(path, asf)


@pytest.mark.parametrize("chars", [64, 1000, 4096, 100_003])
def test_small_blocks_read_the_same_clip(monkeypatch, tmp_path, asf, whole, chars):
    header, frames = frames_of(TAKE)
    p = tmp_path / "head.amc"
    p.write_text(header + "".join(frames[:200]))
    m = read_in_blocks(monkeypatch, p, asf, chars)
    assert m.num_frames == 200
    assert np.array_equal(m.rotations, whole.rotations[:200])
    assert np.array_equal(m.root_positions, whole.root_positions[:200])
    assert np.array_equal(m.raw.values, whole.raw.values[:200])


def test_blocks_of_shuffled_and_regular_frames_read_the_same(monkeypatch, tmp_path, asf,
                                                             whole):
    # frames 50-59 list their bones backwards: those pieces go line by line, the rest fast
    header, frames = frames_of(TAKE)
    mixed = []
    for k, f in enumerate(frames[:150]):
        if 50 <= k < 60:
            number, *bones = f.rstrip("\n").split("\n")
            f = "\n".join([number, *reversed(bones)]) + "\n"
        mixed.append(f)
    p = tmp_path / "mixed.amc"
    p.write_text(header + "".join(mixed))
    for chars in (300, 5000, 1 << 22):
        m = read_in_blocks(monkeypatch, p, asf, chars)
        assert np.array_equal(m.raw.values, whole.raw.values[:150])


def test_a_frame_longer_than_a_piece_is_read_line_by_line(monkeypatch, tmp_path, asf, whole):
    header, frames = frames_of(TAKE)
    number, *bones = frames[1].rstrip("\n").split("\n")
    # frame 2 padded with 3,000 comment lines: longer than a piece, with no frame start
    padded = "\n".join([number, *(["# padding"] * 3000), *bones]) + "\n"
    p = tmp_path / "padded.amc"
    p.write_text(header + frames[0] + padded + "".join(frames[2:40]))
    m = read_in_blocks(monkeypatch, p, asf, 2000, piece=5000)
    assert np.array_equal(m.raw.values, whole.raw.values[:40])


@pytest.mark.parametrize("chars", [200, 3000, 1 << 22])
def test_a_repeated_bone_is_named_at_its_line_whatever_the_block(monkeypatch, tmp_path, asf,
                                                                 chars):
    header, frames = frames_of(TAKE)
    lines = (header + "".join(frames[:120])).split("\n")
    at = 3 + 30 * 100 + 5  # a bone line of frame 101
    lines.insert(at, lines[at - 1])
    p = tmp_path / "twice.amc"
    p.write_text("\n".join(lines))
    with pytest.raises(FormatError) as e:
        read_in_blocks(monkeypatch, p, asf, chars)
    assert e.value.line == at + 1
    assert "once in frame 101" in str(e.value)


@pytest.mark.parametrize("chars", [200, 1 << 22])
def test_a_frame_number_out_of_sequence_is_named_at_its_line(monkeypatch, tmp_path, asf,
                                                             chars):
    header, frames = frames_of(TAKE)
    frames[70] = frames[70].replace("71\n", "75\n", 1)
    p = tmp_path / "skip.amc"
    p.write_text(header + "".join(frames[:100]))
    with pytest.raises(FormatError) as e:
        read_in_blocks(monkeypatch, p, asf, chars)
    assert e.value.line == 3 + 30 * 70 + 1
    assert "frame number 71" in str(e.value)


def test_a_take_repeated_in_one_file_fails_at_the_repeat_without_reading_on(
        monkeypatch, tmp_path, asf):
    # a whole take written 40 times with CR line ends (as a damaged copy might be)
    header, frames = frames_of(TAKE)
    once = "".join(frames)
    p = tmp_path / "repeated.amc"
    p.write_bytes((header + once * 40).replace("\n", "\r").encode())
    with pytest.raises(FormatError) as e:
        read_amc(p, asf)
    assert e.value.line == 3 + 30 * len(frames) + 1
    assert f"frame number {len(frames) + 1}" in str(e.value)


def test_more_frames_than_the_bound_fail_before_the_file_is_read(monkeypatch, tmp_path, asf):
    header, frames = frames_of(TAKE)
    p = tmp_path / "long.amc"
    p.write_text(header + "".join(frames[:300]))
    monkeypatch.setattr(amc, "MAX_JOINT_FRAMES", 100 * asf.skeleton.num_joints)
    monkeypatch.setattr(amc, "BLOCK_CHARS", 4000)
    with pytest.raises(FormatError, match="frames × joints"):
        read_amc(p, asf)


def test_a_line_without_end_is_refused_at_the_bound(monkeypatch, tmp_path, asf):
    # a line is measured as it runs on from block to block (one block is bounded anyway)
    monkeypatch.setattr(amc, "BLOCK_CHARS", 4000)
    header, frames = frames_of(TAKE)
    p = tmp_path / "endless.amc"
    p.write_text(header + frames[0] + "root " + "1 " * 100_000)
    with pytest.raises(FormatError, match="lines of at most") as e:
        read_amc(p, asf)
    assert e.value.line == 3 + 30 + 1
