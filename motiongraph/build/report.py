"""``mgbuild --report``: a PNG of the distance image, transition costs and connectivity.

matplotlib is imported here only, when a report is asked for.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from motiongraph.build.distance import distance_matrix
from motiongraph.core.atomic import atomic_open
from motiongraph.core.errors import BuildError

#: Largest distance image drawn (windows per side); bigger sets are subsampled.
MAX_IMAGE = 1200


def write_report(
    path: str | os.PathLike[str], result, clip_pair: Sequence[str] | None = None
) -> None:
    """Plot the build: distance image with transitions, cost histogram, label connectivity.

    Parameters
    ----------
    path : path-like
        PNG to write (atomically).
    result : motiongraph.build.pipeline.BuildResult
    clip_pair : (name A, name B), optional
        Show the distance image of these two clips; default: the whole set (subsampled).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise BuildError("--report needs matplotlib: pip install 'motiongraph[report]'") from None
    clips = result.clips
    feats = result.search.features
    tr = result.search.transitions
    wt = feats.total_weight
    names = list(clips.clip_names)
    if clip_pair:
        for n in clip_pair:
            if n not in names:
                shown = ", ".join(names[:6])
                raise BuildError(f"--report-clips: no clip named '{n}' (clips: {shown}, …)")
        ca, cb = names.index(clip_pair[0]), names.index(clip_pair[1])
        rows = np.arange(feats.clip_window_starts[ca], feats.clip_window_stops[ca])
        cols = np.arange(feats.clip_window_starts[cb], feats.clip_window_stops[cb])
        title = f"distance {clip_pair[0]} (rows) × {clip_pair[1]} (columns)"
    else:
        step = max(1, int(np.ceil(feats.n_windows / MAX_IMAGE)))
        rows = cols = np.arange(0, feats.n_windows, step)
        title = f"distance, all clips (every {step} windows)"
    d = distance_matrix(feats, rows, cols)
    img = np.sqrt(np.maximum(d, 0) / wt) * 100  # cm RMS
    fig, axes = plt.subplots(1, 3, figsize=(18, 6), gridspec_kw={"width_ratios": [1.3, 1, 1]})
    ax = axes[0]
    im = ax.imshow(img, cmap="viridis", origin="upper", interpolation="nearest",
                   vmax=np.percentile(img, 60))
    fig.colorbar(im, ax=ax, label="RMS point distance (cm)")
    # transitions: source window index -> row, destination window -> column
    start_to_win = {int(s): i for i, s in enumerate(feats.window_start)}
    a_win = np.array([start_to_win.get(int(s), -1) for s in tr.src])
    b_win = np.array([start_to_win.get(int(s), -1) for s in tr.dst])
    r_pos = np.searchsorted(rows, a_win)
    c_pos = np.searchsorted(cols, b_win)
    ok = (r_pos < len(rows)) & (c_pos < len(cols))
    if len(rows) > 1 and len(cols) > 1:
        step_r = rows[1] - rows[0]
        step_c = cols[1] - cols[0]
        ok &= (a_win >= rows[0]) & (a_win <= rows[-1] + step_r - 1)
        ok &= (b_win >= cols[0]) & (b_win <= cols[-1] + step_c - 1)
        ax.scatter((b_win[ok] - cols[0]) / step_c, (a_win[ok] - rows[0]) / step_r, s=4,
                   c="red", marker="x", linewidths=0.6, label="transitions")
        ax.legend(loc="lower right")
    ax.set_title(title)
    ax.set_xlabel("destination window")
    ax.set_ylabel("source window")
    ax = axes[1]
    ax.hist(tr.cost * 100, bins=60, color="tab:blue")
    ax.axvline(result.search.threshold_m * 100, color="k", linestyle="--", label="threshold")
    ax.set_xlabel("transition cost (cm RMS)")
    ax.set_ylabel("transitions")
    ax.set_title(f"{len(tr)} transitions found")
    ax.legend()
    ax = axes[2]
    labs = result.stats["labels"]
    names_l = list(labs)
    total = [labs[n]["frames"] for n in names_l]
    kept = [labs[n]["frames_kept"] for n in names_l]
    x = np.arange(len(names_l))
    ax.bar(x - 0.2, total, 0.4, label="frames in")
    ax.bar(x + 0.2, kept, 0.4, label="frames kept (strongly connected)")
    ax.set_xticks(x, names_l)
    ax.set_title("per-label connectivity")
    ax.legend()
    fig.tight_layout()
    with atomic_open(path, "wb") as handle:
        fig.savefig(handle, format="png", dpi=80)
    plt.close(fig)
