"""Windowed point-cloud distance of Kovar, Gleicher and Pighin (2002), computed by GEMM.

A *window* is ``k`` consecutive frames of one clip; window ``s`` of clip ``c`` covers frames
``s … s+k-1`` and is valid only if all of them lie in the clip. Its point cloud is the world
positions of all ``J`` joints in those frames, each point weighted by ``w[t, j]``. The distance
between window ``a`` (cloud ``p``) and window ``b`` (cloud ``p'``) is

    D(a, b) = min over θ, x0, z0 of Σ w ‖p − T(p')‖²        (squared distances, summed)

with ``T(p') = (x' cos θ + z' sin θ + x0, y', −x' sin θ + z' cos θ + z0)``: a yaw about +Y and
a translation on the floor (see ``/work/shared/notes/algorithms.md`` §1). Units are metres²
times the weight unit. ``T`` maps window ``b`` onto window ``a``.

Closed form. Remove each window's weighted x–z centroid (x̄, z̄) and write x̃ = x − x̄. Then

    a = Σw(x̃ x̃' + z̃ z̃'),   b = Σw(x̃ z̃' − z̃ x̃'),   θ = atan2(b, a),
    D = Σw(x̃² + z̃²) + Σw(x̃'² + z̃'²) − 2·sqrt(a² + b²) + Σw(y − y')²,
    (x0, z0) = (x̄, z̄) − R(θ)(x̄', z̄'),  R(θ)(x, z) = (x cos θ + z sin θ, −x sin θ + z cos θ).

Every term is an inner product of the per-window vectors √w·x̃, √w·z̃ and √w·y, so a block
of the N×N distance image is three matrix products plus per-window norms
(:func:`pair_distance_block`), about 10·k·J flops per pair.

Transitions. Kovar compares the k frames *starting* at A_i with the k frames *ending* at B_j.
Here both are just windows, indexed by their first frame (:attr:`WindowFeatures.window_start`):
the transition A_i → B_j is the pair (window starting at i, window starting at j − k + 1).
Mapping minima to transitions is left to the caller.

The candidate transitions are local minima of the distance image, found by
:func:`find_local_minima`, which scans the image in tiles without ever holding it whole.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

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
# are cheaper. Measured break-even on 512 × 4096 float32 tiles is 5–7 %.
_SPARSE_FRACTION = 0.05
# Pairs per chunk in the per-pair (gather) code paths: bounds the temporaries to a few tens of
# MB for k·J = 310 points.
_PAIR_CHUNK = 4096
# Rows per chunk in distance_matrix, so that its temporaries stay a small multiple of a chunk.
_MATRIX_ROW_CHUNK = 1024
# Tiles with fewer cells than this run their element-wise passes inline: a thread pool
# round trip costs more than it saves on small tiles.
_PARALLEL_MIN_CELLS = 1 << 18
# Rows per element-wise block: 64 rows of a 4096-column float32 tile are 1 MB, about one L2.
_ROW_BLOCK = 64
_MAX_THREADS = 8
_NEIGHBOUR_OFFSETS = tuple((dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc)


@dataclass(frozen=True, eq=False)
class WindowFeatures:
    """Per-window vectors that the distance GEMMs consume. Build with :func:`window_features`.

    ``N`` is the number of valid windows and ``L`` the number of points per window with a
    non-zero weight (``L ≤ k·J``: zero-weight points are dropped, as they add nothing). Points
    are ordered frame-major: ``(t, j)`` for ``t`` in the window, ``j`` in the joints, skipping
    zero weights. All arrays are read-only.

    Attributes
    ----------
    k : int
        Window length in frames.
    weights : ndarray, shape (k, J), float64
        Point weights, the ``(J,)`` form broadcast along the window.
    point_mask : ndarray, shape (k, J), bool
        Which points are kept (``weights > 0``).
    xz : ndarray, shape (N, 2L), ``dtype``
        ``[√w·(x − x̄), √w·(z − z̄)]``: centred, weight-scaled x and z, side by side so that
        one GEMM operand holds both. :attr:`x` and :attr:`z` are views of the two halves.
    y : ndarray, shape (N, L), ``dtype``
        ``√w·y − y_offset``. The offset is the same for every window, so it cancels in every
        difference ``y − y'`` but shrinks the norms and hence the float32 cancellation error.
    y_offset : ndarray, shape (L,), float64
        Mean of ``√w·y`` over all windows (m · √weight).
    xz_sq : ndarray, shape (N,), float64
        ``Σw(x̃² + z̃²)``, the squared norm of the stored ``xz`` row.
    y_sq : ndarray, shape (N,), float64
        Squared norm of the stored ``y`` row.
    centroid : ndarray, shape (N, 2), float64
        Weighted x–z centroid ``(x̄, z̄)`` of each window in world coordinates (m).
    total_weight : float
        ``W = Σ w`` over the window's ``k·J`` points (the same for every window).
    window_start : ndarray, shape (N,), int64
        Global frame index (into ``positions``) of each window's first frame.
    window_clip : ndarray, shape (N,), int64
        Clip index of each window. Windows are ordered by clip, then by start frame, so the
        windows of clip ``c`` are ``clip_window_starts[c] … clip_window_stops[c] − 1``.
    clip_window_starts, clip_window_stops : ndarray, shape (C,), int64
        Range of window indices of each clip (empty for clips shorter than ``k``).
    """

    k: int
    weights: NDArray[np.float64]
    point_mask: NDArray[np.bool_]
    xz: np.ndarray
    y: np.ndarray
    y_offset: NDArray[np.float64]
    xz_sq: NDArray[np.float64]
    y_sq: NDArray[np.float64]
    centroid: NDArray[np.float64]
    total_weight: float
    window_start: NDArray[np.int64]
    window_clip: NDArray[np.int64]
    clip_window_starts: NDArray[np.int64]
    clip_window_stops: NDArray[np.int64]

    @property
    def n_windows(self) -> int:
        """Number of valid windows ``N``."""
        return int(self.xz.shape[0])

    @property
    def n_points(self) -> int:
        """Points per window with a non-zero weight, ``L``."""
        return int(self.y.shape[1])

    @property
    def dtype(self) -> np.dtype:
        """Floating type of the GEMM operands (float32 or float64)."""
        return self.xz.dtype

    @property
    def x(self) -> np.ndarray:
        """``√w·(x − x̄)``, shape (N, L): a view of the first half of :attr:`xz`."""
        return self.xz[:, : self.n_points]

    @property
    def z(self) -> np.ndarray:
        """``√w·(z − z̄)``, shape (N, L): a view of the second half of :attr:`xz`."""
        return self.xz[:, self.n_points :]


def window_features(
    positions: ArrayLike,
    starts: ArrayLike,
    stops: ArrayLike,
    k: int,
    weights: ArrayLike | None = None,
    dtype: DTypeLike = np.float32,
) -> WindowFeatures:
    """Precompute the GEMM operands of every valid window.

    Parameters
    ----------
    positions : array_like, shape (F, J, 3)
        World joint positions of all clips concatenated (m, Y up).
    starts, stops : array_like of int, shape (C,)
        Clip ``c`` is frames ``starts[c] … stops[c] − 1``. A clip shorter than ``k`` frames has
        no window.
    k : int
        Window length in frames (``k ≥ 1``).
    weights : array_like, shape (J,) or (k, J), optional
        Non-negative point weights; ``(k, J)`` tapers along the window. Default: all ones.
    dtype : float32 or float64
        Type of the GEMM operands. float32 doubles GEMM speed; the centring and the
        ``y_offset`` keep its cancellation error near 1e-6 of the window norms.

    Returns
    -------
    WindowFeatures

    Raises
    ------
    ValueError
        On a wrong shape, a non-finite position, a clip outside ``0 … F``, negative or
        all-zero weights, or an unsupported ``dtype``.

    Examples
    --------
    Two clips of 12 and 5 frames with k = 6 give 7 + 0 windows: the second clip is too short.

    >>> f = window_features(np.zeros((17, 2, 3)), [0, 12], [12, 17], 6)
    >>> f.n_windows, f.window_start.tolist()
    (7, [0, 1, 2, 3, 4, 5, 6])
    """
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3:
        raise ValueError(f"positions must have shape (F, J, 3), got {pos.shape}")
    n_frames, n_joints = pos.shape[:2]
    starts_arr = _int_vector(starts, "starts")
    stops_arr = _int_vector(stops, "stops")
    if starts_arr.shape != stops_arr.shape:
        raise ValueError(
            f"starts and stops must have the same shape, got {starts_arr.shape} and "
            f"{stops_arr.shape}"
        )
    bad = np.flatnonzero((starts_arr < 0) | (stops_arr < starts_arr) | (stops_arr > n_frames))
    if bad.size:
        c = int(bad[0])
        raise ValueError(
            f"clip {c} is frames {starts_arr[c]}..{stops_arr[c]}, expected "
            f"0 <= start <= stop <= {n_frames}"
        )
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise ValueError(f"k must be an integer >= 1, got {k!r}")
    k = int(k)
    w = _weights(weights, k, n_joints)
    dt = np.dtype(dtype)
    if dt not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise ValueError(f"dtype must be float32 or float64, got {dt}")

    lengths = np.maximum(stops_arr - starts_arr - k + 1, 0)
    clip_window_stops = np.cumsum(lengths)
    clip_window_starts = clip_window_stops - lengths
    n_windows = int(clip_window_stops[-1]) if lengths.size else 0
    window_clip = np.repeat(np.arange(lengths.size, dtype=np.int64), lengths)
    # Start frame = clip start + position of the window within its clip.
    within = np.arange(n_windows, dtype=np.int64) - clip_window_starts[window_clip]
    window_start = starts_arr[window_clip] + within
    finite = np.isfinite(pos).all(axis=(1, 2))
    if not finite.all():
        raise ValueError(f"positions must be finite, frame {int(np.argmin(finite))} is not")

    mask = w > 0
    t_idx, j_idx = np.nonzero(mask)  # frame-major order of the kept points
    w_kept = w[mask]
    sqrt_w = np.sqrt(w_kept)
    total_weight = float(w.sum())
    n_points = int(w_kept.size)

    xz = np.empty((n_windows, 2 * n_points), dtype=dt)
    y = np.empty((n_windows, n_points), dtype=dt)
    centroid = np.empty((n_windows, 2))
    # First pass: the y offset, so that the stored (possibly float32) y is already centred.
    y_sum = np.zeros(n_points)
    for lo in range(0, n_windows, _PAIR_CHUNK):
        frames = window_start[lo : lo + _PAIR_CHUNK, None] + t_idx
        y_sum += pos[frames, j_idx, 1].sum(axis=0)
    y_offset = sqrt_w * (y_sum / max(n_windows, 1))
    for lo in range(0, n_windows, _PAIR_CHUNK):
        hi = min(lo + _PAIR_CHUNK, n_windows)
        pts = pos[window_start[lo:hi, None] + t_idx, j_idx]  # (n, L, 3)
        # Zero-weight points are not in pts, so they cannot move the centroid either.
        cen = pts[:, :, [0, 2]].transpose(0, 2, 1) @ w_kept / total_weight  # (n, 2)
        centroid[lo:hi] = cen
        xz[lo:hi, :n_points] = (pts[:, :, 0] - cen[:, :1]) * sqrt_w
        xz[lo:hi, n_points:] = (pts[:, :, 2] - cen[:, 1:]) * sqrt_w
        y[lo:hi] = pts[:, :, 1] * sqrt_w - y_offset
    # Norms of the stored (rounded) vectors, so that D(a, a) is 0 up to float64 rounding.
    xz_sq = _row_sq(xz)
    y_sq = _row_sq(y)
    clip_window_starts = clip_window_starts.astype(np.int64)
    clip_window_stops = clip_window_stops.astype(np.int64)
    arrays = (w, mask, xz, y, y_offset, xz_sq, y_sq, centroid, window_start, window_clip)
    for arr in (*arrays, clip_window_starts, clip_window_stops):
        arr.flags.writeable = False
    return WindowFeatures(
        k=k,
        weights=w,
        point_mask=mask,
        xz=xz,
        y=y,
        y_offset=y_offset,
        xz_sq=xz_sq,
        y_sq=y_sq,
        centroid=centroid,
        total_weight=total_weight,
        window_start=window_start,
        window_clip=window_clip,
        clip_window_starts=clip_window_starts,
        clip_window_stops=clip_window_stops,
    )


def pair_distance_block(
    features: WindowFeatures, rows: ArrayLike | slice, cols: ArrayLike | slice
) -> np.ndarray:
    """Distances of a block of window pairs, from three GEMMs plus norms.

    Parameters
    ----------
    features : WindowFeatures
    rows, cols : array_like of int or slice
        Window indices ``a`` (shape (n,)) and ``b`` (shape (m,)).

    Returns
    -------
    ndarray, shape (n, m), ``features.dtype``
        ``D[i, j] = D(rows[i], cols[j])`` (m² · weight), clamped at 0 where rounding made it
        slightly negative.
    """
    r = _index(rows, features.n_windows, "rows")
    c = _index(cols, features.n_windows, "cols")
    xz_r, y_r = _row_operands(features, r)
    xz_c, zmx_c, y_c = _col_operands(features, c)
    half = _half_distance(xz_r, y_r, xz_c, zmx_c, y_c)
    half *= 2.0
    return half


def distance_matrix(
    features: WindowFeatures,
    rows: ArrayLike | slice | None = None,
    cols: ArrayLike | slice | None = None,
) -> np.ndarray:
    """The full distance matrix between two sets of windows, for small inputs and reports.

    Parameters
    ----------
    features : WindowFeatures
    rows, cols : array_like of int or slice, optional
        Window indices; default all ``N`` windows.

    Returns
    -------
    ndarray, shape (n, m), ``features.dtype``
        ``D(rows[i], cols[j])`` (m² · weight). N = 17,000 windows would need 1.2 GB in
        float32: use :func:`find_local_minima` for whole data sets.
    """
    n = features.n_windows
    r = np.arange(n)[_index(slice(None) if rows is None else rows, n, "rows")]
    c = np.arange(n)[_index(slice(None) if cols is None else cols, n, "cols")]
    out = np.empty((r.size, c.size), dtype=features.dtype)
    xz_c, zmx_c, y_c = _col_operands(features, c)
    for lo in range(0, len(r), _MATRIX_ROW_CHUNK):
        xz_r, y_r = _row_operands(features, r[lo : lo + _MATRIX_ROW_CHUNK])
        out[lo : lo + _MATRIX_ROW_CHUNK] = _half_distance(xz_r, y_r, xz_c, zmx_c, y_c)
    out *= 2.0
    return out


def pair_distances(features: WindowFeatures, a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Distances of individual window pairs, in float64, vectorised over pairs.

    The sums are accumulated in float64 (also for float32 features), so the cancellation in
    the closed form costs about 1e-16 of the window norms instead of 1e-7: use it for values
    that are stored (edge costs).

    Parameters
    ----------
    features : WindowFeatures
    a, b : array_like of int, shape (P,)
        Window indices (broadcast against each other).

    Returns
    -------
    ndarray, shape (P,), float64
        ``D(a[i], b[i])`` (m² · weight).
    """
    return _pair_terms(features, *_pair_indices(features, a, b))[0]


