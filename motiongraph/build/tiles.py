"""The distance scan as tile tasks: the plan, the task of one tile, and finished tiles' parts.

:func:`motiongraph.build.minima.find_local_minima` scans the upper triangle of the N×N
window distance image in tiles. Here each tile is a task that any process can run:
:func:`scan_tile` is a pure function of the features, a small :class:`ScanContext` shared by
every tile of the scan, and the tile's bounds (a :class:`Tile`), and returns the tile's
local minima below the threshold as two int64 index arrays. Which process runs which tile
is an executor's business (:mod:`motiongraph.build.executor`); the scan merges the results
in plan order, so the result does not depend on the order tiles finish in.

A tile computes its GEMM operands from the feature rows it needs (``O(rows·L)``, next to
the ``O(rows·cols·L)`` of its GEMMs), so a scan holds no per-window operands beyond the
features, which may be memory-mapped (:func:`motiongraph.build.windows.open_features`).

Resume. :class:`TileParts` keeps each finished tile's minima in a part file named by the
tile, in a folder named by :meth:`ScanContext.token` (everything a tile's result depends
on besides the features), so a killed scan starts again from its finished tiles.
"""

from __future__ import annotations

import hashlib
import json
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from motiongraph.build import minima as kernel
from motiongraph.build.decisions import gemm_error_factor, reference_half_distance
from motiongraph.build.distance import in_band
from motiongraph.build.gemm import col_operands, row_operands
from motiongraph.build.windows import WindowFeatures

#: A tile's minima: window indices ``a`` and ``b`` (of the scanned windows), int64, ``a < b``.
TileMinima = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, order=True)
class Tile:
    """Rows ``i0 … i1 − 1`` against columns ``j0 … j1 − 1`` of the scanned windows."""

    i0: int
    i1: int
    j0: int
    j1: int

    @property
    def name(self) -> str:
        """``"i0-i1_j0-j1"``, the name of the tile's part file."""
        return f"{self.i0}-{self.i1}_{self.j0}-{self.j1}"

    @property
    def cells(self) -> int:
        """Window pairs in the tile."""
        return (self.i1 - self.i0) * (self.j1 - self.j0)


def plan_tiles(
    clip: np.ndarray,
    start: np.ndarray,
    tile: tuple[int, int],
    band: int,
    excl: np.ndarray | None,
) -> list[Tile]:
    """The tiles of the upper triangle that can hold a reported minimum, in scan order.

    Row strips of ``tile[0]`` windows against column blocks of ``tile[1]`` that start at
    each strip's first row, so only the triangle inside the first block of a strip is
    computed twice (about ``N·tile[0]/2`` extra pairs in all). Tiles of pairs that are all
    in the diagonal band, all below the diagonal, or all of excluded clip pairs are left
    out.

    Parameters
    ----------
    clip, start : ndarray of int64, shape (n,)
        Clip and start frame of each scanned window.
    tile : (int, int)
        Rows × columns.
    band : int
        Same-clip half-width (windows) that is not reported.
    excl : ndarray of bool, shape (C, C), or None
        Clip pairs whose minima are dropped.

    Returns
    -------
    list of Tile
    """
    n = clip.size
    t_rows, t_cols = min(tile[0], n), min(tile[1], n)
    tiles = []
    for i0 in range(0, n, t_rows):
        i1 = min(i0 + t_rows, n)
        for j0 in range(i0, n, t_cols):
            j1 = min(j0 + t_cols, n)
            if not kernel._tile_is_empty(clip, start, i0, i1, j0, j1, band, excl):
                tiles.append(Tile(i0, i1, j0, j1))
    return tiles


