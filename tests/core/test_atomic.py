"""Atomic output files: the umask's mode, errors naming the target, output checks."""

from __future__ import annotations

import os
import stat

import pytest

from motiongraph.core.atomic import (
    atomic_open,
    atomic_write_text,
    check_output_folder,
    check_output_path,
)
from motiongraph.core.errors import MotionGraphError


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def test_atomic_files_get_the_mode_the_umask_gives(tmp_path, umask_022):
    atomic_write_text(tmp_path / "out.txt", "x\n")
    assert stat.S_IMODE((tmp_path / "out.txt").stat().st_mode) == 0o644


def test_atomic_files_follow_a_stricter_umask(tmp_path):
    old = os.umask(0o077)
    try:
        atomic_write_text(tmp_path / "out.txt", "x\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out.txt").stat().st_mode) == 0o600


def test_an_atomic_write_into_a_missing_folder_names_the_target(tmp_path):
    target = tmp_path / "nowhere" / "out.txt"
    with pytest.raises(FileNotFoundError) as info:
        atomic_write_text(target, "x")
    assert info.value.filename == str(target)


def test_a_failed_write_names_the_target_and_leaves_no_temporary_file(tmp_path):
    target = tmp_path / "out.bin"
    with pytest.raises(OSError, match="No space left") as info:
        with atomic_open(target, "wb"):
            raise OSError(28, "No space left on device")
    assert info.value.filename == str(target)
    assert list(tmp_path.iterdir()) == []


def test_an_os_error_about_another_file_passes_through_unchanged(tmp_path):
    with pytest.raises(FileNotFoundError) as info:
        with atomic_open(tmp_path / "out.txt") as handle:
            handle.write("x")
            open(tmp_path / "missing.txt")
    assert info.value.filename == str(tmp_path / "missing.txt")
    assert list(tmp_path.iterdir()) == []


def test_check_output_path_refuses_a_missing_folder_naming_the_path(tmp_path):
    target = tmp_path / "nowhere" / "run.jsonl"
    with pytest.raises(MotionGraphError, match=r"--log .*nowhere/run.jsonl: the folder .* "
                                               "does not exist"):
        check_output_path(target, "--log")


def test_check_output_path_refuses_a_folder_and_a_fifo(tmp_path):
    with pytest.raises(MotionGraphError, match="is a folder"):
        check_output_path(tmp_path, "--record")
    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(MotionGraphError, match="not a regular file"):
        check_output_path(tmp_path / "pipe")


def test_check_output_path_refuses_a_file_as_its_folder(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(MotionGraphError, match="is not a folder"):
        check_output_path(tmp_path / "file" / "out.bvh")


def test_check_output_path_accepts_a_new_or_existing_file(tmp_path):
    assert check_output_path(tmp_path / "new.txt") == tmp_path / "new.txt"
    (tmp_path / "old.txt").write_text("x")
    assert check_output_path(tmp_path / "old.txt") == tmp_path / "old.txt"


def test_check_output_folder_accepts_a_folder_to_be_made_and_refuses_a_file(tmp_path):
    assert check_output_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    (tmp_path / "f").write_text("x")
    with pytest.raises(MotionGraphError, match="is not a folder"):
        check_output_folder(tmp_path / "f", "--out")
    with pytest.raises(MotionGraphError, match="cannot be made"):
        check_output_folder(tmp_path / "f" / "sub", "--out")
