"""Large clip sets are read in worker processes, with the same result and errors as in order."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from motiongraph.build import clipset
from motiongraph.build.clipset import load_clipset
from motiongraph.build.manifest import ClipSpec
from motiongraph.core.errors import FormatError
from tests.paths import DATA, MOCAP, ROOT

ASF16 = MOCAP / "cmu16" / "16.asf"


def specs() -> list[ClipSpec]:
    names = ["16_15.amc", "16_16.amc", "16_35.amc", "16_01.amc"]
    return [ClipSpec(MOCAP / "cmu16" / n, "auto", asf=ASF16) for n in names] + [
        ClipSpec(DATA / "127_03_walk60.amc", "walk", asf=DATA / "127.asf")
    ]


def _alone(check: str, *args: str) -> None:
    """Run ``check`` of this module in a fresh Python process. The reader forks its workers
    only in a process that runs no other thread, and a pytest-xdist worker does (so there
    every set is read in order)."""
    code = f"import sys; from tests.build import test_clip_reading as t; t.{check}(*sys.argv[1:])"
    r = subprocess.run([sys.executable, "-c", code, *args], cwd=ROOT, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-4000:]


def check_pooled_equals_in_order() -> None:
    assert threading.active_count() == 1
    alone = load_clipset(specs(), 30.0)
    clipset._PARALLEL_MIN_BYTES = 0
    assert clipset._reader_processes(specs()) == min(len(os.sched_getaffinity(0)), 5)
    done: list[tuple[int, int]] = []
    together = load_clipset(specs(), 30.0, progress=lambda d, t: done.append((d, t)))
    assert done == [(k, 5) for k in range(1, 6)]
    for name in ("root_positions", "rotations", "positions", "starts", "stops",
                 "frame_labels", "source_first", "source_fps"):
        np.testing.assert_array_equal(getattr(alone, name), getattr(together, name))
    assert alone.clip_names == together.clip_names
    assert alone.source_sha256 == together.source_sha256


def check_pooled_error_equals_in_order(folder: str) -> None:
    assert threading.active_count() == 1
    bad = Path(folder) / "16_99.amc"
    text = (MOCAP / "cmu16" / "16_15.amc").read_text().splitlines()
    text[40] = "lfemur 1.0 two 3.0"
    bad.write_text("\n".join(text) + "\n")
    clips = [*specs()[:2], ClipSpec(bad, "walk", asf=ASF16), *specs()[2:]]
    with pytest.raises(FormatError) as serial:
        load_clipset(clips, 30.0)
    clipset._PARALLEL_MIN_BYTES = 0
    assert clipset._reader_processes(clips) > 1
    with pytest.raises(FormatError) as pooled:
        load_clipset(clips, 30.0)
    assert str(pooled.value) == str(serial.value)
    assert pooled.value.line == serial.value.line == 41


def test_clips_read_in_worker_processes_equal_clips_read_in_order():
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one CPU: clips are always read in order")
    _alone("check_pooled_equals_in_order")


def test_a_bad_clip_read_in_a_worker_process_gives_its_one_line_error(tmp_path):
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one CPU: clips are always read in order")
    _alone("check_pooled_error_equals_in_order", str(tmp_path))

