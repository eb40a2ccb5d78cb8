"""Transition decisions that do not depend on the floating-point summation order.

The tile scan of :mod:`motiongraph.build.minima` computes ``E ≈ D/2`` by GEMM in the
features' dtype (float32 by default). How a BLAS library splits and orders those sums
depends on its thread count, so the last bits of ``E`` do too, and a pair that lies near the
threshold, or a centre that nearly ties with a neighbour, could be decided either way. Every
decision is therefore defined on a *reference* value ``R`` (:func:`reference_half_distance`):
``D/2`` recomputed in float64 by a fixed-order sum that depends only on the two windows.
The GEMM value decides alone only where an error bound (:func:`gemm_error_factor`) proves
that ``R`` falls on the same side; everything within that margin is recomputed.

Error bound. Write ``H = h_a + h_b`` with ``h = (Σw(x̃²+z̃²) + Σw y²)/2`` the half squared
norm of a window, and split it as ``H = X + Y`` with ``X = (‖xz_a‖² + ‖xz_b‖²)/2`` and
``Y = (‖y_a‖² + ‖y_b‖²)/2``; ``u`` is the unit roundoff of the GEMM dtype and
``γ_n = n·u/(1 − n·u)``. A dot product of length ``n`` in floating point, summed in *any*
order (blocked, threaded, with or without FMA), is within ``γ_n·Σ|x_i y_i|`` of the exact
value (Higham, *Accuracy and Stability of Numerical Algorithms*, §3.1); this holds for every
conventional GEMM (OpenBLAS, MKL, BLIS), which forms each entry as such a dot product. By
Cauchy–Schwarz and ``2√(st) ≤ s + t``:

- ``A`` and ``B`` (length ``2L``): ``Σ|x_i y_i| ≤ ‖xz_a‖·‖xz_b‖ ≤ X``, so each is within
  ``γ_{2L}·X``, and ``√(A² + B²)`` (itself ``≤ X``) within ``√2·γ_{2L}·X`` (triangle
  inequality in the plane); its float evaluation (two squares, a sum, a square root) adds a
  relative ``2u + u²``.
- ``G = h_a + h_b − y·y'`` (length ``L + 2``): ``Σ|terms| ≤ ‖y_a‖·‖y_b‖ + H ≤ Y + H`` (the
  two ``h`` columns rounded to the dtype add ``u·H`` to the terms and ``u·H`` to ``G``), so
  ``G`` is within ``γ_{L+2}·(Y + (1 + u)·H) + u·H``.
- ``G − √(A² + B²)``: ``|G| + √(A² + B²) ≤ H + Y + X = 2H`` (plus the errors above, far
  below ``H``), so the subtraction adds at most ``3u·H``; the clamp at 0 is 1-Lipschitz and
  adds nothing.

The ``X`` and ``Y`` terms add up to ``c_X·X + c_Y·Y ≤ max(c_X, c_Y)·H`` because
``X + Y = H``: a window's norm is spent either on its floor extent or on its heights, not
twice. The float64 reference has the same structure with ``u = 2⁻⁵³`` (the products of
float32 operands are exact in float64), which :func:`gemm_error_factor` covers by
``16·γ_{2L+2}(2⁻⁵³)·H``. Underflow adds at most half the smallest subnormal per operation,
which the absolute term covers. So ``|E − R| ≤ κ·H + τ`` with ``κ``, ``τ`` from
:func:`gemm_error_factor`, and a comparison of two GEMM values ``E_p`` and ``E_q`` is
certain when they differ by more than ``δ_p + δ_q``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from motiongraph.build.windows import PAIR_CHUNK, WindowFeatures

# The margin itself is computed in float64 from float64 norms: its own relative rounding is
# below 1e-15, far inside this factor.
_MARGIN_SAFETY = 1.0 + 1e-6


def gemm_error_factor(n_points: int, dtype: np.dtype | type) -> tuple[float, float]:
    """Bound on the GEMM error of one cell of the ``D/2`` tile against the reference.

    Parameters
    ----------
    n_points : int
        Points per window, ``L`` (the GEMMs have inner lengths ``2L`` and ``L + 2``).
    dtype : float32 or float64
        Type of the GEMM operands.

    Returns
    -------
    kappa : float
        Relative factor: ``|E − R| ≤ kappa·(h_a + h_b) + tau`` (see the module docstring).
    tau : float
        Absolute term for underflow (m² · weight).
    """
    u = float(np.finfo(dtype).eps) / 2.0
    u64 = 2.0**-53

    def gamma(n: int, unit: float) -> float:
        nu = n * unit
        if nu >= 0.5:
            raise ValueError(f"{n} points per window are too many for a {dtype} error bound")
        return nu / (1.0 - nu)

    g_xz = gamma(2 * n_points, u)
    g_y = gamma(n_points + 2, u)
    root = math.sqrt(2.0) * g_xz
    c_x = root + (2.0 * u + u * u) * (1.0 + root)  # √(A² + B²) and its evaluation, per X
    c_y = g_y  # the y·y' products of G, per Y
    kappa = (
        max(c_x, c_y)  # X + Y = H
        + (1.0 + u) * g_y + u  # the h columns of G, in its GEMM and rounded to the dtype
        + 3.0 * u  # the subtraction G − √(A² + B²)
        + 16.0 * gamma(2 * n_points + 2, u64)  # the float64 reference's own rounding
    )
    tiny = float(np.finfo(dtype).smallest_subnormal)
    tau = (8 * n_points + 16) * tiny
    return kappa * _MARGIN_SAFETY, tau * _MARGIN_SAFETY


def half_norms(f: WindowFeatures) -> np.ndarray:
    """``h = (Σw(x̃² + z̃²) + Σw y²)/2`` per window, shape (N,), float64 (m² · weight)."""
    return (f.xz_sq + f.y_sq) * 0.5


def reference_half_distance(f: WindowFeatures, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``D(a, b)/2`` in float64 by a fixed summation order, clamped at 0.

    Every sum is a row reduction of a contiguous float64 array, which numpy sums pairwise
    within the row alone, so the value of a pair depends only on its two windows: not on
    threads, on the other pairs of the call, or on the pair's position among them.

    Parameters
    ----------
    f : WindowFeatures
    a, b : ndarray of int64, shape (P,)
        Valid window indices (not checked).

    Returns
    -------
    ndarray, shape (P,), float64
        ``h_a + h_b − y·y' − √(A² + B²)``, clamped at 0 (m² · weight).
    """
    a = np.asarray(a, dtype=np.int64).reshape(-1)
    b = np.asarray(b, dtype=np.int64).reshape(-1)
    n_pts = f.n_points
    out = np.empty(a.size)
    f64 = np.float64
    for lo in range(0, a.size, PAIR_CHUNK):
        ia, ib = a[lo : lo + PAIR_CHUNK], b[lo : lo + PAIR_CHUNK]
        xa, xb = f.xz[ia], f.xz[ib]
        # Products formed in float64 (exact for float32 operands) into contiguous rows.
        cos_term = np.add.reduce(np.multiply(xa, xb, dtype=f64), axis=1)
        sin_term = np.add.reduce(
            np.multiply(xa[:, :n_pts], xb[:, n_pts:], dtype=f64), axis=1
        ) - np.add.reduce(np.multiply(xa[:, n_pts:], xb[:, :n_pts], dtype=f64), axis=1)
        yy = np.add.reduce(np.multiply(f.y[ia], f.y[ib], dtype=f64), axis=1)
        h_a = (f.xz_sq[ia] + f.y_sq[ia]) * 0.5
        h_b = (f.xz_sq[ib] + f.y_sq[ib]) * 0.5
        out[lo : lo + ia.size] = h_a + h_b - yy - np.hypot(cos_term, sin_term)
    np.maximum(out, 0.0, out=out)
    return out


