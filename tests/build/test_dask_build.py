"""Distance tiles on Dask: a local cluster and a real ``dask scheduler`` / ``dask worker``
write the single-process graph file byte for byte, whether the features reach the workers
as a path or scattered; a worker killed mid-build is replaced, the last one dying fails in
one line and leaves the tiles for ``--resume``; an unreachable scheduler and a missing dask
are one line and exit status 2."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from motiongraph.build import executor as executor_mod
from motiongraph.build.executor import DaskExecutor
from motiongraph.build.pipeline import RunOptions, build, specs_from_paths
from motiongraph.cli import build as cli_build
from motiongraph.cli.policies import policy_request
from motiongraph.core.errors import BuildError
from tests.paths import MOCAP

CLIPS = [MOCAP / "cmu16" / f"16_{n}.amc" for n in (15, 16, 17)]
TILE = ("32", "64")
ARGS = ["-q", "--tile", *TILE, *map(str, CLIPS)]


def _mgbuild(out: Path, *extra: str, cache: Path, timeout: float = 180):
    env = {**os.environ, "MOTIONGRAPH_CACHE": str(cache)}
    return subprocess.run(
        [sys.executable, "-m", "motiongraph.cli.build", "-o", str(out), *extra, *ARGS],
        capture_output=True, text=True, env=env, timeout=timeout,
    )


@pytest.fixture(scope="module")
def single_process_graph(tmp_path_factory) -> bytes:
    """The three walks built in this process, one tile after another."""
    folder = tmp_path_factory.mktemp("serial")
    out = folder / "g.bin"
    params = cli_build._params(cli_build.build_parser().parse_args(ARGS))
    build(specs_from_paths(CLIPS, None, None), params, out,
          run=RunOptions(work_root=folder / "builds", tile=(32, 64)),
          policies=policy_request())  # as mgbuild bakes them by default
    return out.read_bytes()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)


@contextlib.contextmanager
def _worker(address: str, folder: Path, nanny: bool = True, blas_threads: int = 1):
    """A real ``dask worker`` of one single-threaded process, stopped on exit. Without a
    nanny (which sets one BLAS thread) the worker keeps ``blas_threads``."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": str(blas_threads)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "dask", "worker", address, "--nworkers", "1", "--nthreads",
         "1", "--no-dashboard", "--local-directory", str(folder),
         "--nanny" if nanny else "--no-nanny"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=folder, env=env,
    )
    try:
        _wait_for_workers(address, 1)
        yield proc
    finally:
        _stop(proc)


def _wait_for_workers(address: str, n: int, timeout: float = 90.0) -> None:
    from distributed import Client

    with Client(address, timeout="30s") as client:
        client.wait_for_workers(n, timeout=timeout)


@pytest.fixture
def scheduler(tmp_path):
    """A real ``dask scheduler`` on a free port of 127.0.0.1; its address."""
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port",
         str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path,
    )
    try:
        yield f"tcp://127.0.0.1:{port}"
    finally:
        _stop(proc)


def test_mgbuild_workers_says_nothing_of_dask_when_its_default_port_is_taken(tmp_path):
    with socket.socket() as held:
        held.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            held.bind(("0.0.0.0", 8787))  # dask's default HTTP port, as a running cluster
        except OSError:
            pass  # taken already: the condition under test holds anyway
        else:
            held.listen()
        r = _mgbuild(tmp_path / "g.bin", "--workers", "1", cache=tmp_path / "cache")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""


def test_mgbuild_workers_2_writes_the_single_process_bytes(tmp_path, single_process_graph):
    out = tmp_path / "g.bin"
    r = _mgbuild(out, "--workers", "2", cache=tmp_path / "cache")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # no log line of dask's own
    assert out.read_bytes() == single_process_graph
    assert not any((tmp_path / "cache").glob("builds/*"))