def alignment(
    features: WindowFeatures, a: ArrayLike, b: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The transform T that maps window ``b`` onto window ``a`` in world coordinates.

    ``T(p') = (x' cos θ + z' sin θ + x0, y', −x' sin θ + z' cos θ + z0)`` applied to the
    original world positions of window ``b`` minimises ``Σ w ‖p − T(p')‖²`` against window
    ``a``. A positive θ turns +Z towards +X (the heading convention of
    :mod:`motiongraph.core.conventions`).

    Parameters
    ----------
    features : WindowFeatures
    a, b : array_like of int, shape (P,)
        Window indices (broadcast against each other).

    Returns
    -------
    theta : ndarray, shape (P,), float64
        Yaw in radians, in (−π, π]. 0 when either window has no x–z extent (all points on one
        vertical line), where every angle is optimal.
    x0, z0 : ndarray, shape (P,), float64
        Floor translation (m).

    Examples
    --------
    A clip and a copy turned by 0.5 rad and moved by (1, 0, 2) give θ = 0.5, x0 = 1, z0 = 2
    for ``alignment(f, window_in_copy, same_window_in_original)``.
    """
    ai, bi = _pair_indices(features, a, b)
    theta = _pair_terms(features, ai, bi)[1]
    x0, z0 = _translation(features, ai, bi, theta)
    return theta, x0, z0


def sample_pair_distances(
    features: WindowFeatures,
    n: int,
    rng: np.random.Generator | int | None = None,
    diag_band: int = 0,
    return_pairs: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances of ``n`` random window pairs, for choosing a relative threshold.

    Pairs are drawn uniformly (with replacement) from all ordered pairs ``(a, b)`` except
    those of one clip within ``diag_band`` windows of each other (which includes ``a == b``).

    Parameters
    ----------
    features : WindowFeatures
    n : int
        Number of samples.
    rng : numpy.random.Generator or int or None
        Random source or seed.
    diag_band : int
        Same-clip pairs with ``|a − b| ≤ diag_band`` are not drawn, as in
        :func:`find_local_minima`.
    return_pairs : bool
        Also return the window indices.

    Returns
    -------
    d : ndarray, shape (n,), float64
        Distances (m² · weight). ``np.percentile(d, 10)`` is a typical relative threshold.
    a, b : ndarray, shape (n,), int64
        Only with ``return_pairs``.

    Raises
    ------
    ValueError
        If no pair is allowed (e.g. one short clip inside the band).
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    band = _check_band(diag_band)
    gen = np.random.default_rng(rng)
    n_win = features.n_windows
    per_clip = features.clip_window_stops - features.clip_window_starts
    banned = sum(_band_pair_count(int(m), band) for m in per_clip)
    allowed = n_win * n_win - banned
    if allowed <= 0:
        raise ValueError(
            f"no window pair is allowed: {n_win} windows, all within diag_band={band} of the "
            "diagonal of their clip"
        )
    accept = allowed / (n_win * n_win)
    a_out = np.empty(0, dtype=np.int64)
    b_out = np.empty(0, dtype=np.int64)
    while a_out.size < n:
        need = n - a_out.size
        m = int(min(need / accept * 1.2 + 16, 1 << 22))
        a = gen.integers(0, n_win, m)
        b = gen.integers(0, n_win, m)
        ok = ~_in_band(features.window_clip, features.window_start, a, b, band)
        a_out = np.concatenate([a_out, a[ok][:need]])
        b_out = np.concatenate([b_out, b[ok][:need]])
    d = pair_distances(features, a_out, b_out)
    if return_pairs:
        return d, a_out, b_out
    return d


def find_local_minima(
    features: WindowFeatures,
    threshold: float,
    diag_band: int,
    tile: int | tuple[int, int] = (512, 4096),
    stride: int = 1,
    exclude_clip_pairs: ArrayLike | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> np.ndarray:
    """Local minima of the window distance image below a threshold, scanned in tiles.

    ``(a, b)`` is a local minimum if ``D(a, b)`` is ≤ each of its 8 neighbours
    ``(a ± 1, b ± 1)`` that exist. A neighbour exists along an axis only if it is a window of
    the same clip as the centre along that axis: windows of different clips are never
    neighbours, even with adjacent indices, so a clip block's edge is a minimum when it is
    lower than the neighbours it has. Pairs of one clip with ``|a − b| ≤ diag_band`` are not
    reported (``a == b`` never is) but still count as neighbours, so the valley along the
    diagonal does not leave spurious minima on the band's edge.

    The image is never held whole. Tiles are row strips of ``tile[0]`` windows against column
    blocks of ``tile[1]`` windows, each computed with a one-window halo so minima on tile
    borders are found exactly once. ``D`` is symmetric, so only tiles on or above the diagonal
    are computed and each minimum ``(a, b)`` is mirrored to ``(b, a)``: both directions are in
    the result (they are different transitions with the same ``d``). Memory is about
    ``3·(tile[0]+2)·(tile[1]+2)`` values (25 MB at the default tile in float32) plus GEMM
    operands of ``4·L + 4`` values per window (90 MB for N = 18,000 and k·J = 310), on top of
    the features themselves (``3·L`` values per window).

    The minimum test runs on the GEMM values in ``features.dtype``; the reported ``d``,
    ``theta``, ``x0``, ``z0`` are recomputed per pair in float64 (:func:`pair_distances`).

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
        progress bar from the CLI).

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
    band = _check_band(diag_band)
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
    ops = _Operands.build(features, sel)
    clip = features.window_clip if sel is None else features.window_clip[sel]
    start = features.window_start if sel is None else features.window_start[sel]
    a, b = _scan_upper(ops, clip, start, thr, band, tile_rc, excl, progress)
    if sel is not None:
        a, b = _descend(features, sel[a], sel[b])
        swap = a > b
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        keep = ~_in_band(features.window_clip, features.window_start, a, b, band)
        # Several coarse minima often run down into the same fine one.
        _, first = np.unique(a[keep] * n_win + b[keep], return_index=True)
        a, b = a[keep][first], b[keep][first]
    d_up, th_up = _pair_terms(features, a, b)
    if sel is not None:
        # Descent only lowers D, but the coarse test ran in features.dtype: recheck.
        keep = d_up < thr
        a, b, d_up, th_up = a[keep], b[keep], d_up[keep], th_up[keep]

    # Mirror: D and the neighbourhood rules are symmetric, so (b, a) is a minimum too.
    # The optimum for (b, a) is the inverse transform: θ_ba = −θ_ab exactly (atan2 of the
    # negated sine term), which keeps both directions consistent to the last bit.
    x0_up, z0_up = _translation(features, a, b, th_up)
    th_lo = -th_up
    x0_lo, z0_lo = _translation(features, b, a, th_lo)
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


# --------------------------------------------------------------------------------------------
# Internals


@dataclass(frozen=True)
class _Operands:
    """GEMM operands of a set of windows, laid out so each term is one product.

    ``A = xz_r @ xz_c.T`` gives a, ``B = xz_r @ zmx_c.T`` gives b, and
    ``G = yr_r @ yc_c.T`` gives ``h_r + h_c − y·y'`` (norms folded in as two extra columns,
    which costs two columns of GEMM instead of two passes over the tile). Then
    ``D/2 = G − sqrt(A² + B²)``: working with ``D/2`` saves scaling a tile.
    """

    xz: np.ndarray  # (n, 2L) [x, z]
    zmx: np.ndarray  # (n, 2L) [z, −x]
    yr: np.ndarray  # (n, L+2) [−y, h, 1]
    yc: np.ndarray  # (n, L+2) [y, 1, h]

    @classmethod
    def build(cls, f: WindowFeatures, sel: np.ndarray | None) -> _Operands:
        idx = slice(None) if sel is None else sel
        xz, zmx, yc = _col_operands(f, idx)
        return cls(xz, zmx, _y_row_operand(f, idx), yc)


def _row_operands(f: WindowFeatures, idx: np.ndarray | slice) -> tuple[np.ndarray, np.ndarray]:
    return f.xz[idx], _y_row_operand(f, idx)


def _y_row_operand(f: WindowFeatures, idx: np.ndarray | slice) -> np.ndarray:
    y = f.y[idx]
    yr = np.empty((y.shape[0], f.n_points + 2), dtype=f.dtype)
    np.negative(y, out=yr[:, :-2])
    yr[:, -2] = (f.xz_sq[idx] + f.y_sq[idx]) * 0.5
    yr[:, -1] = 1.0
    return yr


def _col_operands(
    f: WindowFeatures, idx: np.ndarray | slice
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xz = f.xz[idx]
    n_pts = f.n_points
    zmx = np.empty_like(xz)
    zmx[:, :n_pts] = xz[:, n_pts:]
    np.negative(xz[:, :n_pts], out=zmx[:, n_pts:])
    half = (f.xz_sq[idx] + f.y_sq[idx]) * 0.5
    yc = np.empty((xz.shape[0], n_pts + 2), dtype=f.dtype)
    yc[:, :-2] = f.y[idx]
    yc[:, -2] = 1.0
    yc[:, -1] = half
    return xz, zmx, yc


def _half_distance(
    xz_r: np.ndarray,
    y_r: np.ndarray,
    xz_c: np.ndarray,
    zmx_c: np.ndarray,
    y_c: np.ndarray,
    out: np.ndarray | None = None,
    buf_a: np.ndarray | None = None,
    buf_b: np.ndarray | None = None,
) -> np.ndarray:
    """``D/2`` for all rows × cols, clamped at 0, optionally into preallocated views."""
    a, b, g = _gemms(xz_r, y_r, xz_c, zmx_c, y_c, out, buf_a, buf_b)
    _combine(a, b, g)
    return g


def _gemms(
    xz_r: np.ndarray,
    y_r: np.ndarray,
    xz_c: np.ndarray,
    zmx_c: np.ndarray,
    y_c: np.ndarray,
    out: np.ndarray | None,
    buf_a: np.ndarray | None,
    buf_b: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The three products: a (cosine term), b (sine term), g = h_r + h_c − y·y'."""
    a = np.matmul(xz_r, xz_c.T, out=buf_a)
    b = np.matmul(xz_r, zmx_c.T, out=buf_b)
    g = np.matmul(y_r, y_c.T, out=out)
    return a, b, g


def _combine(a: np.ndarray, b: np.ndarray, g: np.ndarray) -> None:
    """``g ← max(g − sqrt(a² + b²), 0)`` in place (a and b are overwritten)."""
    # In-place: every extra temporary is another full pass over memory.
    np.multiply(a, a, out=a)
    np.multiply(b, b, out=b)
    a += b
    np.sqrt(a, out=a)
    g -= a
    np.maximum(g, 0.0, out=g)


def _combine_rows(a: np.ndarray, b: np.ndarray, g: np.ndarray, lo: int, hi: int) -> None:
    _combine(a[lo:hi], b[lo:hi], g[lo:hi])


def _scan_upper(
    ops: _Operands,
    clip: np.ndarray,
    start: np.ndarray,
    threshold: float,
    band: int,
    tile: tuple[int, int],
    excl: np.ndarray | None,
    progress: Callable[[int, int], None] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Local minima ``(a, b)`` with ``a < b``, below threshold, outside the band, by tiles."""
    n = clip.size
    dt = ops.xz.dtype
    # The tiles hold D/2; halving is exact in binary floating point.
    thr_half = dt.type(threshold / 2.0) if math.isfinite(threshold) else dt.type(np.inf)
    prev_ok = np.zeros(n, dtype=bool)
    prev_ok[1:] = clip[1:] == clip[:-1]
    next_ok = np.zeros(n, dtype=bool)
    next_ok[:-1] = prev_ok[1:]
    edge = ~(prev_ok & next_ok)

    t_rows, t_cols = min(tile[0], n), min(tile[1], n)
    # Column blocks start at each strip's first row, so only the triangle inside the first
    # block of a strip is computed twice: about N·t_rows/2 extra pairs in all.
    tiles = []
    for i0 in range(0, n, t_rows):
        i1 = min(i0 + t_rows, n)
        for j0 in range(i0, n, t_cols):
            j1 = min(j0 + t_cols, n)
            if not _tile_is_empty(clip, start, i0, i1, j0, j1, band, excl):
                tiles.append((i0, i1, j0, j1))
    ebuf = np.empty((t_rows + 2, t_cols + 2), dtype=dt)
    abuf = np.empty_like(ebuf)
    bbuf = np.empty_like(ebuf)
    eflat = ebuf.reshape(-1)
    width = ebuf.shape[1]
    out_a: list[np.ndarray] = []
    out_b: list[np.ndarray] = []
    n_threads = _elementwise_threads()
    pool = ThreadPoolExecutor(n_threads) if n_threads > 1 else None
    try:
        for done, (i0, i1, j0, j1) in enumerate(tiles, start=1):
            r_lo, r_hi = max(i0 - 1, 0), min(i1 + 1, n)
            c_lo, c_hi = max(j0 - 1, 0), min(j1 + 1, n)
            nr, nc = i1 - i0, j1 - j0
            e = ebuf[: nr + 2, : nc + 2]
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
            a, b, g = _gemms(
                ops.xz[r_lo:r_hi],
                ops.yr[r_lo:r_hi],
                ops.xz[c_lo:c_hi],
                ops.zmx[c_lo:c_hi],
                ops.yc[c_lo:c_hi],
                e[ro : ro + hr, co : co + hc],
                abuf[:hr, :hc],
                bbuf[:hr, :hc],
            )
            row_info = (prev_ok[i0:i1], next_ok[i0:i1], edge[i0:i1])
            col_info = (prev_ok[j0:j1], next_ok[j0:j1], edge[j0:j1])
            combine = partial(_combine_rows, a, b, g)
            minima = partial(_tile_minima, e, eflat, width, thr_half, row_info, col_info)
            if pool is None or nr * nc < _PARALLEL_MIN_CELLS:
                combine(0, hr)
                r, c = minima(0, nr)
            else:
                # numpy releases the GIL in these loops; row blocks of ~1 MB also stay in
                # cache between the passes. The GEMMs are already threaded by BLAS.
                list(pool.map(combine, *_row_blocks(hr)))
                found = list(pool.map(minima, *_row_blocks(nr)))
                r = np.concatenate([x[0] for x in found])
                c = np.concatenate([x[1] for x in found])
            a_idx = r + i0
            b_idx = c + j0
            keep = (a_idx < b_idx) & ~_in_band(clip, start, a_idx, b_idx, band)
            if excl is not None:
                ca, cb = clip[a_idx], clip[b_idx]
                keep &= ~(excl[ca, cb] & excl[cb, ca])
            out_a.append(a_idx[keep])
            out_b.append(b_idx[keep])
            if progress is not None:
                progress(done, len(tiles))
    finally:
        if pool is not None:
            pool.shutdown()
    if not out_a:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    return np.concatenate(out_a), np.concatenate(out_b)


def _elementwise_threads() -> int:
    try:
        return max(1, min(len(os.sched_getaffinity(0)), _MAX_THREADS))
    except AttributeError:  # not on Linux
        return max(1, min(os.cpu_count() or 1, _MAX_THREADS))


def _row_blocks(n_rows: int) -> tuple[list[int], list[int]]:
    los = list(range(0, n_rows, _ROW_BLOCK))
    return los, [min(lo + _ROW_BLOCK, n_rows) for lo in los]


def _tile_minima(
    e: np.ndarray,
    eflat: np.ndarray,
    width: int,
    thr: np.floating,
    row_info: tuple[np.ndarray, np.ndarray, np.ndarray],
    col_info: tuple[np.ndarray, np.ndarray, np.ndarray],
    r0: int,
    r1: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Interior cells in rows ``r0 … r1 − 1`` of a halo-padded tile that are local minima
    below ``thr``, as (row, column) interior indices.

    ``e`` is (nr+2, nc+2) and is a view at offset 0 of the contiguous buffer ``eflat`` whose
    rows are ``width`` long. ``row_info`` / ``col_info`` are (prev exists, next exists, is a
    clip edge) per interior row / column of the tile.
    """
    es = e[r0 : r1 + 2]
    nr, nc = r1 - r0, e.shape[1] - 2
    centre = es[1:-1, 1:-1]
    cand = centre < thr
    n_cand = np.count_nonzero(cand)
    if n_cand == 0:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty
    if n_cand <= _SPARSE_FRACTION * nr * nc:
        r, c = np.divmod(np.flatnonzero(cand), nc)
        r += r0
        ok = _exact_minimum_test(eflat, width, r, c, row_info, col_info)
        return r[ok], c[ok]

    # Dense: 3×3 minimum filter as two separable passes (4 np.minimum instead of 8
    # comparisons). It ignores clip edges, so rows and columns on an edge are redone exactly.
    rmin = np.minimum(es[:-2], es[1:-1])
    np.minimum(rmin, es[2:], out=rmin)
    m3 = np.minimum(rmin[:, :-2], rmin[:, 1:-1])
    np.minimum(m3, rmin[:, 2:], out=m3)
    ok = np.equal(centre, m3)
    ok &= cand
    row_edge = row_info[2][r0:r1]
    edge_r = np.flatnonzero(row_edge)
    edge_c = np.flatnonzero(col_info[2])
    ok[edge_r, :] = False
    ok[:, edge_c] = False
    r, c = np.divmod(np.flatnonzero(ok), nc)
    # Candidates on edge rows, then on edge columns (minus those already on an edge row).
    er, ec = np.nonzero(cand[edge_r, :])
    er = edge_r[er]
    cr, cc = np.nonzero(cand[:, edge_c])
    cc = edge_c[cc]
    not_edge_row = ~row_edge[cr]
    r2 = np.concatenate([er, cr[not_edge_row]]) + r0
    c2 = np.concatenate([ec, cc[not_edge_row]])
    ok2 = _exact_minimum_test(eflat, width, r2, c2, row_info, col_info)
    return np.concatenate([r + r0, r2[ok2]]), np.concatenate([c, c2[ok2]])


def _exact_minimum_test(
    eflat: np.ndarray,
    width: int,
    r: np.ndarray,
    c: np.ndarray,
    row_info: tuple[np.ndarray, np.ndarray, np.ndarray],
    col_info: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> np.ndarray:
    """Minimum test of interior cells (r, c) against the neighbours that exist."""
    base = (r + 1) * width + (c + 1)
    centre = eflat[base]
    ok = np.ones(r.size, dtype=bool)
    row_exists = {-1: row_info[0][r], 0: True, 1: row_info[1][r]}
    col_exists = {-1: col_info[0][c], 0: True, 1: col_info[1][c]}
    for dr, dc in _NEIGHBOUR_OFFSETS:
        exists = row_exists[dr] & col_exists[dc]
        ok &= (centre <= eflat[base + dr * width + dc]) | ~exists
    return ok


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


def _descend(f: WindowFeatures, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steepest descent over full-resolution neighbours to a local minimum, vectorised.

    Each step evaluates the 3×3 neighbourhood of every active pair as batched 3×3 matrix
    products in ``f.dtype`` (the same closed form as the scan), and moves to the lowest
    neighbour if it is strictly lower than the centre. Returns the end points.
    """
    a = a.astype(np.int64, copy=True)
    b = b.astype(np.int64, copy=True)
    active = np.arange(a.size)
    # Each step strictly lowers the centre value, so this ends; the bound guards against a bug.
    for _ in range(f.n_windows + 1):
        if active.size == 0:
            break
        for lo in range(0, active.size, _PAIR_CHUNK):
            chunk = active[lo : lo + _PAIR_CHUNK]
            flat = _neighbourhood(f, a[chunk], b[chunk]).reshape(chunk.size, 9)
            best = np.argmin(flat, axis=1)
            moved = flat[np.arange(chunk.size), best] < flat[:, 4]
            a[chunk[moved]] += best[moved] // 3 - 1
            b[chunk[moved]] += best[moved] % 3 - 1
            active[lo : lo + chunk.size] = np.where(moved, chunk, -1)
        active = active[active >= 0]
    return a, b


def _neighbourhood(f: WindowFeatures, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``D/2`` on the 3×3 neighbourhoods of pairs (a, b), shape (P, 3, 3); +inf where a
    neighbour does not exist (outside the clip of the centre along that axis)."""
    n_pts = f.n_points
    offsets = np.arange(-1, 2)
    rows = np.clip(a[:, None] + offsets, 0, f.n_windows - 1)
    cols = np.clip(b[:, None] + offsets, 0, f.n_windows - 1)
    row_ok = (rows == a[:, None] + offsets) & (f.window_clip[rows] == f.window_clip[a, None])
    col_ok = (cols == b[:, None] + offsets) & (f.window_clip[cols] == f.window_clip[b, None])
    xr, xc = f.xz[rows], f.xz[cols]  # (P, 3, 2L)
    xc_t = xc.transpose(0, 2, 1)
    cos_term = xr @ xc_t
    sin_term = xr[..., :n_pts] @ xc_t[:, n_pts:] - xr[..., n_pts:] @ xc_t[:, :n_pts]
    half = (f.xz_sq + f.y_sq) * 0.5
    e = half[rows][:, :, None] + half[cols][:, None, :] - f.y[rows] @ f.y[cols].transpose(0, 2, 1)
    e -= np.sqrt(cos_term * cos_term + sin_term * sin_term)
    np.maximum(e, 0.0, out=e)
    e[~(row_ok[:, :, None] & col_ok[:, None, :])] = np.inf
    return e


def _pair_indices(f: WindowFeatures, a: ArrayLike, b: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    ai = _index(np.asarray(a), f.n_windows, "a")
    bi = _index(np.asarray(b), f.n_windows, "b")
    return np.broadcast_arrays(ai, bi)


def _pair_terms(f: WindowFeatures, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(D, theta) per pair, float64, any matching shapes of window indices."""
    shape = a.shape
    ai, bi = a.reshape(-1), b.reshape(-1)
    n_pts = f.n_points
    cos_term = np.empty(ai.size)
    sin_term = np.empty(ai.size)
    y_term = np.empty(ai.size)
    f64 = np.float64
    for lo in range(0, ai.size, _PAIR_CHUNK):
        part = slice(lo, lo + _PAIR_CHUNK)
        pa, pb = f.xz[ai[part]], f.xz[bi[part]]
        # einsum with dtype=float64 widens inside its loop: no float64 copies of the gathers.
        cos_term[part] = np.einsum("ij,ij->i", pa, pb, dtype=f64)
        sin_term[part] = np.einsum("ij,ij->i", pa[:, :n_pts], pb[:, n_pts:], dtype=f64) - np.einsum(
            "ij,ij->i", pa[:, n_pts:], pb[:, :n_pts], dtype=f64
        )
        dy = f.y[ai[part]] - f.y[bi[part]]
        y_term[part] = np.einsum("ij,ij->i", dy, dy, dtype=f64)
    d = f.xz_sq[ai] + f.xz_sq[bi] - 2.0 * np.hypot(cos_term, sin_term) + y_term
    np.maximum(d, 0.0, out=d)
    theta = np.arctan2(sin_term, cos_term)
    return d.reshape(shape), theta.reshape(shape)


def _translation(
    f: WindowFeatures, a: np.ndarray, b: np.ndarray, theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(x0, z0) = c_a − R(θ) c_b: T moves b's centroid onto a's."""
    cos, sin = np.cos(theta), np.sin(theta)
    ca, cb = f.centroid[a], f.centroid[b]
    x0 = ca[..., 0] - (cb[..., 0] * cos + cb[..., 1] * sin)
    z0 = ca[..., 1] - (cb[..., 1] * cos - cb[..., 0] * sin)
    return x0, z0


def _in_band(
    clip: np.ndarray, start: np.ndarray, a: np.ndarray, b: np.ndarray, band: int
) -> np.ndarray:
    # Within a clip, consecutive windows start one frame apart, so the start frames measure
    # the distance to the diagonal in windows (also for the coarse subset).
    return (clip[a] == clip[b]) & (np.abs(start[a] - start[b]) <= band)


def _band_pair_count(m: int, band: int) -> int:
    """Ordered pairs (a, b) of m windows with |a − b| ≤ band."""
    h = min(band, m - 1)
    if m <= 0:
        return 0
    return m + 2 * (h * m - h * (h + 1) // 2)


def _row_sq(v: np.ndarray) -> np.ndarray:
    """Squared row norms in float64 without a float64 copy of ``v``."""
    return np.einsum("ij,ij->i", v, v, dtype=np.float64)


def _int_vector(x: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(x)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be integers, got dtype {arr.dtype}")
    return arr.astype(np.int64)


def _weights(weights: ArrayLike | None, k: int, n_joints: int) -> np.ndarray:
    if weights is None:
        return np.ones((k, n_joints))
    w = np.asarray(weights, dtype=np.float64)
    if w.shape == (n_joints,):
        w = np.broadcast_to(w, (k, n_joints)).copy()
    elif w.shape != (k, n_joints):
        raise ValueError(
            f"weights must have shape ({n_joints},) or ({k}, {n_joints}), got {w.shape}"
        )
    else:
        w = w.copy()
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and >= 0")
    if not np.any(w > 0):
        raise ValueError("weights must not be all zero")
    return w


def _index(idx: ArrayLike | slice, n: int, name: str) -> np.ndarray | slice:
    if isinstance(idx, slice):
        return idx
    arr = np.asarray(idx)
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be integer window indices, got dtype {arr.dtype}")
    arr = arr.astype(np.int64, copy=False)
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        raise ValueError(
            f"{name} must be window indices in 0..{n - 1}, got {arr.min()}..{arr.max()}"
        )
    return arr


def _check_band(diag_band: int) -> int:
    if isinstance(diag_band, bool) or not isinstance(diag_band, (int, np.integer)) or diag_band < 0:
        raise ValueError(f"diag_band must be an integer >= 0, got {diag_band!r}")
    return int(diag_band)


def _check_tile(tile: int | tuple[int, int]) -> tuple[int, int]:
    rc = (tile, tile) if isinstance(tile, (int, np.integer)) else tuple(tile)
    if len(rc) != 2 or not all(
        isinstance(t, (int, np.integer)) and not isinstance(t, bool) and t >= 1 for t in rc
    ):
        raise ValueError(f"tile must be an integer >= 1 or a pair of them, got {tile!r}")
    return int(rc[0]), int(rc[1])
