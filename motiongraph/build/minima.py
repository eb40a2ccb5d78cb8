"""Local minima of the window distance image below a threshold, scanned in tiles.

The candidate transitions of a motion graph are the local minima of the N×N image of
window distances (:mod:`motiongraph.build.distance`). :func:`find_local_minima` computes
it tile by tile with the GEMM form (:mod:`motiongraph.build.gemm`), tests each tile's
cells against their neighbours, and keeps only the minima, so the image is never held
whole. The tiles are tasks (:mod:`motiongraph.build.tiles`) that an executor runs
(:mod:`motiongraph.build.executor`); this module holds the scan's front end and the
per-tile minimum test (:func:`_tile_minima`).
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from motiongraph.build.decisions import certify_minima
from motiongraph.build.descent import descend
from motiongraph.build.distance import check_band, in_band, pair_terms, translation

# gemms: the tile task (motiongraph.build.tiles) calls it through this module, the one place
# the GEMMs of the scan are named (the decision tests perturb it here).
from motiongraph.build.gemm import combine, gemms  # noqa: F401
from motiongraph.build.windows import WindowFeatures

if TYPE_CHECKING:
    from motiongraph.build.executor import TileExecutor

log = logging.getLogger(__name__)

#: Record type of :func:`find_local_minima`: window indices ``a``, ``b`` (``T`` maps ``b``
#: onto ``a``), distance ``d`` (m² · weight), and the alignment ``theta`` (rad), ``x0``,
#: ``z0`` (m).
MINIMA_DTYPE = np.dtype(
    [
        ("a", np.int64),
        ("b", np.int64),
        ("d", np.float64),
        ("theta", np.float64),
        ("x0", np.float64),
        ("z0", np.float64),
    ]
)

# Below this share of below-threshold pairs in a tile, the minimum test gathers the 8
# neighbours of each candidate; above it, separable 3×3 minimum filters over the whole tile
# are cheaper. The filters cost a few ns per cell and a gathered test about 1 µs per
# candidate, so they pay for themselves from a few candidates per thousand cells.
_SPARSE_FRACTION = 0.002
# Tiles with fewer cells than this run their element-wise passes inline: a thread pool
# round trip costs more than it saves on small tiles.
_PARALLEL_MIN_CELLS = 1 << 18
# Rows per element-wise block: 64 rows of a 4096-column float32 tile are 1 MB, about one L2.
_ROW_BLOCK = 64
_MAX_THREADS = 8
#: Rows × columns (windows) of a tile at k·J ≤ 400 points (30 Hz): about 0.2–0.3 s of one
#: core, inside the 0.1–1 s that keeps a task scheduler's ~1 ms per task negligible.
DEFAULT_TILE = (512, 4096)
_NEIGHBOUR_OFFSETS = tuple((dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc)


def find_local_minima(
    features: WindowFeatures,
    threshold: float,
    diag_band: int,
    tile: int | tuple[int, int] = DEFAULT_TILE,
    stride: int = 1,
    exclude_clip_pairs: ArrayLike | None = None,
    progress: Callable[[int, int], None] | None = None,
    *,
    executor: TileExecutor | None = None,
    parts: str | os.PathLike[str] | None = None,
    resumed: Callable[[int, int], None] | None = None,
) -> np.ndarray:
    """Local minima of the window distance image below a threshold, scanned in tiles.

    ``(a, b)`` is a local minimum if ``D(a, b)`` is ≤ each of its 8 neighbours
    ``(a ± 1, b ± 1)`` that exist. A neighbour exists along an axis only if it is a window of
    the same clip as the centre along that axis: windows of different clips are never
    neighbours, even with adjacent indices, so a clip block's edge is a minimum when it is
    lower than the neighbours it has. Pairs of one clip with ``|a − b| ≤ diag_band`` are not
    reported (``a == b`` never is) but still count as neighbours, so the valley along the
    diagonal does not leave spurious minima on the band's edge.

    The image is never held whole. Each tile is a task
    (:func:`motiongraph.build.tiles.scan_tile`) that an executor runs, and the results are
    merged in plan order. Tiles are row strips of ``tile[0]`` windows against column blocks
    of ``tile[1]`` windows, each computed with a one-window halo so minima on tile borders
    are found exactly once. ``D`` is symmetric, so only tiles on or above the diagonal
    are computed and each minimum ``(a, b)`` is mirrored to ``(b, a)``: both directions are in
    the result (they are different transitions with the same ``d``). Memory is about
    ``3·(tile[0]+2)·(tile[1]+2)`` values (25 MB at the default tile in float32) plus the
    GEMM operands of one tile's rows and columns (``5·L + 4`` values per window, 25 MB at
    the default tile and k·J = 310) per process running tiles, on top of the features
    themselves (``3·L`` values per window, which may be memory-mapped).

    Which pairs are minima below the threshold is decided on a float64 reference value
    of each pair that does not depend on the BLAS thread count or summation order; the
    GEMM values in ``features.dtype`` settle a test alone only where their proven error
    bound allows (:mod:`motiongraph.build.decisions`), so the result is the same with any
    number of BLAS threads. The reported ``d``, ``theta``, ``x0``, ``z0`` are recomputed
    per pair in float64 (:func:`motiongraph.build.distance.pair_distances`).

    Parameters
    ----------
    features : WindowFeatures
    threshold : float
        Report minima with ``D < threshold`` (m² · weight); ``np.inf`` reports all.
    diag_band : int
        Same-clip half-width (windows) around the diagonal that is not reported.
    tile : int or (int, int)
        Tile rows × columns (windows); an int means square tiles.
    stride : int
        With ``stride > 1``, coarse to fine: scan only every ``stride``-th window of each
        clip (``stride²`` fewer pairs), then move each coarse minimum below the threshold by
        steepest descent over full-resolution neighbours until no neighbour is lower. The
        results are local minima of the full-resolution image (a subset of those of
        ``stride=1``); minima whose coarse samples all lie above the threshold are missed.
    exclude_clip_pairs : array_like of bool, shape (C, C), optional
        ``True`` at ``[ca, cb]`` drops minima with ``a`` in clip ``ca`` and ``b`` in clip
        ``cb``; tiles whose clip pairs are all excluded in both directions are skipped. For
        example ``np.eye(C, dtype=bool)`` keeps only transitions between different clips.
    progress : callable(done, total), optional
        Called after each tile with the number of tiles done and the total (to drive a
        progress bar from the CLI); first with the number of reused tiles when ``parts``
        had some.
    executor : TileExecutor, optional
        Runs the tiles (:mod:`motiongraph.build.executor`); default: one after another in
        this process. The result is the same whichever runs them.
    parts : path-like, optional
        Folder of finished tiles' minima (:class:`motiongraph.build.tiles.TileParts`, in
        a subfolder named by the scan): tiles with a part there are not computed again,
        and each tile computed is saved there as it finishes.
    resumed : callable(reused, total), optional
        Called once, before any tile is computed, with the number of tiles whose minima
        came from ``parts`` and the number of tiles.

    Returns
    -------
    ndarray, shape (M,), dtype :data:`MINIMA_DTYPE`
        Sorted by ``(a, b)``. ``alignment`` of each record maps window ``b`` onto ``a``.

    Raises
    ------
    ValueError
        On a NaN threshold, a negative band, a bad tile or stride, or a wrong
        ``exclude_clip_pairs`` shape.
    """
    thr = float(threshold)
    if math.isnan(thr):
        raise ValueError("threshold must be a number, got NaN")
    band = check_band(diag_band)
    tile_rc = _check_tile(tile)
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride must be an integer >= 1, got {stride!r}")
    n_clips = features.clip_window_starts.size
    excl = None
    if exclude_clip_pairs is not None:
        excl = np.asarray(exclude_clip_pairs, dtype=bool)
        if excl.shape != (n_clips, n_clips):
            raise ValueError(
                f"exclude_clip_pairs must have shape ({n_clips}, {n_clips}), got {excl.shape}"
            )
    n_win = features.n_windows
    if n_win == 0 or thr <= 0.0:
        return np.empty(0, dtype=MINIMA_DTYPE)

    if stride == 1:
        sel = None
    else:
        offset = np.arange(n_win) - features.clip_window_starts[features.window_clip]
        sel = np.flatnonzero(offset % stride == 0)
    clip = np.asarray(features.window_clip if sel is None else features.window_clip[sel])
    start = np.asarray(features.window_start if sel is None else features.window_start[sel])
    a, b = _scan_upper(features, sel, clip, start, thr, band, tile_rc, excl, progress,
                       executor, parts, resumed)
    if sel is not None:
        a, b = descend(features, sel[a], sel[b])
        swap = a > b
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        keep = ~in_band(features.window_clip, features.window_start, a, b, band)
        # Several coarse minima often run down into the same fine one.
        _, first = np.unique(a[keep] * n_win + b[keep], return_index=True)
        a, b = a[keep][first], b[keep][first]
    d_up, th_up = pair_terms(features, a, b)
    if sel is not None:
        # Descent only lowers D, but the coarse test ran in features.dtype: recheck.
        keep = d_up < thr
        a, b, d_up, th_up = a[keep], b[keep], d_up[keep], th_up[keep]

    # Mirror: D and the neighbourhood rules are symmetric, so (b, a) is a minimum too.
    # The optimum for (b, a) is the inverse transform: θ_ba = −θ_ab exactly (atan2 of the
    # negated sine term), which keeps both directions consistent to the last bit.
    x0_up, z0_up = translation(features, a, b, th_up)
    th_lo = -th_up
    x0_lo, z0_lo = translation(features, b, a, th_lo)
    rec = np.empty(2 * a.size, dtype=MINIMA_DTYPE)
    rec["a"] = np.concatenate([a, b])
    rec["b"] = np.concatenate([b, a])
    rec["d"] = np.concatenate([d_up, d_up])  # one value for both directions, bit for bit
    rec["theta"] = np.concatenate([th_up, th_lo])
    rec["x0"] = np.concatenate([x0_up, x0_lo])
    rec["z0"] = np.concatenate([z0_up, z0_lo])
    if excl is not None:
        wc = features.window_clip
        rec = rec[~excl[wc[rec["a"]], wc[rec["b"]]]]
    rec = rec[np.lexsort((rec["b"], rec["a"]))]
    log.debug(
        "find_local_minima: %d windows, stride %d, threshold %.4g: %d minima",
        n_win,
        stride,
        thr,
        rec.size,
    )
    return rec


def default_tile(n_points: int) -> tuple[int, int]:
    """The tile of :data:`DEFAULT_TILE`'s cost per pair times pairs for windows of
    ``n_points`` points: fewer columns as windows grow (a multiple of 256, at least 1,024),
    so that a tile stays near 0.3 s of one core at 120 Hz too (1,520 points: 512 × 1,024).

    Examples
    --------
    >>> default_tile(380), default_tile(1520)
    ((512, 4096), (512, 1024))
    """
    cols = int(DEFAULT_TILE[1] * 400 / max(int(n_points), 1)) // 256 * 256
    return DEFAULT_TILE[0], max(1024, min(DEFAULT_TILE[1], cols))


def _combine_rows(a: np.ndarray, b: np.ndarray, g: np.ndarray, lo: int, hi: int) -> None:
    combine(a[lo:hi], b[lo:hi], g[lo:hi])


def _scan_upper(
    features: WindowFeatures,
    sel: np.ndarray | None,
    clip: np.ndarray,
    start: np.ndarray,
    threshold: float,
    band: int,
    tile: tuple[int, int],
    excl: np.ndarray | None,
    progress: Callable[[int, int], None] | None,
    executor: TileExecutor | None,
    parts: str | os.PathLike[str] | None,
    resumed: Callable[[int, int], None] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Local minima ``(a, b)`` with ``a < b``, below threshold, outside the band, by tiles:
    plan the tiles, reuse saved parts, run the rest with the executor, merge in plan order.

    Indices are of the scanned windows (``sel``, or all windows when None).
    """
    # Imported here: tiles and executor run this module's tile kernel, so they import it.
    from motiongraph.build.executor import SerialExecutor
    from motiongraph.build.tiles import ScanContext, TileParts, plan_tiles

    context = ScanContext.build(features, sel, threshold, band, excl)
    tiles = plan_tiles(clip, start, tile, band, excl)
    found: list[tuple[np.ndarray, np.ndarray] | None] = [None] * len(tiles)
    store = None if parts is None else TileParts(Path(parts) / context.token(features))
    todo = []
    for k, t in enumerate(tiles):
        saved = None if store is None else store.load(t)
        if saved is None:
            todo.append(k)
        else:
            found[k] = saved
    done = len(tiles) - len(todo)
    if resumed is not None:
        resumed(done, len(tiles))
    if progress is not None and done:
        progress(done, len(tiles))
    runner_of = SerialExecutor() if executor is None else executor
    runner = runner_of.run(features, context, [tiles[k] for k in todo])
    try:
        for pos, minima in runner:
            k = todo[pos]
            found[k] = minima
            if store is not None:
                store.save(tiles[k], minima)
            done += 1
            if progress is not None:
                progress(done, len(tiles))
    finally:
        runner.close()
        if executor is None:
            runner_of.close()
    if not found:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    # Plan order, never completion order: the same result from any executor.
    return (np.concatenate([f[0] for f in found]).astype(np.int64, copy=False),
            np.concatenate([f[1] for f in found]).astype(np.int64, copy=False))