@dataclass(frozen=True, eq=False)
class ScanContext:
    """What every tile of one scan shares besides the features: a few numbers, and for a
    coarse scan the indices of the scanned windows.

    Attributes
    ----------
    threshold_half : float
        Half the distance threshold (m² · weight): the tiles hold ``D/2``.
    band : int
        Same-clip half-width (windows) around the diagonal that is not reported.
    kappa, tau : float
        The GEMM error bound of :func:`motiongraph.build.decisions.gemm_error_factor`.
    n : int
        Number of scanned windows.
    sel : ndarray of int64, shape (n,), or None
        Window index of each scanned window (a coarse scan); None: all windows.
    excl : ndarray of bool, shape (C, C), or None
        Clip pairs whose minima are dropped (see ``find_local_minima``).
    """

    threshold_half: float
    band: int
    kappa: float
    tau: float
    n: int
    sel: np.ndarray | None = None
    excl: np.ndarray | None = None

    @classmethod
    def build(
        cls,
        features: WindowFeatures,
        sel: np.ndarray | None,
        threshold: float,
        band: int,
        excl: np.ndarray | None,
    ) -> ScanContext:
        """The context of a scan of ``features`` (windows ``sel``, or all) below
        ``threshold`` (m² · weight)."""
        kappa, tau = gemm_error_factor(features.n_points, features.dtype)
        n = features.n_windows if sel is None else int(sel.size)
        # Halving is exact in binary floating point.
        return cls(threshold / 2.0, band, kappa, tau, n, sel, excl)

    def windows(self, idx: np.ndarray | slice) -> np.ndarray | slice:
        """Window indices of scanned indices ``idx``."""
        return idx if self.sel is None else self.sel[idx]

    def token(self, features: WindowFeatures) -> str:
        """16 hex digits naming this scan of ``features``' shape: equal tokens, equal tile
        results (the features' values are the work folder's business)."""
        h = hashlib.sha256()
        h.update(json.dumps([
            float(self.threshold_half).hex(), self.band, float(self.kappa).hex(),
            float(self.tau).hex(), self.n, features.n_windows, features.n_points,
            str(features.dtype),
        ]).encode())
        for arr in (self.sel, self.excl):
            h.update(b"-" if arr is None else np.ascontiguousarray(arr).tobytes())
        return h.hexdigest()[:16]