def test_mgbuild_dask_on_a_real_scheduler_and_worker_writes_the_same_bytes(
    tmp_path, scheduler, single_process_graph
):
    # Two BLAS threads on the worker, one on the local cluster's, this process's own in the
    # single-process build: the certified decisions make the bytes the same.
    with _worker(scheduler, tmp_path, nanny=False, blas_threads=2):
        out = tmp_path / "g.bin"
        r = _mgbuild(out, "--dask", scheduler, cache=tmp_path / "cache")
        assert r.returncode == 0, r.stderr
        assert out.read_bytes() == single_process_graph
        # the same cluster, the features scattered by value instead of read from the path
        with DaskExecutor.connect(scheduler, share="scatter") as ex:
            params = cli_build._params(cli_build.build_parser().parse_args(ARGS))
            other = tmp_path / "scattered.bin"
            build(specs_from_paths(CLIPS, None, None), params, other,
                  run=RunOptions(executor=ex, work_root=tmp_path / "b", tile=(32, 64)),
                  policies=policy_request())
            assert ex.shared_by == "scatter"
        assert other.read_bytes() == single_process_graph


def test_a_worker_killed_mid_build_is_replaced_and_the_bytes_are_the_same(
    tmp_path, single_process_graph
):
    params = cli_build._params(cli_build.build_parser().parse_args(ARGS))
    with DaskExecutor.local(2) as ex:
        pids = list(ex.client.run(os.getpid).values())
        killed: list[int] = []

        def progress(stage, total):
            def step(done, total_now):
                if done >= 3 and not killed:
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append(pids[0])

            return step if stage == "distance" else None

        out = tmp_path / "g.bin"
        result = build(specs_from_paths(CLIPS, None, None), params, out, progress=progress,
                       run=RunOptions(executor=ex, work_root=tmp_path / "b", tile=(32, 64)),
                  policies=policy_request())
        assert killed and ex.shared_by == "path"
        assert result.search.tiles > 3
    assert out.read_bytes() == single_process_graph


def test_the_last_worker_dying_fails_in_one_line_then_resume_finishes_the_same_bytes(
    tmp_path, scheduler, single_process_graph, monkeypatch, capsys
):
    monkeypatch.setattr(executor_mod, "NO_WORKER_GRACE_S", 1.0)
    cache = tmp_path / "cache"
    monkeypatch.setenv("MOTIONGRAPH_CACHE", str(cache))
    out = tmp_path / "g.bin"
    # small tiles: over a hundred tasks, so the worker dies with most of them to do
    argv = ["-o", str(out), "--dask", scheduler, *ARGS[:1], "--tile", "16", "32",
            *map(str, CLIPS)]
    with _worker(scheduler, tmp_path, nanny=False) as worker:
        def kill_after_two_parts() -> None:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                if len(list(cache.glob("builds/*/parts/*/*.npy"))) >= 2:
                    worker.kill()
                    return
                time.sleep(0.005)

        killer = threading.Thread(target=kill_after_two_parts)
        killer.start()
        code = cli_build.main(argv)
        killer.join()
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert "no Dask worker left" in err[0] and "--resume" in err[0]
    assert not out.exists()
    kept = list(cache.glob("builds/*/parts/*/*.npy"))
    assert len(kept) >= 2
    with _worker(scheduler, tmp_path):
        assert cli_build.main([*argv, "--resume"]) == 0
    err = capsys.readouterr().err
    assert "resuming:" in err
    # another tile shape, never another graph: the bytes are the single-process ones
    assert out.read_bytes() == single_process_graph


def test_an_unreachable_scheduler_is_one_line_and_exit_2_within_seconds(tmp_path):
    out = tmp_path / "g.bin"
    t0 = time.monotonic()
    r = _mgbuild(out, "--dask", f"tcp://127.0.0.1:{_free_port()}", cache=tmp_path / "c",
                 timeout=60)
    assert time.monotonic() - t0 < 30
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "no Dask scheduler answered" in lines[0], r.stderr
    assert not out.exists()


def test_a_bad_scheduler_address_is_one_line():
    with pytest.raises(BuildError, match="scheduler address"):
        DaskExecutor.connect("127.0.0.1")


def test_without_dask_workers_says_what_to_install(tmp_path):
    code = (
        "import sys; sys.modules['dask'] = None; sys.modules['distributed'] = None\n"
        "from motiongraph.cli.build import main\n"
        f"sys.exit(main(['-q', '-o', {str(tmp_path / 'g.bin')!r}, '--workers', '2', "
        f"{str(CLIPS[0])!r}]))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'pip install -e ".[dask]"' in lines[0], r.stderr
    assert not (tmp_path / "g.bin").exists()
