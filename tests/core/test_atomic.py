"""Atomic output files: the umask's mode, errors naming the target, output checks, groups
of files renamed together."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from motiongraph.core import atomic
from motiongraph.core.atomic import (
    atomic_open,
    atomic_open_group,
    atomic_write_text,
    check_output_folder,
    check_output_path,
    failed_write,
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


# -- groups of files ------------------------------------------------------------------------


def _failing_nth_replace(monkeypatch, n: int | None) -> list[tuple[str, str]]:
    """Make the ``n``-th os.replace of the atomic module fail (ENOSPC; None: none fails);
    the calls, in order."""
    calls: list[tuple[str, str]] = []
    real = os.replace

    def replace(src, dst):
        calls.append((os.fspath(src), os.fspath(dst)))
        if len(calls) == n:
            raise OSError(28, "No space left on device", os.fspath(src))
        real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", replace)
    return calls


def test_a_group_appears_only_when_every_file_is_written(tmp_path):
    a, b = tmp_path / "x.asf", tmp_path / "x.amc"
    with atomic_open_group([a, b]) as (ha, hb):
        ha.write("skeleton\n")
        assert list(tmp_path.glob("x.*")) == []  # nothing renamed while writing
        hb.write("motion\n")
    assert (a.read_text(), b.read_text()) == ("skeleton\n", "motion\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.amc", "x.asf"]


def test_a_group_is_renamed_in_the_order_given(tmp_path, monkeypatch):
    calls = _failing_nth_replace(monkeypatch, None)
    with atomic_open_group([tmp_path / "x.asf", tmp_path / "x.amc"]) as handles:
        for h in handles:
            h.write("x")
    assert [Path(dst).name for _, dst in calls] == ["x.asf", "x.amc"]


def test_an_error_while_writing_a_group_leaves_no_file(tmp_path):
    (tmp_path / "x.asf").write_text("old skeleton")
    with pytest.raises(RuntimeError, match="writer failed"):
        with atomic_open_group([tmp_path / "x.asf", tmp_path / "x.amc"]) as (ha, _):
            ha.write("new skeleton")
            raise RuntimeError("writer failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.asf"]
    assert (tmp_path / "x.asf").read_text() == "old skeleton"


def test_a_failed_second_rename_removes_the_first_new_file(tmp_path, monkeypatch):
    a, b = tmp_path / "x.asf", tmp_path / "x.amc"
    _failing_nth_replace(monkeypatch, 2)
    with pytest.raises(OSError, match="No space left") as info:
        with atomic_open_group([a, b]) as (ha, hb):
            ha.write("new skeleton")
            hb.write("new motion")
    assert info.value.filename == str(b)
    assert failed_write(info.value)
    assert list(tmp_path.iterdir()) == []


def test_a_failed_second_rename_restores_the_old_first_file(tmp_path, monkeypatch):
    a, b = tmp_path / "x.asf", tmp_path / "x.amc"
    a.write_text("old skeleton")
    b.write_text("old motion")
    _failing_nth_replace(monkeypatch, 2)
    with pytest.raises(OSError, match="No space left"):
        with atomic_open_group([a, b]) as (ha, hb):
            ha.write("new skeleton")
            hb.write("new motion")
    assert (a.read_text(), b.read_text()) == ("old skeleton", "old motion")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.amc", "x.asf"]


def test_a_full_disk_while_writing_a_group_names_its_last_target(tmp_path):
    with pytest.raises(OSError) as info:
        with atomic_open_group([tmp_path / "x.asf", tmp_path / "x.amc"]):
            raise OSError(28, "No space left on device")
    assert info.value.filename == str(tmp_path / "x.amc")
    assert list(tmp_path.iterdir()) == []


def test_a_group_refuses_the_same_target_twice(tmp_path):
    with pytest.raises(ValueError, match="same target twice"):
        with atomic_open_group([tmp_path / "x.amc", tmp_path / "." / "x.amc"]):
            pass
    assert list(tmp_path.iterdir()) == []


def test_a_group_files_get_the_umask_mode(tmp_path, umask_022):
    with atomic_open_group([tmp_path / "a", tmp_path / "b"], "wb") as handles:
        for h in handles:
            h.write(b"x")
    assert {stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()} == {0o644}


def test_a_group_that_cannot_create_one_file_names_it_and_leaves_no_file(tmp_path):
    with pytest.raises(FileNotFoundError) as info:
        with atomic_open_group([tmp_path / "missing" / "x.asf", tmp_path / "x.amc"]):
            pass
    assert info.value.filename == str(tmp_path / "missing" / "x.asf")
    assert list(tmp_path.iterdir()) == []
