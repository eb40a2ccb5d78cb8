"""The distance scan as tile tasks: the same minima from any tile shape, executor and finish
order, memory-mapped features, part files reused by a resumed scan, and a build that is
interrupted and resumed writing the same bytes as one that was not."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from collections.abc import Iterator, Sequence

import numpy as np
import pytest

from motiongraph.build import minima
from motiongraph.build.clipset import load_clipset
from motiongraph.build.executor import SerialExecutor
from motiongraph.build.pipeline import RunOptions, build, specs_from_paths, work_key_of
from motiongraph.build.tiles import ScanContext, Tile, TileMinima, TileParts, scan_tile
from motiongraph.build.transitions import TransitionParams, joint_weights
from motiongraph.build.windows import WindowFeatures, open_features, window_features
from motiongraph.cli import build as cli_build
from motiongraph.core.errors import BuildError
from tests.build.windowdata import naive_minima, pair_set
from tests.paths import MOCAP

#: Three walks of subject 16 (376 frames at 30 Hz, 349 windows of 10 frames).
CLIPS = [MOCAP / "cmu16" / f"16_{n}.amc" for n in (15, 16, 17)]
SMALL_TILE = (32, 64)
BAND = 15  # 0.5 s at 30 Hz, as a build has it


@pytest.fixture(scope="module")
def real_clips():
    return load_clipset(specs_from_paths(CLIPS, None, None), 30.0)


def _features(clips, dtype=np.float32, folder=None) -> WindowFeatures:
    tp = TransitionParams()
    return window_features(clips.positions, clips.starts, clips.stops,
                           tp.window_frames(30.0), joint_weights(clips, tp), dtype=dtype,
                           folder=folder)


class ReversedExecutor(SerialExecutor):
    """Computes the tiles last first: results reach the scan in the opposite order."""

    def run(self, features, context, tiles: Sequence[Tile]) -> Iterator[tuple[int, TileMinima]]:
        for k in reversed(range(len(tiles))):
            yield k, scan_tile(tiles[k], features, context)


class CountingExecutor(SerialExecutor):
    """A serial executor that remembers which tiles it was given."""

    def __init__(self) -> None:
        super().__init__()
        self.asked: list[Tile] = []

    def run(self, features, context, tiles):
        self.asked.extend(tiles)
        yield from super().run(features, context, tiles)


def test_tile_tasks_on_real_clips_find_the_naive_full_matrix_minima(real_clips):
    f = _features(real_clips, np.float64)
    # halfway between two minima's values, so that no pair ties with the threshold
    d = np.unique(minima.find_local_minima(f, np.inf, BAND)["d"])
    threshold = float(d[len(d) * 2 // 5] + d[len(d) * 2 // 5 + 1]) / 2
    expected = naive_minima(f, threshold, BAND)
    assert len(expected) > 50
    with SerialExecutor() as ex:
        rec = minima.find_local_minima(f, threshold, BAND, tile=SMALL_TILE, executor=ex)
    assert pair_set(rec) == expected
    assert len(rec) == len(expected)


def test_tile_shape_memory_map_and_finish_order_leave_every_record_bit_identical(
    real_clips, tmp_path
):
    in_memory = _features(real_clips)
    mapped = _features(real_clips, folder=tmp_path / "features")
    assert isinstance(mapped.xz, np.memmap) and mapped.folder is not None
    thr = 0.16**2 * in_memory.total_weight
    reference = minima.find_local_minima(in_memory, thr, BAND)  # one default tile
    assert reference.size > 100
    for features, tile, executor in [
        (mapped, minima.DEFAULT_TILE, None),
        (in_memory, SMALL_TILE, SerialExecutor(threads=1)),
        (mapped, (7, 300), ReversedExecutor()),
        (mapped, (64, 32), SerialExecutor(threads=2)),
    ]:
        rec = minima.find_local_minima(features, thr, BAND, tile=tile, executor=executor)
        assert rec.tobytes() == reference.tobytes()


def test_memory_mapped_features_hold_the_same_bits_and_pickle_as_their_folder(
    real_clips, tmp_path
):
    in_memory = _features(real_clips)
    mapped = _features(real_clips, folder=tmp_path / "f")
    for name in ("xz", "y", "xz_sq", "y_sq", "centroid", "y_offset", "window_clip"):
        assert np.asarray(getattr(mapped, name)).tobytes() == getattr(in_memory, name).tobytes()
    data = pickle.dumps(mapped)
    assert len(data) < 1000  # the path, not 349 × 3·310 floats
    again = pickle.loads(data)
    assert isinstance(again.xz, np.memmap) and np.array_equal(again.xz, in_memory.xz)
    copy = mapped.in_memory()
    assert copy.folder is None and not isinstance(copy.xz, np.memmap)
    assert len(pickle.dumps(copy)) > in_memory.xz.nbytes
    assert open_features(tmp_path / "f").total_weight == in_memory.total_weight


def test_a_scan_reuses_saved_parts_and_computes_only_missing_or_damaged_tiles(
    real_clips, tmp_path
):
    f = _features(real_clips)
    thr = 0.16**2 * f.total_weight
    first = CountingExecutor()
    told: list[tuple[int, int]] = []
    rec = minima.find_local_minima(f, thr, BAND, tile=SMALL_TILE, executor=first,
                                   parts=tmp_path, resumed=lambda r, t: told.append((r, t)))
    total = len(first.asked)
    assert told == [(0, total)] and total > 20
    [folder] = [p for p in tmp_path.iterdir() if p.is_dir()]
    store = TileParts(folder)
    assert store.count() == total
    # damage one part (a torn write) and delete another
    store.path(first.asked[3]).write_bytes(b"\x93NUMPY trunc")
    store.path(first.asked[7]).unlink()
    second = CountingExecutor()
    calls: list[tuple[int, int]] = []
    again = minima.find_local_minima(f, thr, BAND, tile=SMALL_TILE, executor=second,
                                     parts=tmp_path, progress=lambda d, t: calls.append((d, t)),
                                     resumed=lambda r, t: told.append((r, t)))
    assert second.asked == [first.asked[3], first.asked[7]]
    assert told[-1] == (total - 2, total)
    assert calls == [(total - 2, total), (total - 1, total), (total, total)]
    assert again.tobytes() == rec.tobytes()
    # another threshold is another scan: its parts are its own
    third = CountingExecutor()
    minima.find_local_minima(f, thr / 2, BAND, tile=SMALL_TILE, executor=third, parts=tmp_path)
    assert len(third.asked) == total


def test_a_tile_task_and_its_context_are_small_to_send(real_clips, tmp_path):
    f = _features(real_clips, folder=tmp_path / "f")
    ctx = ScanContext.build(f, None, 1.0, BAND, None)
    tile = Tile(0, 32, 0, 64)
    task = pickle.dumps((scan_tile, tile, f, ctx))
    assert len(task) < 2000
    a, b = pickle.loads(task)[0](*pickle.loads(task)[1:])
    assert a.dtype == b.dtype == np.int64 and np.all(a < b)


class Interrupt(Exception):
    """Stands for a kill: raised by a progress callback after some tiles."""


def _interrupting_progress(after: int):
    def factory(stage: str, total: int):
        if stage != "distance":
            return None

        def step(done: int, total_now: int) -> None:
            if done >= after:
                raise Interrupt

        return step

    return factory


def test_an_interrupted_build_resumes_from_its_tiles_to_the_same_bytes(tmp_path):
    specs = specs_from_paths(CLIPS, None, None)
    params = cli_build._params(cli_build.build_parser().parse_args([]))
    root = tmp_path / "builds"
    whole = tmp_path / "whole.bin"
    build(specs, params, whole, run=RunOptions(work_root=root, tile=SMALL_TILE))
    assert not any(root.glob("*/*"))  # a successful build removes its work folder

    out = tmp_path / "resumed.bin"
    with pytest.raises(Interrupt):
        build(specs, params, out, progress=_interrupting_progress(9),
              run=RunOptions(work_root=root, tile=SMALL_TILE))
    assert not out.exists()
    [work] = list(root.iterdir())
    assert len(list(work.glob("parts/*/*.npy"))) == 9
    messages: list[str] = []
    result = build(specs, params, out, run=RunOptions(
        work_root=root, tile=SMALL_TILE, resume=True, notify=messages.append))
    assert result.search.tiles_reused == 9 and result.search.tiles > 9
    assert messages == [f"resuming: 9 of {result.search.tiles} distance tiles reused from {work}"]
    assert out.read_bytes() == whole.read_bytes()
    assert not work.exists()


def test_without_resume_a_build_discards_the_old_parts_and_other_builds_never_see_them(
    tmp_path
):
    specs = specs_from_paths(CLIPS, None, None)
    params = cli_build._params(cli_build.build_parser().parse_args([]))
    other = cli_build._params(cli_build.build_parser().parse_args(["--threshold", "0.05"]))
    root = tmp_path / "builds"
    with pytest.raises(Interrupt):
        build(specs, params, tmp_path / "a.bin", progress=_interrupting_progress(5),
              run=RunOptions(work_root=root, tile=SMALL_TILE))
    clips = load_clipset(specs, 30.0)
    assert work_key_of(clips, params) != work_key_of(clips, other)
    messages: list[str] = []
    result = build(specs, other, tmp_path / "b.bin", run=RunOptions(
        work_root=root, tile=SMALL_TILE, resume=True, notify=messages.append))
    assert result.search.tiles_reused == 0
    assert messages and messages[0].startswith("nothing to resume for this build")
    assert (root / work_key_of(clips, params)).is_dir()  # the interrupted one is kept
    result = build(specs, params, tmp_path / "a.bin",
                   run=RunOptions(work_root=root, tile=SMALL_TILE))
    assert result.search.tiles_reused == 0
    assert not (root / work_key_of(clips, params)).exists()


def test_mgbuild_resume_says_what_it_reused_and_writes_the_same_graph(tmp_path):
    env = {**os.environ, "MOTIONGRAPH_CACHE": str(tmp_path / "cache")}
    args = ["-q", "--tile", *map(str, SMALL_TILE), *map(str, CLIPS)]
    whole = tmp_path / "whole.bin"
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-o", str(whole),
                        "--resume", *args], capture_output=True, text=True, env=env,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "nothing to resume for this build" in r.stderr
    # the same build, interrupted through the library with the CLI's own parameters
    specs = specs_from_paths(CLIPS, None, None)
    params = cli_build._params(cli_build.build_parser().parse_args(args))
    out = tmp_path / "g.bin"
    with pytest.raises(Interrupt):
        build(specs, params, out, progress=_interrupting_progress(4), run=RunOptions(
            work_root=tmp_path / "cache" / "builds", tile=SMALL_TILE))
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-o", str(out),
                        "--resume", *args], capture_output=True, text=True, env=env,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "resuming: 4 of " in r.stderr and "distance tiles reused" in r.stderr
    assert ", 4 reused" in r.stdout
    assert out.read_bytes() == whole.read_bytes()


@pytest.mark.parametrize(("option", "value"), [
    ("--workers", "0"), ("--workers", "nan"), ("--workers", "-2"), ("--workers", "1.5"),
    ("--tile", "0"),
])
def test_mgbuild_refuses_a_bad_worker_count_or_tile_in_one_line(capsys, tmp_path, option,
                                                                 value):
    argv = ["-q", "-o", str(tmp_path / "g.bin"), option, value]
    if option == "--tile":
        argv.append("64")
    with pytest.raises(SystemExit) as exc:
        cli_build.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0]
    assert not (tmp_path / "g.bin").exists()


def test_two_builds_of_the_same_clips_at_once_work_in_folders_of_their_own(tmp_path):
    from motiongraph.build.cache import BuildWork

    first = BuildWork.open("k" * 24, False, tmp_path)
    second = BuildWork.open("k" * 24, False, tmp_path)
    try:
        assert first.folder == tmp_path / ("k" * 24)
        assert second.folder == tmp_path / f"{'k' * 24}.{os.getpid()}"
    finally:
        second.remove()
        first.release()
    again = BuildWork.open("k" * 24, True, tmp_path)  # the lock went with the release
    assert again.folder == first.folder and not again.found
    again.remove()
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


def test_mgbuild_refuses_workers_and_dask_together(capsys, tmp_path):
    code = cli_build.main(["-q", "-o", str(tmp_path / "g.bin"), "--workers", "2", "--dask",
                           "tcp://127.0.0.1:1", str(CLIPS[0])])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not both" in err[0]


def test_a_cache_folder_that_cannot_be_written_costs_only_resuming(tmp_path, caplog):
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    specs = specs_from_paths(CLIPS[:2], None, None)
    params = cli_build._params(cli_build.build_parser().parse_args([]))
    out = tmp_path / "g.bin"
    build(specs, params, out, run=RunOptions(work_root=not_a_folder / "builds"))
    assert "building in memory (not resumable)" in caplog.text
    assert out.is_file()
    with pytest.raises(BuildError, match="cannot make the build's work folder"):
        build(specs, params, out, run=RunOptions(work_root=not_a_folder / "builds",
                                                 resume=True))
