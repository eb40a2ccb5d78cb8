"""The writers stream a block of frames at a time and write the bytes they always wrote.

The golden digests below are the SHA-256 of the files the whole-array writers of commit
c85f19e (before streaming) wrote for the same cases (``_case_bytes`` run against that
checkout): the streaming writers must reproduce them byte for byte, whatever the block size.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.motion import Motion
from motiongraph.core.resample import resample
from motiongraph.mocap import amc_writer, bvh_writer
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.amc_writer import write_amc
from motiongraph.mocap.asf import read_asf
from motiongraph.mocap.bvh import read_bvh
from motiongraph.mocap.bvh_writer import write_bvh
from tests.paths import DATA, MOCAP

#: Frames of the long cases: more than two blocks of 4,096, ending in a partial one.
LONG_FRAMES = 9001


def _tile(motion: Motion, frames: int) -> Motion:
    """The clip repeated end to end to ``frames`` frames, its raw numbers dropped, each
    repeat turned a further 37° about the vertical (so the root angles keep winding)."""
    reps = -(-frames // motion.num_frames)
    turn = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.deg2rad(37.0 * np.arange(reps)))
    rot = np.concatenate([motion.rotations] * reps)[:frames].copy()
    rep = np.repeat(np.arange(reps), motion.num_frames)[:frames]
    rot[:, 0] = quat.mul(turn[rep], rot[:, 0])
    pos = np.concatenate([motion.root_positions] * reps)[:frames]
    trans = (None if motion.translations is None
             else np.concatenate([motion.translations] * reps)[:frames])
    return replace(motion, root_positions=pos, rotations=rot, translations=trans, raw=None)


def _cases() -> dict[str, tuple[Motion, str, object]]:
    """name -> (clip, output format, source ASF or None)."""
    asf = read_asf(MOCAP / "cmu16" / "16.asf")
    amc = read_amc(MOCAP / "cmu16" / "16_15.amc", asf)
    bvh = read_bvh(MOCAP / "bvh" / "16_15.bvh")
    slide_asf = read_asf(DATA / "slide.asf")
    slide = read_amc(DATA / "slide.amc", slide_asf)
    resampled = resample(amc, 50)  # no raw numbers: every joint is decomposed
    return {
        "amc take -> bvh": (amc, "bvh", None),
        "amc take -> amc": (amc, "amc", asf),
        "bvh take -> bvh": (bvh, "bvh", None),
        "bvh take -> amc": (bvh, "amc", None),
        "resampled amc -> amc": (resampled, "amc", asf),
        "resampled amc -> bvh": (resampled, "bvh", None),
        "long decomposed amc -> amc": (_tile(resampled, LONG_FRAMES), "amc", asf),
        "long decomposed bvh -> bvh": (_tile(resample(bvh, 60), LONG_FRAMES), "bvh", None),
        "translations and lengths -> amc": (slide, "amc", slide_asf),
        "translations and lengths -> bvh": (slide, "bvh", None),
    }


def _case_bytes(motion: Motion, fmt: str, source_asf, folder: Path) -> bytes:
    """The bytes of the file (BVH) or of the ASF then the AMC that the writer writes."""
    if fmt == "bvh":
        write_bvh(folder / "out.bvh", motion)
        return (folder / "out.bvh").read_bytes()
    write_amc(folder / "out.amc", motion, folder / "out.asf", source_asf=source_asf)
    return (folder / "out.asf").read_bytes() + (folder / "out.amc").read_bytes()


#: SHA-256 of the bytes of commit c85f19e's whole-array writers.
GOLDEN = {
    "amc take -> bvh":
        "1f7cdad7a47bb8a2e2066594552515950721e82e4406c85c261ae15c8a6740e1",
    "amc take -> amc":
        "1513b5c1827ee4795ecfced07c6a41611f5d872272667ba833f319ce84a936d6",
    "bvh take -> bvh":
        "ce757e6ac7c92164c70d19439c387c20194f888681e6e671dd8fad3beb643e76",
    "bvh take -> amc":
        "776bbf0b04aec008994582e51b8eda54f39b9e14a57527e635455c04e26187ff",
    "resampled amc -> amc":
        "8c63318b3b6542bc7ccb1f01324542cffd6fda33427e0f26e2d92ff305ccf6dc",
    "resampled amc -> bvh":
        "0d7adfda1012e47e28dab4859935b3283f0196675f41f6f85ba65386a13329c0",
    "long decomposed amc -> amc":
        "7231fba2b59c62b451c21ae9005186d0d4b55d045cb84bc6b465fbead432b675",
    "long decomposed bvh -> bvh":
        "06c32dc486a13437bcb2cccfcc50e12b30a860af87d0496946b398bcf967353c",
    "translations and lengths -> amc":
        "dab7a5cf636d70ed70f2a8c010bd2491375a73ea7dfd24c9b36e5383e72773c4",
    "translations and lengths -> bvh":
        "c3bf4f32292474056ead6afca671e439fb14a173d010010e89ecb0269ad40554",
}


@pytest.fixture(scope="module")
def cases():
    return _cases()


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_streaming_writers_write_the_bytes_of_the_whole_array_writers(tmp_path, cases, name):
    data = _case_bytes(*cases[name], tmp_path)
    assert hashlib.sha256(data).hexdigest() == GOLDEN[name]


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_blocks_of_seven_frames_write_the_same_bytes(tmp_path, cases, name, monkeypatch):
    # 7 frames a block (and 3 lines a text chunk): every block boundary a decomposition,
    # an unwrap and a frame number must continue across
    monkeypatch.setattr(bvh_writer, "BLOCK_FRAMES", 7)
    monkeypatch.setattr(amc_writer, "BLOCK_FRAMES", 7)
    monkeypatch.setattr(bvh_writer, "CHUNK_FRAMES", 3)
    monkeypatch.setattr(amc_writer, "CHUNK_FRAMES", 3)
    data = _case_bytes(*cases[name], tmp_path)
    assert hashlib.sha256(data).hexdigest() == GOLDEN[name]


def _overflowing_at_the_end(motion: Motion) -> Motion:
    """The clip with its last root position at 1e300 m (finite, but not in tiny units)."""
    pos = np.array(motion.root_positions)
    pos[-1] = 1e300
    return replace(motion, root_positions=pos, raw=None)


def test_a_value_overflowing_in_a_late_block_leaves_no_bvh(tmp_path, cases, monkeypatch):
    monkeypatch.setattr(bvh_writer, "BLOCK_FRAMES", 7)
    clip = _overflowing_at_the_end(cases["amc take -> bvh"][0])
    (tmp_path / "old.bvh").write_text("old")
    with pytest.raises(ValueError, match="non-finite values cannot be written"):
        write_bvh(tmp_path / "old.bvh", clip, unit_m=1e-10)
    assert [p.name for p in tmp_path.iterdir()] == ["old.bvh"]
    assert (tmp_path / "old.bvh").read_text() == "old"


def test_a_value_overflowing_in_a_late_block_leaves_neither_asf_nor_amc(
    tmp_path, cases, monkeypatch
):
    monkeypatch.setattr(amc_writer, "BLOCK_FRAMES", 7)
    clip = _overflowing_at_the_end(cases["amc take -> amc"][0])
    with pytest.raises(ValueError, match="non-finite values cannot be written"):
        # one ASF unit is 2.54e-12 m: 1e300 m is 4e311 units
        write_amc(tmp_path / "x.amc", clip, tmp_path / "x.asf", length_scale=1e10)
    assert list(tmp_path.iterdir()) == []
