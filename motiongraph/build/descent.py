"""Coarse to fine: steepest descent from coarse-scan minima to full-resolution minima.

A scan of every ``stride``-th window (:func:`motiongraph.build.minima.find_local_minima`
with ``stride > 1``) finds minima of a subsampled image; :func:`descend` walks each of them
downhill over the full-resolution image until no neighbour is lower.
"""

from __future__ import annotations

import numpy as np

from motiongraph.build.decisions import reference_half_distance
from motiongraph.build.windows import PAIR_CHUNK, WindowFeatures


def descend(f: WindowFeatures, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steepest descent over full-resolution neighbours to a local minimum, vectorised.

    Parameters
    ----------
    f : WindowFeatures
    a, b : ndarray of int, shape (P,)
        Start pairs (window indices), e.g. minima of a coarse scan.

    Returns
    -------
    a, b : ndarray of int64, shape (P,)
        End pairs: local minima of the reference ``D/2`` over the pairs' own clips.

    Notes
    -----
    Each step evaluates the 3×3 neighbourhood of every active pair with the float64
    reference (:func:`motiongraph.build.decisions.reference_half_distance`), so the path
    does not depend on BLAS, and moves to the lowest neighbour (the first in row-major order
    on a tie) if it is strictly lower than the centre.
    """
    a = a.astype(np.int64, copy=True)
    b = b.astype(np.int64, copy=True)
    active = np.arange(a.size)
    # Each step strictly lowers the centre value, so this ends; the bound guards against a bug.
    for _ in range(f.n_windows + 1):
        if active.size == 0:
            break
        for lo in range(0, active.size, PAIR_CHUNK):
            chunk = active[lo : lo + PAIR_CHUNK]
            flat = _neighbourhood(f, a[chunk], b[chunk]).reshape(chunk.size, 9)
            best = np.argmin(flat, axis=1)
            moved = flat[np.arange(chunk.size), best] < flat[:, 4]
            a[chunk[moved]] += best[moved] // 3 - 1
            b[chunk[moved]] += best[moved] % 3 - 1
            active[lo : lo + chunk.size] = np.where(moved, chunk, -1)
        active = active[active >= 0]
    return a, b


def _neighbourhood(f: WindowFeatures, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Reference ``D/2`` on the 3×3 neighbourhoods of pairs (a, b), shape (P, 3, 3); +inf
    where a neighbour does not exist (outside the clip of the centre along that axis)."""
    offsets = np.arange(-1, 2)
    rows = np.clip(a[:, None] + offsets, 0, f.n_windows - 1)
    cols = np.clip(b[:, None] + offsets, 0, f.n_windows - 1)
    row_ok = (rows == a[:, None] + offsets) & (f.window_clip[rows] == f.window_clip[a, None])
    col_ok = (cols == b[:, None] + offsets) & (f.window_clip[cols] == f.window_clip[b, None])
    ok = row_ok[:, :, None] & col_ok[:, None, :]
    rr = np.broadcast_to(rows[:, :, None], ok.shape)
    cc = np.broadcast_to(cols[:, None, :], ok.shape)
    e = np.full(ok.shape, np.inf)
    e[ok] = reference_half_distance(f, rr[ok], cc[ok])
    return e