def _elementwise_threads() -> int:
    try:
        return max(1, min(len(os.sched_getaffinity(0)), _MAX_THREADS))
    except AttributeError:  # not on Linux
        return max(1, min(os.cpu_count() or 1, _MAX_THREADS))


def _row_blocks(n_rows: int) -> tuple[list[int], list[int]]:
    los = list(range(0, n_rows, _ROW_BLOCK))
    return los, [min(lo + _ROW_BLOCK, n_rows) for lo in los]


@dataclass(frozen=True)
class _TileContext:
    """What the minimum test of one tile needs besides its values.

    ``row_info`` / ``col_info`` are (prev exists, next exists, is a clip edge) per interior
    row / column; ``h3_rows`` / ``h3_cols`` the largest half norm ``h`` among each interior
    row's (column's) window and its two neighbours, so that ``kappa·(h3_r + h3_c) + tau``
    bounds the GEMM error of a cell and of all its neighbours
    (:mod:`motiongraph.build.decisions`).
    """

    threshold_half: float
    row_info: tuple[np.ndarray, np.ndarray, np.ndarray]
    col_info: tuple[np.ndarray, np.ndarray, np.ndarray]
    i0: int
    j0: int
    h3_rows: np.ndarray
    h3_cols: np.ndarray
    kappa: float
    tau: float
    reference: Callable[[np.ndarray, np.ndarray], np.ndarray]

    @property
    def delta_max(self) -> float:
        """An error bound that holds for every cell of the tile."""
        return self.kappa * (float(self.h3_rows.max()) + float(self.h3_cols.max())) + self.tau


