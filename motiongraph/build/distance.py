"""Windowed point-cloud distance of Kovar, Gleicher and Pighin (2002), computed by GEMM.

Windows and their weighted point clouds are defined in :mod:`motiongraph.build.windows`. The
distance between window ``a`` (cloud ``p``) and window ``b`` (cloud ``p'``) is

    D(a, b) = min over θ, x0, z0 of Σ w ‖p − T(p')‖²        (squared distances, summed)

with ``T(p') = (x' cos θ + z' sin θ + x0, y', −x' sin θ + z' cos θ + z0)``: a yaw about +Y and
a translation on the floor. Units are metres²
times the weight unit. ``T`` maps window ``b`` onto window ``a``.

Closed form. Remove each window's weighted x–z centroid (x̄, z̄) and write x̃ = x − x̄. Then

    a = Σw(x̃ x̃' + z̃ z̃'),   b = Σw(x̃ z̃' − z̃ x̃'),   θ = atan2(b, a),
    D = Σw(x̃² + z̃²) + Σw(x̃'² + z̃'²) − 2·sqrt(a² + b²) + Σw(y − y')²,
    (x0, z0) = (x̄, z̄) − R(θ)(x̄', z̄'),  R(θ)(x, z) = (x cos θ + z sin θ, −x sin θ + z cos θ).

Every term is an inner product of the per-window vectors √w·x̃, √w·z̃ and √w·y, so a block
of the N×N distance image is three matrix products plus per-window norms
(:func:`pair_distance_block`, :mod:`motiongraph.build.gemm`), about 10·k·J flops per pair.

Transitions. Kovar compares the k frames *starting* at A_i with the k frames *ending* at B_j.
Here both are just windows, indexed by their first frame
(:attr:`~motiongraph.build.windows.WindowFeatures.window_start`):
the transition A_i → B_j is the pair (window starting at i, window starting at j − k + 1).
Mapping minima to transitions is left to the caller.

The candidate transitions are local minima of the distance image, found by
:func:`motiongraph.build.minima.find_local_minima`, which scans the image in tiles without
ever holding it whole. This module holds the distance of given pairs, small distance
matrices, and the random pair samples that set a relative threshold.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from motiongraph.build.gemm import col_operands, half_distance, row_operands
from motiongraph.build.windows import PAIR_CHUNK, WindowFeatures

# Rows per chunk in distance_matrix, so that its temporaries stay a small multiple of a chunk.
_MATRIX_ROW_CHUNK = 1024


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
    xz_r, y_r = row_operands(features, r)
    xz_c, zmx_c, y_c = col_operands(features, c)
    half = half_distance(xz_r, y_r, xz_c, zmx_c, y_c)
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
        float32: use :func:`motiongraph.build.minima.find_local_minima` for whole data sets.
    """
    n = features.n_windows
    r = np.arange(n)[_index(slice(None) if rows is None else rows, n, "rows")]
    c = np.arange(n)[_index(slice(None) if cols is None else cols, n, "cols")]
    out = np.empty((r.size, c.size), dtype=features.dtype)
    xz_c, zmx_c, y_c = col_operands(features, c)
    for lo in range(0, len(r), _MATRIX_ROW_CHUNK):
        xz_r, y_r = row_operands(features, r[lo : lo + _MATRIX_ROW_CHUNK])
        out[lo : lo + _MATRIX_ROW_CHUNK] = half_distance(xz_r, y_r, xz_c, zmx_c, y_c)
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
    return pair_terms(features, *_pair_indices(features, a, b))[0]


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
    theta = pair_terms(features, ai, bi)[1]
    x0, z0 = translation(features, ai, bi, theta)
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
        :func:`motiongraph.build.minima.find_local_minima`.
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
    band = check_band(diag_band)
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
        ok = ~in_band(features.window_clip, features.window_start, a, b, band)
        a_out = np.concatenate([a_out, a[ok][:need]])
        b_out = np.concatenate([b_out, b[ok][:need]])
    d = pair_distances(features, a_out, b_out)
    if return_pairs:
        return d, a_out, b_out
    return d


def _pair_indices(
    f: WindowFeatures, a: ArrayLike, b: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    ai = _index(np.asarray(a), f.n_windows, "a")
    bi = _index(np.asarray(b), f.n_windows, "b")
    return np.broadcast_arrays(ai, bi)


def pair_terms(
    f: WindowFeatures, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distance and optimal yaw of window pairs, accumulated in float64.

    Parameters
    ----------
    f : WindowFeatures
    a, b : ndarray of int64, same shape
        Valid window indices (not checked).

    Returns
    -------
    d : ndarray, float64, shape of ``a``
        ``D(a, b)`` (m² · weight), clamped at 0.
    theta : ndarray, float64, shape of ``a``
        Yaw of the transform that maps ``b`` onto ``a`` (rad).
    """
    shape = a.shape
    ai, bi = a.reshape(-1), b.reshape(-1)
    n_pts = f.n_points
    cos_term = np.empty(ai.size)
    sin_term = np.empty(ai.size)
    y_term = np.empty(ai.size)
    f64 = np.float64
    for lo in range(0, ai.size, PAIR_CHUNK):
        part = slice(lo, lo + PAIR_CHUNK)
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


def translation(
    f: WindowFeatures, a: np.ndarray, b: np.ndarray, theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Floor translation ``(x0, z0) = c_a − R(θ) c_b`` (m) of the transform that maps
    window ``b`` onto ``a`` with yaw ``theta``: it moves b's centroid onto a's."""
    cos, sin = np.cos(theta), np.sin(theta)
    ca, cb = f.centroid[a], f.centroid[b]
    x0 = ca[..., 0] - (cb[..., 0] * cos + cb[..., 1] * sin)
    z0 = ca[..., 1] - (cb[..., 1] * cos - cb[..., 0] * sin)
    return x0, z0


def in_band(
    clip: np.ndarray, start: np.ndarray, a: np.ndarray, b: np.ndarray, band: int
) -> np.ndarray:
    """Whether pairs ``(a, b)`` are of one clip and within ``band`` windows of its diagonal.

    Parameters
    ----------
    clip, start : ndarray of int64, shape (N,)
        Clip and start frame of each window.
    a, b : ndarray of int64, same shape
        Window indices.
    band : int
        Half-width of the diagonal band, windows.

    Returns
    -------
    ndarray of bool, shape of ``a``
    """
    # Within a clip, consecutive windows start one frame apart, so the start frames measure
    # the distance to the diagonal in windows (also for the coarse subset).
    return (clip[a] == clip[b]) & (np.abs(start[a] - start[b]) <= band)


def _band_pair_count(m: int, band: int) -> int:
    """Ordered pairs (a, b) of m windows with |a − b| ≤ band."""
    h = min(band, m - 1)
    if m <= 0:
        return 0
    return m + 2 * (h * m - h * (h + 1) // 2)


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


def check_band(diag_band: int) -> int:
    """``diag_band`` as an int; ValueError unless it is an integer >= 0."""
    if isinstance(diag_band, bool) or not isinstance(diag_band, (int, np.integer)) or diag_band < 0:
        raise ValueError(f"diag_band must be an integer >= 0, got {diag_band!r}")
    return int(diag_band)
