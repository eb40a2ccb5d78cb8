"""Who runs the tiles of a distance scan: this process, or the workers of a Dask cluster.

An executor takes the features, the scan's :class:`~motiongraph.build.tiles.ScanContext`
and the tiles still to compute, and yields ``(position, minima)`` pairs as tiles finish, in
whatever order they finish; the scan (:func:`motiongraph.build.minima.find_local_minima`)
saves each and merges them in plan order. Every executor runs the same pure task
(:func:`motiongraph.build.tiles.scan_tile`), and the task's decisions do not depend on the
BLAS thread count (:mod:`motiongraph.build.decisions`), so every executor gives the same
bytes.

- :class:`SerialExecutor`: one tile after another here, BLAS and the element-wise passes
  threaded over this machine's cores.
- :class:`DaskExecutor`: one task per tile on a ``dask.distributed`` cluster, a local one
  of N worker processes (:meth:`DaskExecutor.local`, ``mgbuild --workers N``) or an
  existing one (:meth:`DaskExecutor.connect`, ``mgbuild --dask tcp://HOST:PORT``). The
  features reach each worker once: memory-mapped features are sent as their folder's path
  when every worker can read that folder (always on a local cluster; on a remote one when
  the folder is on a file system they share), else as a copy of the arrays scattered to
  every worker. dask is imported only here and only when such an executor is made: a
  build without it needs no dask.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Protocol

from motiongraph.build import minima as kernel
from motiongraph.build.tiles import ScanContext, Tile, TileMinima, TileWorkspace, scan_tile
from motiongraph.build.windows import FEATURES_META, WindowFeatures
from motiongraph.core.errors import BuildError

log = logging.getLogger(__name__)

#: What to install for ``--workers`` and ``--dask``.
DASK_INSTALL = 'pip install -e ".[dask]"'
#: Seconds to wait for a scheduler to answer before giving up.
CONNECT_TIMEOUT_S = 5.0
#: Seconds a cluster may have no worker at all before the scan gives up (a local
#: cluster's nanny restarts a killed worker in a few seconds).
NO_WORKER_GRACE_S = 20.0
#: Times a tile whose task raised is tried again (a worker that dies is not counted: its
#: tiles are always moved to the others, up to Dask's ``allowed-failures``).
TASK_RETRIES = 2


class ClusterError(BuildError):
    """The cluster could not finish the scan (workers gone, a tile failing on every try).

    The tiles finished so far are kept: ``mgbuild --resume`` starts from them.
    """


class TileExecutor(Protocol):
    """Runs tile tasks; see the module docstring."""

    #: Short description for messages and benchmarks (``"serial"``, ``"dask: 2 workers"``).
    description: str

    def run(
        self, features: WindowFeatures, context: ScanContext, tiles: Sequence[Tile]
    ) -> Iterator[tuple[int, TileMinima]]:
        """``(position in tiles, minima)`` of every tile, in the order they finish."""
        ...

    def close(self) -> None:
        """Release the executor's processes or threads."""
        ...


class SerialExecutor:
    """Every tile in this process, in plan order.

    Parameters
    ----------
    threads : int, optional
        Threads for a tile's element-wise passes (default: the cores this process may use,
        at most 8).
    """

    description = "serial"

    def __init__(self, threads: int | None = None) -> None:
        self.threads = kernel._elementwise_threads() if threads is None else int(threads)

    def run(
        self, features: WindowFeatures, context: ScanContext, tiles: Sequence[Tile]
    ) -> Iterator[tuple[int, TileMinima]]:
        """Yield each tile's minima as it is computed (see :class:`TileExecutor`)."""
        ws = TileWorkspace(self.threads)
        try:
            for k, tile in enumerate(tiles):
                yield k, scan_tile(tile, features, context, ws)
        finally:
            ws.close()

    def close(self) -> None:
        """Nothing to release."""

    def __enter__(self) -> SerialExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise BuildError(
            f"--workers and --dask need dask and distributed: {DASK_INSTALL}"
        ) from None
    return distributed


def quiet_dask_logs() -> None:
    """Keep dask's own log lines (cluster start, workers joining or dying) off stderr, for a
    tool that reports a cluster's failure in one line of its own.

    dask's configuration gives some of its loggers their own levels and handlers when
    ``distributed`` is imported, so this imports it first.

    Raises
    ------
    BuildError
        dask is not installed (the message says what to install).
    """
    _import_distributed()
    base = logging.getLogger("distributed")
    base.propagate = False
    base.setLevel(logging.CRITICAL)
    for handler in base.handlers:
        handler.setLevel(logging.CRITICAL)
    for name in list(logging.root.manager.loggerDict):
        if name.startswith("distributed."):
            logging.getLogger(name).setLevel(logging.CRITICAL)


