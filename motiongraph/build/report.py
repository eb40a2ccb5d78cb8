"""``mgbuild --report``: an image of the build (PNG or JPEG).

Top row: the window distance image with clip names and label boundaries on its axes and
the kept transitions and bridges marked; the histogram of the kept transitions' costs with
the threshold; frames in and kept per label. Bottom row: a few kept transitions, from the
best to the worst, each as the two poses it blends (side view, the destination aligned onto
the source) and their root paths over the window.

matplotlib is imported here only, when a report is asked for.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from motiongraph.build.distance import distance_matrix
from motiongraph.core import planar, quat
from motiongraph.core.atomic import atomic_open
from motiongraph.core.errors import BuildError
from motiongraph.core.graphschema import CLIP

#: Largest distance image drawn (windows per side); bigger sets are subsampled.
MAX_IMAGE = 1200
#: Report file formats by extension (lower case).
REPORT_FORMATS = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg"}
#: At most this many kept transitions are marked on the distance image; with more, the
#: cheapest of each cell of a grid of :data:`MARK_GRID` × :data:`MARK_GRID` cells is.
MAX_MARKS = 400
MARK_GRID = 48
#: Transitions drawn in the bottom row.
SHOWN_TRANSITIONS = 5
#: Clip names written along an axis at most; with more, every n-th.
MAX_CLIP_NAMES = 40


def report_format(path: str | os.PathLike[str]) -> str:
    """The image format of a report path from its extension: ``"png"`` or ``"jpeg"``.

    Raises
    ------
    BuildError
        Any other extension (one line naming the path and the accepted ones).
    """
    ext = Path(path).suffix.lower()
    if ext not in REPORT_FORMATS:
        raise BuildError(
            f"--report {path}: expected a .png or .jpg file, found "
            f"{repr(ext) if ext else 'no extension'}"
        )
    return REPORT_FORMATS[ext]


def write_report(
    path: str | os.PathLike[str], result, clip_pair: Sequence[str] | None = None
) -> None:
    """Plot the build and write the image atomically.

    Parameters
    ----------
    path : path-like
        ``.png`` or ``.jpg`` file to write (:func:`report_format`).
    result : motiongraph.build.pipeline.BuildResult
    clip_pair : (name A, name B), optional
        Show the distance image of these two clips (A's windows as rows); default: the
        whole set (subsampled to at most :data:`MAX_IMAGE` windows a side).

    Raises
    ------
    BuildError
        Another extension, an unknown clip name, or no matplotlib.
    """
    fmt = report_format(path)
    fig = report_figure(result, clip_pair)
    import matplotlib.pyplot as plt

    try:
        with atomic_open(path, "wb") as handle:
            fig.savefig(handle, format=fmt, dpi=80)
    finally:
        plt.close(fig)


def report_figure(result, clip_pair: Sequence[str] | None = None):
    """The report as a matplotlib Figure (Agg backend); see :func:`write_report`.

    Its axes are, in order: the distance image, its colour bar, the cost histogram, the
    frames per label, then one axes per transition shown.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise BuildError("--report needs matplotlib: pip install 'motiongraph[report]'") from None
    kept = kept_transitions(result)
    fig = plt.figure(figsize=(20, 11))
    try:
        grid = fig.add_gridspec(2, SHOWN_TRANSITIONS * 2, height_ratios=[1.55, 1])
        span = SHOWN_TRANSITIONS * 2
        _distance_panel(fig.add_subplot(grid[0, : span // 2]), fig, result, kept, clip_pair)
        _histogram_panel(fig.add_subplot(grid[0, span // 2 : span * 3 // 4]), result, kept)
        _label_panel(fig.add_subplot(grid[0, span * 3 // 4 :]), result)
        for n, t in enumerate(_shown(result, kept)):
            ax = fig.add_subplot(grid[1, 2 * n : 2 * n + 2])
            _transition_panel(ax, result, t, kept)
            if n == 0:
                ax.legend(fontsize=8, loc="upper right")
        fig.tight_layout()
    except BaseException:
        plt.close(fig)
        raise
    return fig


def kept_transitions(result) -> dict[str, np.ndarray]:
    """The transitions that survive pruning.

    Returns
    -------
    dict with
        ``index`` (T_kept,) int64: indices into ``result.search.transitions``, by cost;
        ``bridge`` (T_kept,) bool: kept above the threshold of its labels (a bridge
        between labels).
    """
    graph = result.graph
    search = result.search
    tr = search.transitions
    idx = np.unique(graph.edge_transition[graph.edge_kind != CLIP])
    idx = idx[np.argsort(tr.cost[idx], kind="stable")]
    clips = result.clips
    labels = np.array(clips.clip_labels)
    fc = clips.frame_clip()
    la, lb = labels[fc[tr.src[idx]]], labels[fc[tr.dst[idx]]]
    limit = np.full(idx.size, search.threshold_m)
    for lab, value in search.label_threshold_m.items():
        limit[(la == lab) & (lb == lab)] = value
    return {"index": idx, "bridge": tr.cost[idx] >= limit}


def _window_of_frames(feats, frames: np.ndarray) -> np.ndarray:
    """Window index of windows starting at table frames ``frames`` (all must start one)."""
    return np.searchsorted(feats.window_start, frames)


def _distance_panel(ax, fig, result, kept, clip_pair) -> None:
    clips = result.clips
    feats = result.search.features
    tr = result.search.transitions
    names = list(clips.clip_names)
    if clip_pair:
        for n in clip_pair:
            if n not in names:
                shown = ", ".join(names[:6])
                raise BuildError(f"--report-clips: no clip named '{n}' (clips: {shown}, …)")
        ca, cb = names.index(clip_pair[0]), names.index(clip_pair[1])
        rows = np.arange(feats.clip_window_starts[ca], feats.clip_window_stops[ca])
        cols = np.arange(feats.clip_window_starts[cb], feats.clip_window_stops[cb])
        step = 1
        title = f"window distance, {clip_pair[0]} (rows) × {clip_pair[1]} (columns)"
    else:
        step = max(1, int(np.ceil(feats.n_windows / MAX_IMAGE)))
        rows = cols = np.arange(0, feats.n_windows, step)
        title = ("window distance, all clips"
                 + (f" (every {step}th window)" if step > 1 else ""))
    img = np.sqrt(np.maximum(distance_matrix(feats, rows, cols), 0) / feats.total_weight) * 100
    im = ax.imshow(img, cmap="viridis", origin="upper", interpolation="nearest",
                   vmin=0, vmax=max(float(np.percentile(img, 60)), 1e-6), aspect="auto")
    fig.colorbar(im, ax=ax, label="RMS point distance (cm)", fraction=0.04, pad=0.01)
    _clip_axis(ax, "x", feats, clips, cols, step)
    _clip_axis(ax, "y", feats, clips, rows, step)
    # kept transitions: source window -> row, destination window -> column
    idx, bridge = kept["index"], kept["bridge"]
    a_win = _window_of_frames(feats, tr.src[idx])
    b_win = _window_of_frames(feats, tr.dst[idx])
    r_pos, r_ok = _image_position(a_win, rows, step)
    c_pos, c_ok = _image_position(b_win, cols, step)
    ok = r_ok & c_ok
    plain = ok & ~bridge
    sel = _thin(np.flatnonzero(plain), r_pos, c_pos, img.shape)
    ax.scatter(c_pos[sel], r_pos[sel], s=16, facecolors="none", edgecolors="red",
               linewidths=0.9,
               label=f"kept transitions ({sel.size} shown of {int(plain.sum())})")
    br = np.flatnonzero(ok & bridge)
    if br.size:
        ax.scatter(c_pos[br], r_pos[br], s=30, marker="^", facecolors="none",
                   edgecolors="orange", linewidths=1.0, label=f"bridges ({br.size})")
    ax.set_xlim(-0.5, img.shape[1] - 0.5)
    ax.set_ylim(img.shape[0] - 0.5, -0.5)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.8)
    ax.set_title(title)


def _image_position(win: np.ndarray, shown: np.ndarray, step: int):
    """Image coordinate of windows ``win`` along an axis showing windows ``shown`` (every
    ``step``-th window from ``shown[0]``), and whether they fall inside it."""
    pos = (win - shown[0]) / step
    inside = (win >= shown[0]) & (win <= shown[-1] + step - 1)
    return pos, inside


def _thin(sel: np.ndarray, r: np.ndarray, c: np.ndarray, shape) -> np.ndarray:
    """At most about :data:`MAX_MARKS` of the marks ``sel`` (already in cost order): the
    first (cheapest) of each cell of a coarse grid."""
    if sel.size <= MAX_MARKS:
        return sel
    cell = (np.floor(r[sel] / shape[0] * MARK_GRID).astype(np.int64) * MARK_GRID
            + np.floor(c[sel] / shape[1] * MARK_GRID).astype(np.int64))
    _, first = np.unique(cell, return_index=True)
    return sel[np.sort(first)]


def _frame_labels(clips) -> tuple[list[str], np.ndarray]:
    """Label names and the (F,) label code of every frame."""
    return list(clips.label_names), np.asarray(clips.frame_labels, dtype=np.int64)


def _clip_axis(ax, axis: str, feats, clips, shown: np.ndarray, step: int) -> None:
    """Clip names at the middle of each clip's windows, thin lines at clip boundaries,
    white lines and label names where the label changes."""
    win_clip = feats.window_clip[shown]
    change = np.flatnonzero(np.diff(win_clip)) + 1
    bounds = np.concatenate([[0], change, [shown.size]])
    mids = (bounds[:-1] + bounds[1:] - 1) / 2
    clip_ids = win_clip[bounds[:-1]]
    every = max(1, int(np.ceil(len(mids) / MAX_CLIP_NAMES)))
    ticks = mids[::every]
    labels = [clips.clip_names[c] for c in clip_ids[::every]]
    line = ax.axvline if axis == "x" else ax.axhline
    for b in change:
        line(b - 0.5, color="black", linewidth=0.3, alpha=0.5)
    names, frame_label = _frame_labels(clips)
    lab = frame_label[feats.window_start[shown]]
    lab_change = np.flatnonzero(np.diff(lab)) + 1
    for b in lab_change:
        line(b - 0.5, color="white", linewidth=1.4)
    lab_bounds = np.concatenate([[0], lab_change, [shown.size]])
    size = 7 if len(ticks) <= 20 else 5
    if axis == "x":
        ax.set_xticks(ticks, labels, rotation=90, fontsize=size)
        ax.set_xlabel("destination clip (window ending the blend)")
    else:
        ax.set_yticks(ticks, labels, fontsize=size)
        ax.set_ylabel("source clip (window starting the blend)")
    if len(names) > 1:
        sec = ax.secondary_xaxis("top") if axis == "x" else ax.secondary_yaxis("right")
        lmids = (lab_bounds[:-1] + lab_bounds[1:] - 1) / 2
        text = [names[lab[b]] for b in lab_bounds[:-1]]
        if axis == "x":
            sec.set_xticks(lmids, text, fontsize=8)
        else:
            sec.set_yticks(lmids, text, fontsize=8, rotation=90, va="center")


def _histogram_panel(ax, result, kept) -> None:
    tr = result.search.transitions
    cost = tr.cost * 100
    found = np.zeros(len(tr), dtype=bool)
    found[kept["index"]] = True
    top = max(float(cost.max()) if cost.size else 1.0, result.search.threshold_m * 100) * 1.05
    bins = np.linspace(0, top, 61)
    ax.hist([cost[kept["index"]], cost[~found]], bins=bins, stacked=True,
            color=["tab:blue", "lightgray"], label=["kept", "pruned away"])
    thr = result.search.threshold_m * 100
    ax.axvline(thr, color="k", linestyle="--", label=f"threshold {thr:.1f} cm")
    for lab, value in result.search.label_threshold_m.items():
        if abs(value * 100 - thr) > 0.05:
            ax.axvline(value * 100, color="tab:purple", linestyle=":", linewidth=1)
            ax.text(value * 100, ax.get_ylim()[1] * 0.95, f" {lab}", color="tab:purple",
                    fontsize=7, rotation=90, va="top")
    n_br = int(kept["bridge"].sum())
    ax.set_xlabel("transition cost (cm RMS)")
    ax.set_ylabel("transitions")
    extra = f", {n_br} of them bridges" if n_br else ""
    ax.set_title(f"{len(kept['index'])} transitions kept{extra} ({len(tr)} found)")
    ax.legend(fontsize=8)


def _label_panel(ax, result) -> None:
    labs = result.stats["labels"]
    names_l = list(labs)
    total = [labs[n]["frames"] for n in names_l]
    kept = [labs[n]["frames_kept"] for n in names_l]
    x = np.arange(len(names_l))
    ax.bar(x - 0.2, total, 0.4, label="frames in")
    ax.bar(x + 0.2, kept, 0.4, label="frames kept (strongly connected)")
    ax.set_xticks(x, names_l, rotation=30 if len(names_l) > 5 else 0)
    s = result.stats
    ax.set_title(f"frames kept per label: {s['frames_kept']}/{s['frames']} "
                 f"({100 * s['frames_kept'] / max(s['frames'], 1):.0f} %)")
    ax.legend(fontsize=8)


def _shown(result, kept) -> list[int]:
    """Up to :data:`SHOWN_TRANSITIONS` positions in ``kept`` evenly spread by cost (the
    best, the worst and between), the worst bridge last if there is one."""
    plain = np.flatnonzero(~kept["bridge"])
    bridges = np.flatnonzero(kept["bridge"])
    n_plain = SHOWN_TRANSITIONS - (1 if bridges.size else 0)
    out = []
    if plain.size:
        picks = np.unique(np.round(np.linspace(0, plain.size - 1, n_plain)).astype(np.int64))
        out = [int(plain[p]) for p in picks]
    if bridges.size:
        out.append(int(bridges[-1]))
    return out


def _transition_panel(ax, result, position: int, kept) -> None:
    """The two poses a transition blends, in the middle of its window, side view in the
    source's facing direction; root paths of both windows below."""
    clips = result.clips
    tr = result.search.transitions
    k = result.search.window
    t = int(kept["index"][position])
    a0, b0 = int(tr.src[t]), int(tr.dst[t])
    pa = clips.positions[a0 : a0 + k]
    pb = planar.apply(tr.align[t], clips.positions[b0 : b0 + k])
    mid = k // 2
    heading = float(quat.yaw(clips.rotations[a0 + mid, 0]))
    fwd = np.array([np.sin(heading), np.cos(heading)])  # heading 0 faces +Z
    origin = clips.root_positions[a0 + mid]

    def side(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = (p[..., 0] - origin[0]) * fwd[0] + (p[..., 2] - origin[2]) * fwd[1]
        return u, p[..., 1]

    parents = clips.skeleton.parents
    for pose, colour, name in ((pa, "tab:blue", "from"), (pb, "tab:red", "to")):
        u, v = side(pose[mid])
        for j in range(1, len(parents)):
            ax.plot([u[j], u[parents[j]]], [v[j], v[parents[j]]], color=colour, linewidth=1.4,
                    label=name if j == 1 else None)
        ur, vr = side(pose[:, 0])
        ax.plot(ur, np.zeros_like(vr) + 0.02, color=colour, linewidth=0.8, alpha=0.6)
    ax.set_aspect("equal")
    ax.set_xlim(-1.1, 1.1)
    ax.set_ylim(-0.05, 2.0)
    ax.set_xticks([])
    ax.set_yticks([])
    fc = clips.frame_clip()
    ca, cb = int(fc[a0]), int(fc[b0])
    # the blend leaves A at its window's first frame and arrives after B's last one
    ta = (a0 - int(clips.starts[ca])) / clips.fps
    tb = (b0 + k - int(clips.starts[cb])) / clips.fps
    kind = "bridge, " if kept["bridge"][position] else ""
    ax.set_title(f"{clips.clip_names[ca]} at {ta:.2f} s → {clips.clip_names[cb]} at "
                 f"{tb:.2f} s\n{kind}{tr.cost[t] * 100:.1f} cm RMS (poses mid-blend)",
                 fontsize=9)
