"""The default-graph cache key follows the code and inputs that make the graph's bytes."""

from __future__ import annotations

import shutil
from pathlib import Path

import motiongraph
from motiongraph.build.cache import BUILD_PACKAGES, default_graph_key, source_digest
from motiongraph.build.pipeline import BuildParams

PACKAGE = Path(motiongraph.__file__).parent


def copy_build_sources(dest: Path) -> Path:
    root = dest / "motiongraph"
    for package in BUILD_PACKAGES:
        shutil.copytree(PACKAGE / package, root / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return root


def test_one_changed_byte_of_a_builder_source_changes_the_key(tmp_path):
    root = copy_build_sources(tmp_path)
    params = BuildParams().as_dict()
    assert source_digest(root) == source_digest()
    assert default_graph_key(params, root) == default_graph_key(params)
    bake = root / "build" / "bake.py"
    data = bytearray(bake.read_bytes())
    data[-1] ^= 0x01
    bake.write_bytes(bytes(data))
    assert source_digest(root) != source_digest()
    assert default_graph_key(params, root) != default_graph_key(params)


def test_a_new_module_and_the_parameters_change_the_key(tmp_path):
    root = copy_build_sources(tmp_path)
    params = BuildParams().as_dict()
    key = default_graph_key(params, root)
    (root / "core" / "extra.py").write_text("X = 1\n")
    assert default_graph_key(params, root) != key
    assert default_graph_key({**params, "fps": 60.0}) != default_graph_key(params)


def test_the_key_is_sixteen_hex_digits_and_stable():
    params = BuildParams().as_dict()
    key = default_graph_key(params)
    assert len(key) == 16 and int(key, 16) >= 0
    assert default_graph_key(params) == key


def test_opening_a_build_prunes_old_free_work_folders_but_not_held_or_recent_ones(tmp_path):
    import os
    import time

    from motiongraph.build.cache import STALE_WORK_DAYS, BuildWork

    old = time.time() - (STALE_WORK_DAYS + 1) * 86400.0

    def left_behind(name: str, age: float) -> Path:
        folder = tmp_path / name
        (folder / "parts").mkdir(parents=True)
        (folder / "parts" / "0_0.npy").write_bytes(b"x")
        for p in (folder / "parts" / "0_0.npy", folder / "parts", folder):
            os.utime(p, (age, age))
        return folder

    stale = left_behind("a" * 24, old)
    recent = left_behind("b" * 24, time.time())
    twin = left_behind(f"{'c' * 24}.12345", time.time())  # a same-key build's: never resumed
    held = BuildWork.open("d" * 24, True, tmp_path)
    for p in (held.folder, *held.folder.iterdir()):
        os.utime(p, (old, old))
    work = BuildWork.open("e" * 24, False, tmp_path)
    try:
        assert not stale.exists() and not twin.exists()
        assert recent.is_dir() and held.folder.is_dir() and work.folder.is_dir()
    finally:
        work.remove()
        held.remove()