class DaskExecutor:
    """Tiles as tasks on a ``dask.distributed`` cluster. Make one with :meth:`local` or
    :meth:`connect`; close it (or use it as a context manager) to stop what it started.

    Parameters
    ----------
    client : distributed.Client
    cluster : distributed.LocalCluster or None
        A cluster this executor started and stops on :meth:`close`.
    share : {"auto", "path", "scatter"}
        How the features reach the workers: ``"path"`` sends memory-mapped features as
        their folder, ``"scatter"`` sends a copy of the arrays to every worker, ``"auto"``
        takes the path when every worker can read the folder.
    description : str
    """

    def __init__(
        self, client: Any, cluster: Any = None, share: str = "auto", description: str = "dask"
    ) -> None:
        if share not in ("auto", "path", "scatter"):
            raise ValueError(f"share must be 'auto', 'path' or 'scatter', got {share!r}")
        self.client = client
        self.cluster = cluster
        self.share = share
        self.description = description
        #: How the last run sent the features: "path" or "scatter".
        self.shared_by: str | None = None

    @classmethod
    def local(cls, n_workers: int, share: str = "auto") -> DaskExecutor:
        """A new local cluster of ``n_workers`` worker processes, one thread and one BLAS
        thread each.

        Raises
        ------
        BuildError
            dask is not installed, or ``n_workers`` is not a whole number ≥ 1.
        """
        if isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1:
            raise BuildError(f"--workers expects a whole number of at least 1, found {n_workers!r}")
        distributed = _import_distributed()
        # The nanny also sets these by default (distributed.nanny.pre-spawn-environ); said
        # here because one BLAS thread per single-threaded worker is what the cores fit.
        env = {name: "1" for name in (
            "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
        cluster = distributed.LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True,
            # a port of its own for the scheduler's HTTP server: with None it still takes
            # 8787, and warns on stderr when another cluster or program holds that port
            dashboard_address=":0", silence_logs=logging.CRITICAL, env=env,
        )
        try:
            client = distributed.Client(cluster, timeout=f"{CONNECT_TIMEOUT_S}s")
        except BaseException:
            cluster.close()
            raise
        return cls(client, cluster, share, f"dask: {n_workers} local workers")

    @classmethod
    def connect(
        cls, address: str, share: str = "auto", timeout_s: float = CONNECT_TIMEOUT_S
    ) -> DaskExecutor:
        """The cluster whose scheduler listens at ``address`` (``tcp://HOST:PORT``).

        Raises
        ------
        BuildError
            dask is not installed, or no scheduler answers at ``address`` within
            ``timeout_s`` seconds.
        """
        distributed = _import_distributed()
        if "://" not in address:
            raise BuildError(f"--dask expects a scheduler address such as "
                             f"tcp://127.0.0.1:8786, found '{address[:60]}'")
        try:
            client = distributed.Client(address, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError, ValueError) as exc:
            reason = " ".join(str(exc).split())[:120]
            raise BuildError(f"--dask {address}: no Dask scheduler answered within "
                             f"{timeout_s:g} s ({reason})") from None
        return cls(client, None, share, f"dask: {address}")

    def workers(self) -> int:
        """Workers connected now."""
        return len(self.client.nthreads())

    def run(
        self, features: WindowFeatures, context: ScanContext, tiles: Sequence[Tile]
    ) -> Iterator[tuple[int, TileMinima]]:
        """Submit every tile, then yield each tile's minima as it finishes.

        Raises
        ------
        ClusterError
            No worker for :data:`NO_WORKER_GRACE_S` seconds, a tile that failed on every
            try, or the scheduler lost.
        """
        if not tiles:
            return
        distributed = _import_distributed()
        client = self.client
        try:
            shared = self._shared(features)
            f_future = client.scatter(shared, broadcast=True, hash=False)
            del shared  # a scattered copy lives on the workers, not here
            c_future = client.scatter(context, broadcast=True, hash=False)
            futures = client.map(
                _dask_scan_tile, tiles, features=f_future, context=c_future,
                retries=TASK_RETRIES, pure=False,
            )
        except OSError as exc:
            raise ClusterError(f"the Dask scheduler went away: {exc}") from None
        waiting = {f.key: (k, f) for k, f in enumerate(futures)}
        pending = distributed.as_completed(futures)
        del futures
        alone_since: float | None = None
        last_check = 0.0
        try:
            while not pending.is_empty():
                if pending.has_ready():
                    for fut in pending.next_batch(block=False):
                        k, _ = waiting.pop(fut.key)
                        yield k, self._result(fut, tiles[k], len(waiting), len(tiles))
                        fut.release()
                    continue
                now = time.monotonic()
                if now - last_check >= 1.0:
                    last_check = now
                    try:
                        n_workers = self.workers()
                    except OSError as exc:
                        raise ClusterError(self._stopped(
                            f"lost the Dask scheduler ({exc})", len(waiting), len(tiles)
                        )) from None
                    if n_workers:
                        alone_since = None
                    elif alone_since is None:
                        alone_since = now
                    elif now - alone_since > NO_WORKER_GRACE_S:
                        raise ClusterError(self._stopped(
                            f"no Dask worker left for {NO_WORKER_GRACE_S:g} s",
                            len(waiting), len(tiles)))
                time.sleep(0.02)
        finally:
            # However the scan ends, leave nothing of it running or held on the cluster.
            pending.clear()
            left = [f for _, f in waiting.values()]
            waiting.clear()
            try:
                client.cancel([*left, f_future, c_future])
            except Exception:  # the scheduler may be gone already; nothing to cancel then
                log.debug("could not cancel the scan's tasks", exc_info=True)

    def _shared(self, features: WindowFeatures) -> WindowFeatures:
        """What is sent to the workers for ``features`` (see ``share``)."""
        use_path = features.folder is not None and self.share != "scatter"
        if use_path and self.share == "auto":
            meta = (features.folder / FEATURES_META).read_text(encoding="utf-8")
            seen = self.client.run(_sees_features, str(features.folder), meta)
            use_path = bool(seen) and all(seen.values())
        if self.share == "path" and features.folder is None:
            raise BuildError("the features are in memory: there is no path to share")
        self.shared_by = "path" if use_path else "scatter"
        log.debug("features reach the workers by %s", self.shared_by)
        return features if use_path else features.in_memory()

    def _result(self, fut: Any, tile: Tile, left: int, total: int) -> TileMinima:
        from concurrent.futures import CancelledError

        try:
            return fut.result()
        except OSError as exc:
            raise ClusterError(self._stopped(
                f"lost the Dask scheduler ({exc})", left + 1, total)) from None
        except CancelledError:
            # The scheduler drops the tasks whose scattered inputs died with the last
            # worker that held them.
            try:
                alive = self.workers()
            except OSError:
                alive = 0
            what = ("no Dask worker left" if not alive else
                    f"the Dask cluster dropped tile {tile.name} (its inputs were lost "
                    "with a worker)")
            raise ClusterError(self._stopped(what, left + 1, total)) from None
        except Exception as exc:
            reason = " ".join(f"{type(exc).__name__}: {exc}".split())[:160]
            raise ClusterError(self._stopped(
                f"tile {tile.name} failed on every try ({reason})", left + 1, total
            )) from None

    @staticmethod
    def _stopped(what: str, left: int, total: int) -> str:
        return (f"{what}; {total - left} of {total} distance tiles finished and kept: "
                "run the same mgbuild again with --resume")

    def close(self) -> None:
        """Close the client, and stop the cluster if this executor started it."""
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# One workspace per worker thread, reused by the tiles it runs: fresh tile buffers would
# be page-faulted in for every tile (a nanny's MALLOC_TRIM_THRESHOLD_ makes glibc return
# large blocks to the system at once). About 25 MB a thread at the default tile.
_WORKER_SPACE = threading.local()


def _dask_scan_tile(tile: Tile, features: WindowFeatures, context: ScanContext) -> TileMinima:
    """The task of one tile on a worker (one thread per task: no element-wise threads)."""
    ws = getattr(_WORKER_SPACE, "workspace", None)
    if ws is None:
        ws = _WORKER_SPACE.workspace = TileWorkspace(threads=1)
    return scan_tile(tile, features, context, ws)


def _sees_features(folder: str, meta: str) -> bool:
    """On a worker: whether ``folder`` holds the very features the client wrote."""
    try:
        return (Path(folder) / FEATURES_META).read_text(encoding="utf-8") == meta
    except OSError:
        return False


def make_executor(workers: int | None = None, dask: str | None = None) -> TileExecutor:
    """The executor of mgbuild's ``--workers N`` or ``--dask ADDRESS`` (serial without
    either).

    Raises
    ------
    BuildError
        Both given, a bad count, dask missing, or no scheduler at the address.
    """
    if workers is not None and dask is not None:
        raise BuildError("give --workers N (a local cluster) or --dask ADDRESS, not both")
    if dask is not None:
        return DaskExecutor.connect(dask)
    if workers is not None:
        if isinstance(workers, float) and not math.isfinite(workers):
            raise BuildError(f"--workers expects a whole number of at least 1, found {workers}")
        return DaskExecutor.local(workers)
    return SerialExecutor()
