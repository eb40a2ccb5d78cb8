"""The build's target: temp files of killed builds removed by the next build of the same
target, one build at a time per target, and messages that name the target."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time

import pytest

from motiongraph.build.target import claim_target, lock_path, stale_temp_files
from motiongraph.cli import build, convert
from motiongraph.core.atomic import atomic_open
from motiongraph.core.errors import BuildError
from tests.paths import MOCAP

CLIPS = [str(MOCAP / "cmu16" / f"16_{n}.amc") for n in (15, 16, 17)]


def test_stale_temp_files_match_only_the_atomic_writer_names_of_that_target(tmp_path):
    target = tmp_path / "g.bin"
    names = [".g.bin.abcd_123.tmp", ".g.bin.ab.tmp", ".g.bin.abcd1234.tmp", ".h.bin.abcd1234.tmp",
             "g.bin.abcd1234.tmp", ".g.bin.ABCD1234.tmp"]
    for name in names:
        (tmp_path / name).write_bytes(b"x")
    assert [p.name for p in stale_temp_files(target)] == [".g.bin.abcd1234.tmp",
                                                          ".g.bin.abcd_123.tmp"]


def test_the_atomic_writer_names_its_temp_files_as_claim_target_expects(tmp_path):
    target = tmp_path / "g.bin"
    with atomic_open(target, "wb") as handle:
        handle.write(b"x")
        during = sorted(p.name for p in tmp_path.iterdir())
        assert [p.name for p in stale_temp_files(target)] == during
    assert len(during) == 1
    assert stale_temp_files(target) == []


def test_claim_target_removes_stale_temps_and_its_lock_file(tmp_path):
    target = tmp_path / "g.bin"
    stale = tmp_path / ".g.bin.k2j4x9qz.tmp"
    stale.write_bytes(bytes(1 << 20))
    other = tmp_path / ".other.bin.k2j4x9qz.tmp"
    other.write_bytes(b"x")
    with claim_target(target) as removed:
        assert removed == [stale]
        assert lock_path(target).exists()
    assert not stale.exists() and other.exists()
    assert not lock_path(target).exists()


def test_a_second_build_of_a_target_being_built_is_refused_and_keeps_its_temp(tmp_path):
    target = tmp_path / "g.bin"
    live = tmp_path / ".g.bin.abcdefgh.tmp"
    live.write_bytes(b"being written")
    fd = os.open(lock_path(target), os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        with pytest.raises(BuildError, match=r"g\.bin: another mgbuild is writing this file"):
            with claim_target(target):
                pass
        assert live.exists()
    finally:
        os.close(fd)


def test_the_next_mgbuild_removes_the_temp_file_of_a_killed_build(tmp_path, caplog):
    target = tmp_path / "g.bin"
    # A build killed while writing: its lock is gone with the process, its temp file stays.
    child = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time\n"
         "from motiongraph.build.target import claim_target\n"
         "from motiongraph.core.atomic import atomic_open\n"
         "with claim_target(sys.argv[1]), atomic_open(sys.argv[1], 'wb') as h:\n"
         "    h.write(bytes(1 << 20)); h.flush(); print('ready', flush=True); time.sleep(60)\n",
         str(target)],
        stdout=subprocess.PIPE, text=True,
    )
    try:
        assert child.stdout.readline().strip() == "ready"
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=30)
    finally:
        child.stdout.close()
    left = stale_temp_files(target)
    assert len(left) == 1 and left[0].stat().st_size == 1 << 20
    time.sleep(0.01)
    assert build.main(["-q", "-o", str(target), *CLIPS]) == 0
    assert target.exists() and stale_temp_files(target) == []
    assert not lock_path(target).exists()
    assert left[0].name in caplog.text and "killed" in caplog.text


def test_mgbuild_and_mgconvert_write_errors_name_the_target_not_the_temp(tmp_path, capsys):
    # /proc refuses new files (also to root), so the atomic writer's mkstemp fails there.
    if not os.path.isdir("/proc/self"):
        pytest.skip("needs /proc")
    assert build.main(["-q", "-o", "/proc/g.bin", *CLIPS]) == 2
    assert convert.main([str(MOCAP / "bvh" / "16_15.bvh"), "-o", "/proc/w.bvh"]) == 2
    assert convert.main([str(MOCAP / "bvh" / "16_15.bvh"), "-o", "/proc/w.amc"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("mgbuild: error: /proc/g.bin: cannot write")
    assert lines[1].startswith("mgconvert: error: /proc/w.bvh: cannot write")
    assert lines[2].startswith("mgconvert: error: /proc/w.amc: cannot write")
    assert ".tmp" not in "\n".join(lines)
