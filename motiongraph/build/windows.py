"""Windows of ``k`` frames and the per-window vectors that the distance GEMMs consume.

A *window* is ``k`` consecutive frames of one clip; window ``s`` of clip ``c`` covers frames
``s … s+k-1`` and is valid only if all of them lie in the clip. Its point cloud is the world
positions of all ``J`` joints in those frames, each point weighted by ``w[t, j]``.
:func:`window_features` centres each cloud on its weighted x–z centroid and scales it by
``√w``, which is all that the closed form of :mod:`motiongraph.build.distance` needs.

Out of core. At 120 Hz a window holds ``3·k·J = 3,720`` float32 values: 360,000 windows
(50 minutes) are 5.4 GB. Given a ``folder``, :func:`window_features` writes the arrays there
chunk by chunk as ``.npy`` files (plain writes, so no chunk stays resident once written)
and returns features whose arrays are read-only memory maps of those files
(:func:`open_features`). Such features pickle as their folder's path, so a worker process
of the same machine (or of one that mounts the folder) maps the same pages instead of
receiving a copy; :meth:`WindowFeatures.in_memory` makes a copy that pickles by value.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

#: Window pairs (or windows) per chunk in the gather code paths: bounds the temporaries to a
#: few tens of MB for k·J = 310 points.
PAIR_CHUNK = 4096

#: The file that completes a feature folder: written last, so a folder without it is a
#: partial write (a killed build).
FEATURES_META = "features.json"
# The per-window and per-point arrays of a feature folder, one .npy file each.
_ARRAY_FIELDS = (
    "weights", "point_mask", "xz", "y", "y_offset", "xz_sq", "y_sq", "centroid",
    "window_start", "window_clip", "clip_window_starts", "clip_window_stops",
)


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
    folder : Path or None
        The folder whose ``.npy`` files the arrays map (:func:`open_features`), or None
        when they are in memory.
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
    folder: Path | None = None

    def __reduce__(self) -> tuple:
        # Memory-mapped features travel as their folder: a worker maps the same file.
        if self.folder is not None:
            return (open_features, (str(self.folder),))
        state = {f.name: getattr(self, f.name) for f in fields(self)}
        return (_from_state, (state,))

    def in_memory(self) -> WindowFeatures:
        """A copy with every array in memory (pickled by value, e.g. to scatter to the
        workers of a cluster that cannot read :attr:`folder`)."""
        if self.folder is None:
            return self
        arrays = {}
        for name in _ARRAY_FIELDS:
            arr = np.array(getattr(self, name))
            arr.flags.writeable = False
            arrays[name] = arr
        return replace(self, folder=None, **arrays)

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
    folder: str | os.PathLike[str] | None = None,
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
    folder : path-like, optional
        Write the arrays to this folder (created; it must not hold features already)
        chunk by chunk and return them memory-mapped (:func:`open_features`): the
        ``(N, 3L)`` values are never all in memory. The values are the same bits as in
        memory.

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

    sink = _ChunkSink(n_windows, n_points, dt, folder)
    centroid = np.empty((n_windows, 2))
    xz_sq = np.empty(n_windows)
    y_sq = np.empty(n_windows)
    # First pass: the y offset, so that the stored (possibly float32) y is already centred.
    y_sum = np.zeros(n_points)
    for lo in range(0, n_windows, PAIR_CHUNK):
        frames = window_start[lo : lo + PAIR_CHUNK, None] + t_idx
        y_sum += pos[frames, j_idx, 1].sum(axis=0)
    y_offset = sqrt_w * (y_sum / max(n_windows, 1))
    for lo in range(0, n_windows, PAIR_CHUNK):
        hi = min(lo + PAIR_CHUNK, n_windows)
        pts = pos[window_start[lo:hi, None] + t_idx, j_idx]  # (n, L, 3)
        # Zero-weight points are not in pts, so they cannot move the centroid either.
        cen = pts[:, :, [0, 2]].transpose(0, 2, 1) @ w_kept / total_weight  # (n, 2)
        centroid[lo:hi] = cen
        xz, y = sink.chunk(lo, hi)
        xz[:, :n_points] = (pts[:, :, 0] - cen[:, :1]) * sqrt_w
        xz[:, n_points:] = (pts[:, :, 2] - cen[:, 1:]) * sqrt_w
        y[:] = pts[:, :, 1] * sqrt_w - y_offset
        # Norms of the stored (rounded) vectors, so that D(a, a) is 0 up to float64
        # rounding. Each row's sum is the same whatever the chunk (einsum sums per row).
        xz_sq[lo:hi] = _row_sq(xz)
        y_sq[lo:hi] = _row_sq(y)
        sink.done(lo, hi)
    xz, y = sink.close()
    for arr in (xz, y):
        arr.flags.writeable = False
    f = _from_state({
        "k": k,
        "weights": w,
        "point_mask": mask,
        "xz": xz,
        "y": y,
        "y_offset": y_offset,
        "xz_sq": xz_sq,
        "y_sq": y_sq,
        "centroid": centroid,
        "total_weight": total_weight,
        "window_start": window_start,
        "window_clip": window_clip,
        "clip_window_starts": clip_window_starts.astype(np.int64),
        "clip_window_stops": clip_window_stops.astype(np.int64),
    })
    if folder is None:
        return f
    _write_small_arrays(f, Path(folder))
    return open_features(folder)


def open_features(folder: str | os.PathLike[str]) -> WindowFeatures:
    """The features a :func:`window_features` call wrote to ``folder``, memory-mapped.

    Parameters
    ----------
    folder : path-like

    Returns
    -------
    WindowFeatures
        Every array a read-only memory map of its ``.npy`` file; ``folder`` set.

    Raises
    ------
    FileNotFoundError
        The folder holds no complete features (no :data:`FEATURES_META`).
    """
    path = Path(folder)
    meta = json.loads((path / FEATURES_META).read_text(encoding="utf-8"))
    arrays = {name: np.load(path / f"{name}.npy", mmap_mode="r") for name in _ARRAY_FIELDS}
    return WindowFeatures(
        k=int(meta["k"]),
        total_weight=float.fromhex(meta["total_weight"]),
        folder=path.resolve(),
        **arrays,
    )


def features_complete(folder: str | os.PathLike[str]) -> bool:
    """Whether ``folder`` holds features that :func:`window_features` finished writing."""
    return (Path(folder) / FEATURES_META).is_file()


def _from_state(state: dict) -> WindowFeatures:
    for name in _ARRAY_FIELDS:
        state[name].flags.writeable = False
    return WindowFeatures(**state)


class _ChunkSink:
    """Where :func:`window_features` puts ``xz`` and ``y``, chunk by chunk: whole arrays in
    memory, or buffers of one chunk appended to ``.npy`` files in a folder."""

    def __init__(self, n: int, n_points: int, dt: np.dtype, folder) -> None:
        self.folder = None if folder is None else Path(folder)
        self.shapes = {"xz": (n, 2 * n_points), "y": (n, n_points)}
        self.dt = dt
        if self.folder is None:
            self.arrays = {name: np.empty(shape, dtype=dt) for name, shape in self.shapes.items()}
            return
        if features_complete(self.folder):
            raise FileExistsError(f"{self.folder} already holds window features")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.files = {}
        for name, shape in self.shapes.items():
            fh = open(self.folder / f"{name}.npy", "wb")  # closed in close()
            np.lib.format.write_array_header_1_0(fh, {
                "descr": np.lib.format.dtype_to_descr(dt),
                "fortran_order": False,
                "shape": shape,
            })
            self.files[name] = fh
        rows = min(PAIR_CHUNK, n)
        self.arrays = {
            name: np.empty((rows, shape[1]), dtype=dt) for name, shape in self.shapes.items()
        }

    def chunk(self, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        if self.folder is None:
            return self.arrays["xz"][lo:hi], self.arrays["y"][lo:hi]
        return self.arrays["xz"][: hi - lo], self.arrays["y"][: hi - lo]

    def done(self, lo: int, hi: int) -> None:
        if self.folder is not None:
            for name, fh in self.files.items():
                self.arrays[name][: hi - lo].tofile(fh)

    def close(self) -> tuple[np.ndarray, np.ndarray]:
        if self.folder is None:
            return self.arrays["xz"], self.arrays["y"]
        for fh in self.files.values():
            fh.close()
        return tuple(np.load(self.folder / f"{n}.npy", mmap_mode="r") for n in ("xz", "y"))


def _write_small_arrays(f: WindowFeatures, folder: Path) -> None:
    """The arrays other than ``xz`` and ``y``, then :data:`FEATURES_META` last."""
    for name in _ARRAY_FIELDS:
        if name not in ("xz", "y"):
            np.save(folder / f"{name}.npy", getattr(f, name))
    meta = {"k": f.k, "total_weight": float(f.total_weight).hex()}
    tmp = folder / f".{FEATURES_META}.tmp"
    tmp.write_text(json.dumps(meta), encoding="utf-8")
    os.replace(tmp, folder / FEATURES_META)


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
