"""The window distance as matrix products, for whole blocks of the distance image.

With the per-window vectors of :class:`~motiongraph.build.windows.WindowFeatures`, the
three inner products of the closed form (:mod:`motiongraph.build.distance`) over a block
of rows × columns are three GEMMs; :func:`combine` then turns them into ``D/2`` in one
in-place element-wise pass. Working with ``D/2`` saves scaling a tile.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motiongraph.build.windows import WindowFeatures


@dataclass(frozen=True)
class Operands:
    """GEMM operands of a set of windows, laid out so each term is one product.

    Build with :meth:`build`; ``n`` is the number of windows selected, ``L`` the points
    per window.

    ``A = xz_r @ xz_c.T`` gives a, ``B = xz_r @ zmx_c.T`` gives b, and
    ``G = yr_r @ yc_c.T`` gives ``h_r + h_c − y·y'`` (norms folded in as two extra columns,
    which costs two columns of GEMM instead of two passes over the tile). Then
    ``D/2 = G − sqrt(A² + B²)``.
    """

    xz: np.ndarray  # (n, 2L) [x, z]
    zmx: np.ndarray  # (n, 2L) [z, −x]
    yr: np.ndarray  # (n, L+2) [−y, h, 1]
    yc: np.ndarray  # (n, L+2) [y, 1, h]

    @classmethod
    def build(cls, f: WindowFeatures, sel: np.ndarray | None) -> Operands:
        """The operands of windows ``sel`` (indices, shape (n,)), or of all when None."""
        idx = slice(None) if sel is None else sel
        xz, zmx, yc = col_operands(f, idx)
        return cls(xz, zmx, _y_row_operand(f, idx), yc)


def row_operands(f: WindowFeatures, idx: np.ndarray | slice) -> tuple[np.ndarray, np.ndarray]:
    """Row-side operands of windows ``idx``: ``xz`` (n, 2L) and ``[−y, h, 1]`` (n, L+2)."""
    return f.xz[idx], _y_row_operand(f, idx)


def _y_row_operand(f: WindowFeatures, idx: np.ndarray | slice) -> np.ndarray:
    y = f.y[idx]
    yr = np.empty((y.shape[0], f.n_points + 2), dtype=f.dtype)
    np.negative(y, out=yr[:, :-2])
    yr[:, -2] = (f.xz_sq[idx] + f.y_sq[idx]) * 0.5
    yr[:, -1] = 1.0
    return yr


def col_operands(
    f: WindowFeatures, idx: np.ndarray | slice
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Column-side operands of windows ``idx``: ``xz`` and ``[z, −x]`` (n, 2L), and
    ``[y, 1, h]`` (n, L+2), where ``h`` is half the window's squared norm."""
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


def half_distance(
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
    a, b, g = gemms(xz_r, y_r, xz_c, zmx_c, y_c, out, buf_a, buf_b)
    combine(a, b, g)
    return g


def gemms(
    xz_r: np.ndarray,
    y_r: np.ndarray,
    xz_c: np.ndarray,
    zmx_c: np.ndarray,
    y_c: np.ndarray,
    out: np.ndarray | None,
    buf_a: np.ndarray | None,
    buf_b: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The three products: a (cosine term), b (sine term, up to its sign, as only ``b²`` is
    used), g = h_r + h_c − y·y'.

    ``a`` and ``−b`` come from one GEMM of the stacked rows ``[xz_r; zmx_r]`` against
    ``xz_c`` (``zmx_r · xz_c = −xz_r · zmx_c``), returned as the two halves of a new
    array: one product of twice the rows runs closer to the GEMM peak than two products
    (10–40 % faster on the scan's 514-row strips with OpenBLAS) and costs only a copy of
    the row side. ``zmx_c``, ``buf_a`` and ``buf_b`` are not used; they remain in the
    signature for the callers of the two-product form.
    """
    n_r, width = xz_r.shape
    n_pts = width // 2
    rows = np.empty((2 * n_r, width), dtype=xz_r.dtype)
    rows[:n_r] = xz_r
    rows[n_r:, :n_pts] = xz_r[:, n_pts:]
    np.negative(xz_r[:, :n_pts], out=rows[n_r:, n_pts:])
    ab = np.matmul(rows, xz_c.T)
    g = np.matmul(y_r, y_c.T, out=out)
    return ab[:n_r], ab[n_r:], g


def combine(a: np.ndarray, b: np.ndarray, g: np.ndarray) -> None:
    """``g ← max(g − sqrt(a² + b²), 0)`` in place (a and b are overwritten)."""
    # In-place: every extra temporary is another full pass over memory.
    np.multiply(a, a, out=a)
    np.multiply(b, b, out=b)
    a += b
    np.sqrt(a, out=a)
    g -= a
    np.maximum(g, 0.0, out=g)