def _tile_minima(
    e: np.ndarray,
    eflat: np.ndarray,
    width: int,
    ctx: _TileContext,
    r0: int,
    r1: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Interior cells in rows ``r0 … r1 − 1`` of a halo-padded tile that are local minima
    below the threshold, as (row, column) interior indices.

    ``e`` is (nr+2, nc+2) and is a view at offset 0 of the contiguous buffer ``eflat`` whose
    rows are ``width`` long. The passes here only discard cells that the error bound proves
    are not minima below the threshold, and cells on or below the diagonal (``a ≥ b``),
    which the scan never reports (they still count as neighbours);
    :func:`_certified_test` decides the rest.
    """
    es = e[r0 : r1 + 2]
    nr, nc = r1 - r0, e.shape[1] - 2
    centre = es[1:-1, 1:-1]
    dt = e.dtype.type
    # Rounded up to the tile dtype, so the float comparison keeps every cell that could be
    # below the threshold in float64.
    cand = centre < _round_up(dt, ctx.threshold_half + ctx.delta_max)
    _drop_lower_triangle(cand, ctx.i0 + r0, ctx.j0)
    n_cand = np.count_nonzero(cand)
    if n_cand == 0:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty
    if n_cand <= _SPARSE_FRACTION * nr * nc:
        r, c = np.divmod(np.flatnonzero(cand), nc)
        r += r0
        ok = _certified_test(eflat, width, r, c, ctx)
        return r[ok], c[ok]

    # Dense: the minimum over each cell's existing neighbours and itself, as two separable
    # passes (4 np.minimum instead of 8 comparisons): a neighbour exists along an axis
    # independently of the other axis, so the minimum over rows, then over columns, is the
    # minimum over the neighbourhood. Only clip edges need their own rows and columns. A
    # cell more than two error bounds above that minimum surely has a lower neighbour.
    rmin = np.minimum(es[:-2], es[1:-1])
    np.minimum(rmin, es[2:], out=rmin)
    prev_r, next_r, edge_r = (info[r0:r1] for info in ctx.row_info)
    _edge_minima(rmin, es[1:-1], es[:-2], es[2:], prev_r, next_r, edge_r, axis=0)
    m3 = np.minimum(rmin[:, :-2], rmin[:, 1:-1])
    np.minimum(m3, rmin[:, 2:], out=m3)
    prev_c, next_c, edge_c = ctx.col_info
    _edge_minima(m3, rmin[:, 1:-1], rmin[:, :-2], rmin[:, 2:], prev_c, next_c, edge_c, axis=1)
    np.subtract(centre, m3, out=m3)
    # fl(c − m) ≤ (c − m)(1 + u): a float excess above 2·δ·(1 + 1e-3) proves the real one.
    # The tile's largest δ first, in one pass; then each remaining cell's own δ (one
    # window with a large extent would otherwise widen the margin of every cell).
    keep = m3 <= _round_up(dt, 2.0 * ctx.delta_max * (1.0 + 1e-3))
    keep &= cand
    idx = np.flatnonzero(keep)
    r, c = np.divmod(idx, nc)
    delta = ctx.kappa * (ctx.h3_rows[r0 + r] + ctx.h3_cols[c]) + ctx.tau
    own = m3.reshape(-1)[idx] <= 2.0 * delta * (1.0 + 1e-3)
    r, c = r[own] + r0, c[own]
    ok = _certified_test(eflat, width, r, c, ctx)
    return r[ok], c[ok]


def _edge_minima(
    out: np.ndarray,
    centre: np.ndarray,
    before: np.ndarray,
    after: np.ndarray,
    has_before: np.ndarray,
    has_after: np.ndarray,
    edge: np.ndarray,
    axis: int,
) -> None:
    """Redo one pass of the separable minimum filter on the rows (``axis=0``) or columns
    (``axis=1``) on a clip edge: ``out = min(centre, before where it exists, after where it
    exists)`` there. ``centre``, ``before`` and ``after`` are the same-shaped views of the
    line itself and of its two neighbour lines."""
    idx = np.flatnonzero(edge)
    if idx.size == 0:
        return
    sel = (idx, slice(None)) if axis == 0 else (slice(None), idx)
    shape = (-1, 1) if axis == 0 else (1, -1)
    inf = out.dtype.type(np.inf)
    m = centre[sel].copy()
    np.minimum(m, np.where(has_before[idx].reshape(shape), before[sel], inf), out=m)
    np.minimum(m, np.where(has_after[idx].reshape(shape), after[sel], inf), out=m)
    out[sel] = m


def _drop_lower_triangle(cand: np.ndarray, a0: int, b0: int) -> None:
    """Clear the cells with ``a ≥ b`` of a candidate mask whose cell ``[i, j]`` is the pair
    ``(a0 + i, b0 + j)``. Only the first column block of a row strip has any."""
    n_rows, n_cols = cand.shape
    for i in range(max(0, b0 - a0), n_rows):
        cand[i, : min(a0 + i - b0 + 1, n_cols)] = False


def _round_up(dt: type, value: float) -> np.floating:
    """The smallest value of type ``dt`` that is ≥ ``value``."""
    v = dt(value)
    return v if float(v) >= value else np.nextafter(v, dt(np.inf))


def _certified_test(
    eflat: np.ndarray, width: int, r: np.ndarray, c: np.ndarray, ctx: _TileContext
) -> np.ndarray:
    """Minimum and threshold test of interior cells (r, c), decided on the float64
    reference value (:func:`motiongraph.build.decisions.certify_minima`)."""
    base = (r + 1) * width + (c + 1)
    centre = eflat[base].astype(np.float64)
    neigh = np.empty((r.size, len(_NEIGHBOUR_OFFSETS)))
    exists = np.empty((r.size, len(_NEIGHBOUR_OFFSETS)), dtype=bool)
    row_exists = {-1: ctx.row_info[0][r], 0: True, 1: ctx.row_info[1][r]}
    col_exists = {-1: ctx.col_info[0][c], 0: True, 1: ctx.col_info[1][c]}
    for k, (dr, dc) in enumerate(_NEIGHBOUR_OFFSETS):
        exists[:, k] = row_exists[dr] & col_exists[dc]
        neigh[:, k] = eflat[base + dr * width + dc]
    delta = ctx.kappa * (ctx.h3_rows[r] + ctx.h3_cols[c]) + ctx.tau
    return certify_minima(
        centre,
        neigh,
        exists,
        delta,
        ctx.threshold_half,
        r + ctx.i0,
        c + ctx.j0,
        _NEIGHBOUR_OFFSETS,
        ctx.reference,
    )


def _tile_is_empty(
    clip: np.ndarray,
    start: np.ndarray,
    i0: int,
    i1: int,
    j0: int,
    j1: int,
    band: int,
    excl: np.ndarray | None,
) -> bool:
    """Whether no pair of the tile can be reported, so it need not be computed."""
    if i0 + 1 >= j1:  # no pair with a < b
        return True
    ca0, ca1, cb0, cb1 = clip[i0], clip[i1 - 1], clip[j0], clip[j1 - 1]
    if ca0 == ca1 == cb0 == cb1:
        reach = max(
            abs(int(start[j1 - 1]) - int(start[i0])), abs(int(start[i1 - 1]) - int(start[j0]))
        )
        if reach <= band:
            return True
    if excl is not None:
        ra = np.unique(clip[i0:i1])
        rb = np.unique(clip[j0:j1])
        if np.all(excl[np.ix_(ra, rb)] & excl[np.ix_(rb, ra)].T):
            return True
    return False


def _neighbourhood_max(h: np.ndarray) -> np.ndarray:
    """``max(h[i − 1], h[i], h[i + 1])`` per index (the ends use the neighbours they have)."""
    out = h.copy()
    if h.size > 1:
        np.maximum(out[1:], h[:-1], out=out[1:])
        np.maximum(out[:-1], h[1:], out=out[:-1])
    return out


def _check_tile(tile: int | tuple[int, int]) -> tuple[int, int]:
    rc = (tile, tile) if isinstance(tile, (int, np.integer)) else tuple(tile)
    if len(rc) != 2 or not all(
        isinstance(t, (int, np.integer)) and not isinstance(t, bool) and t >= 1 for t in rc
    ):
        raise ValueError(f"tile must be an integer >= 1 or a pair of them, got {tile!r}")
    return int(rc[0]), int(rc[1])