class TileWorkspace:
    """Buffers and an optional thread pool that one process reuses across tiles.

    Parameters
    ----------
    threads : int
        Threads for the element-wise passes of a tile (1: inline). numpy releases the GIL
        in them; the GEMMs are threaded by BLAS anyway.
    """

    def __init__(self, threads: int = 1) -> None:
        self.pool = ThreadPoolExecutor(threads) if threads > 1 else None
        self._bufs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def buffers(
        self, rows: int, cols: int, dtype: np.dtype
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Three C-contiguous buffers of at least ``rows`` × ``cols``, of one row width."""
        b = self._bufs
        if b is None or b[0].dtype != dtype or b[0].shape[0] < rows or b[0].shape[1] < cols:
            shape = (rows, cols) if b is None else (
                max(rows, b[0].shape[0]), max(cols, b[0].shape[1]))
            self._bufs = b = tuple(np.empty(shape, dtype=dtype) for _ in range(3))
        return b

    def close(self) -> None:
        """Stop the thread pool and drop the buffers."""
        if self.pool is not None:
            self.pool.shutdown()
            self.pool = None
        self._bufs = None


def scan_tile(
    tile: Tile,
    features: WindowFeatures,
    context: ScanContext,
    workspace: TileWorkspace | None = None,
) -> TileMinima:
    """Local minima below the threshold of one tile, outside the band, with ``a < b``.

    The tile is computed with a one-window halo, so minima on tile borders are found
    exactly once over the plan of :func:`plan_tiles`; which cells are minima is decided by
    ``motiongraph.build.minima._tile_minima`` on the float64 reference wherever the GEMM's
    error bound leaves doubt, so the result does not depend on the BLAS thread count.

    Parameters
    ----------
    tile : Tile
    features : WindowFeatures
    context : ScanContext
    workspace : TileWorkspace, optional
        Reused buffers and threads (default: fresh buffers, one thread).

    Returns
    -------
    a, b : ndarray of int64, shape (M,)
        Scanned-window indices of the minima, in the order the test found them.
    """
    ws = workspace if workspace is not None else TileWorkspace()
    n = context.n
    i0, i1, j0, j1 = tile.i0, tile.i1, tile.j0, tile.j1
    r_lo, r_hi = max(i0 - 1, 0), min(i1 + 1, n)
    c_lo, c_hi = max(j0 - 1, 0), min(j1 + 1, n)
    nr, nc = i1 - i0, j1 - j0
    ebuf, abuf, bbuf = ws.buffers(nr + 2, nc + 2, features.dtype)
    e = ebuf[: nr + 2, : nc + 2]
    eflat = ebuf.reshape(-1)
    width = ebuf.shape[1]
    ro, co = r_lo - (i0 - 1), c_lo - (j0 - 1)
    # Halo cells outside the matrix are +inf: never lower than a centre.
    if ro:
        e[0] = np.inf
    if r_hi < i1 + 1:
        e[nr + 1] = np.inf
    if co:
        e[:, 0] = np.inf
    if c_hi < j1 + 1:
        e[:, nc + 1] = np.inf
    hr, hc = r_hi - r_lo, c_hi - c_lo
    xz_r, y_r = row_operands(features, context.windows(slice(r_lo, r_hi)))
    xz_c, zmx_c, y_c = col_operands(features, context.windows(slice(c_lo, c_hi)))
    a, b, g = kernel.gemms(
        xz_r, y_r, xz_c, zmx_c, y_c,
        e[ro : ro + hr, co : co + hc], abuf[:hr, :hc], bbuf[:hr, :hc],
    )
    row_info, h3_rows = _neighbours(features, context, i0, i1)
    col_info, h3_cols = _neighbours(features, context, j0, j1)
    ctx = kernel._TileContext(
        threshold_half=context.threshold_half,
        row_info=row_info,
        col_info=col_info,
        i0=i0,
        j0=j0,
        h3_rows=h3_rows,
        h3_cols=h3_cols,
        kappa=context.kappa,
        tau=context.tau,
        reference=partial(_reference, features, context),
    )
    combine = partial(kernel._combine_rows, a, b, g)
    minima = partial(kernel._tile_minima, e, eflat, width, ctx)
    if ws.pool is None or nr * nc < kernel._PARALLEL_MIN_CELLS:
        combine(0, hr)
        r, c = minima(0, nr)
    else:
        # Row blocks of ~1 MB stay in cache between the passes.
        list(ws.pool.map(combine, *kernel._row_blocks(hr)))
        found = list(ws.pool.map(minima, *kernel._row_blocks(nr)))
        r = np.concatenate([x[0] for x in found])
        c = np.concatenate([x[1] for x in found])
    a_idx = (r + i0).astype(np.int64, copy=False)
    b_idx = (c + j0).astype(np.int64, copy=False)
    wa, wb = context.windows(a_idx), context.windows(b_idx)
    clip, start = features.window_clip, features.window_start
    keep = (a_idx < b_idx) & ~in_band(clip, start, wa, wb, context.band)
    if context.excl is not None:
        ca, cb = clip[wa], clip[wb]
        keep &= ~(context.excl[ca, cb] & context.excl[cb, ca])
    return a_idx[keep], b_idx[keep]


def _reference(
    features: WindowFeatures, context: ScanContext, rows: np.ndarray, cols: np.ndarray
) -> np.ndarray:
    return reference_half_distance(features, context.windows(rows), context.windows(cols))


def _neighbours(
    features: WindowFeatures, context: ScanContext, lo: int, hi: int
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """(prev exists, next exists, is a clip edge) and the neighbourhood-max half norm
    ``h3`` of scanned windows ``lo … hi − 1``, from the windows one beyond each end."""
    e_lo, e_hi = max(lo - 1, 0), min(hi + 1, context.n)
    idx = context.windows(slice(e_lo, e_hi))
    clip = np.asarray(features.window_clip[idx])
    prev_ok = np.zeros(clip.size, dtype=bool)
    prev_ok[1:] = clip[1:] == clip[:-1]
    next_ok = np.zeros(clip.size, dtype=bool)
    next_ok[:-1] = prev_ok[1:]
    inner = slice(lo - e_lo, hi - e_lo)
    prev_ok, next_ok = prev_ok[inner], next_ok[inner]
    h = (features.xz_sq[idx] + features.y_sq[idx]) * 0.5
    h3 = kernel._neighbourhood_max(h)[inner]
    return (prev_ok, next_ok, ~(prev_ok & next_ok)), h3


class TileParts:
    """Finished tiles' minima, one part file per tile, in one folder.

    A part is ``NAME.npy`` (:attr:`Tile.name`), an int64 array of shape (2, M): ``a`` and
    ``b``. It is written to a temporary name and renamed, so a part that exists is whole
    after a killed process; one that does not read back (a power cut before the data
    reached the disk) counts as missing and its tile is computed again.

    Parameters
    ----------
    folder : path-like
        Created when missing.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def path(self, tile: Tile) -> Path:
        """The part file of ``tile``."""
        return self.folder / f"{tile.name}.npy"

    def load(self, tile: Tile) -> TileMinima | None:
        """The saved minima of ``tile``, or None when it has no readable part."""
        try:
            arr = np.load(self.path(tile), allow_pickle=False)
        except (OSError, ValueError, EOFError):
            return None
        if arr.dtype != np.int64 or arr.ndim != 2 or arr.shape[0] != 2:
            return None
        return arr[0].copy(), arr[1].copy()

    def save(self, tile: Tile, found: TileMinima) -> None:
        """Write the minima of ``tile`` atomically."""
        arr = np.stack([np.asarray(found[0], np.int64), np.asarray(found[1], np.int64)])
        target = self.path(tile)
        tmp = target.with_name(f".{target.name}.tmp")
        with open(tmp, "wb") as fh:
            np.save(fh, arr, allow_pickle=False)
        os.replace(tmp, target)

    def count(self) -> int:
        """Part files in the folder (of any tile plan)."""
        return sum(1 for p in self.folder.glob("*.npy"))
