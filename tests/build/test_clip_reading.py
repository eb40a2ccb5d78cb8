"""Large clip sets are read in worker processes, with the same result and errors as in order."""

from __future__ import annotations

import os

import numpy as np
import pytest

from motiongraph.build import clipset
from motiongraph.build.clipset import load_clipset
from motiongraph.build.manifest import ClipSpec
from motiongraph.core.errors import FormatError
from tests.paths import DATA, MOCAP

ASF16 = MOCAP / "cmu16" / "16.asf"


def specs() -> list[ClipSpec]:
    names = ["16_15.amc", "16_16.amc", "16_35.amc", "16_01.amc"]
    return [ClipSpec(MOCAP / "cmu16" / n, "auto", asf=ASF16) for n in names] + [
        ClipSpec(DATA / "127_03_walk60.amc", "walk", asf=DATA / "127.asf")
    ]


def test_clips_read_in_worker_processes_equal_clips_read_in_order(monkeypatch):
    alone = load_clipset(specs(), 30.0)
    monkeypatch.setattr(clipset, "_PARALLEL_MIN_BYTES", 0)
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one CPU: clips are always read in order")
    assert clipset._reader_processes(specs()) == min(len(os.sched_getaffinity(0)), 5)
    done: list[tuple[int, int]] = []
    together = load_clipset(specs(), 30.0, progress=lambda d, t: done.append((d, t)))
    assert done == [(k, 5) for k in range(1, 6)]
    for name in ("root_positions", "rotations", "positions", "starts", "stops",
                 "frame_labels", "source_first", "source_fps"):
        np.testing.assert_array_equal(getattr(alone, name), getattr(together, name))
    assert alone.clip_names == together.clip_names
    assert alone.source_sha256 == together.source_sha256


def test_a_bad_clip_read_in_a_worker_process_gives_its_one_line_error(monkeypatch, tmp_path):
    bad = tmp_path / "16_99.amc"
    text = (MOCAP / "cmu16" / "16_15.amc").read_text().splitlines()
    text[40] = "lfemur 1.0 two 3.0"
    bad.write_text("\n".join(text) + "\n")
    clips = [*specs()[:2], ClipSpec(bad, "walk", asf=ASF16), *specs()[2:]]
    with pytest.raises(FormatError) as serial:
        load_clipset(clips, 30.0)
    monkeypatch.setattr(clipset, "_PARALLEL_MIN_BYTES", 0)
    with pytest.raises(FormatError) as pooled:
        load_clipset(clips, 30.0)
    assert str(pooled.value) == str(serial.value)
    assert pooled.value.line == serial.value.line == 41