def certify_minima(
    centre: np.ndarray,
    neighbours: np.ndarray,
    exists: np.ndarray,
    delta: np.ndarray,
    threshold_half: float,
    rows: np.ndarray,
    cols: np.ndarray,
    offsets: tuple[tuple[int, int], ...],
    reference: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    """Which candidate cells are local minima below the threshold, decided on ``R``.

    A cell is kept iff ``R(centre) < threshold_half`` and ``R(centre) ≤ R(n)`` for every
    existing neighbour ``n``. Each test is settled by the GEMM values when they are further
    apart than the error bounds, and otherwise by recomputing ``R``.

    Parameters
    ----------
    centre : ndarray, shape (P,), float64
        GEMM value ``E`` of each candidate (m² · weight, ``D/2``).
    neighbours : ndarray, shape (P, 8), float64
        GEMM values of the 8 neighbours, in the order of ``offsets``.
    exists : ndarray, shape (P, 8), bool
        Which neighbours exist (same clip along each axis, inside the matrix).
    delta : ndarray, shape (P,), float64
        Error bound of the centre and of each of its neighbours (m² · weight).
    threshold_half : float
        Half the distance threshold (m² · weight).
    rows, cols : ndarray of int64, shape (P,)
        Indices of the centres, passed with the neighbours' indices to ``reference``.
    offsets : tuple of (int, int)
        The 8 neighbour offsets (row, column).
    reference : callable(rows, cols) -> ndarray
        ``R`` of pairs (float64), e.g. :func:`reference_half_distance` bound to features.

    Returns
    -------
    ndarray of bool, shape (P,)
    """
    margin = 2.0 * delta[:, None]
    lower = exists & (neighbours < centre[:, None] - margin)  # surely R(n) < R(c)
    unsure = exists & ~lower & ~(neighbours > centre[:, None] + margin)
    below = centre < threshold_half - delta
    above = centre >= threshold_half + delta
    alive = ~(lower.any(axis=1) | above)
    ok = alive & below & ~unsure.any(axis=1)
    check = np.flatnonzero(alive & ~ok)
    if check.size == 0:
        return ok
    # R of every checked centre first: most checks sit in a cluster of near-equal cells
    # that are checked together, so one centre's R often settles its neighbour's test too.
    c_rows, c_cols = rows[check], cols[check]
    r_centre = reference(c_rows, c_cols)
    good = r_centre < threshold_half
    pr, pn = np.nonzero(unsure[check])
    d_r = np.array([o[0] for o in offsets], dtype=np.int64)
    d_c = np.array([o[1] for o in offsets], dtype=np.int64)
    width = int(c_cols.max()) + 2  # neighbours are at most one column further
    keys = c_rows * width + c_cols
    n_keys = (c_rows[pr] + d_r[pn]) * width + (c_cols[pr] + d_c[pn])
    order = np.argsort(keys)
    at = np.minimum(np.searchsorted(keys, n_keys, sorter=order), keys.size - 1)
    known = keys[order[at]] == n_keys
    r_known = r_centre[order[at[known]]]
    good[pr[known][r_centre[pr[known]] > r_known]] = False
    # Then R of the other unsure neighbours, only of the centres still standing.
    need = ~known & good[pr]
    if np.any(need):
        uniq, inverse = np.unique(n_keys[need], return_inverse=True)
        r_other = reference(uniq // width, uniq % width)[inverse.reshape(-1)]
        centre_of = pr[need]
        good[centre_of[r_centre[centre_of] > r_other]] = False
    ok[check] = good
    return ok
