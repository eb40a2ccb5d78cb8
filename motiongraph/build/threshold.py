"""The default transition threshold: from each window's best match, within physical bounds.

A transition A_i → B_j is kept when the RMS point distance of its aligned windows,
``sqrt(D / W)`` in metres (:mod:`motiongraph.build.transitions`), is under the threshold.
A percentile of *random* window pairs depends on what the set holds: on a few clips of one
motion every pair is alike and the 2nd percentile is too strict; on a set of unlike motions
(boxing, dance, everyday actions) most pairs are unlike and the 2nd percentile lets unlike
motions join. What a transition needs is that the window it leaves from has a good match
somewhere, so the rule looks at each window's *best match*:

1. :func:`sample_best_matches`: for (a deterministic sample of) the windows, the distance to
   the closest window allowed as a transition (another clip, or the same clip outside the
   diagonal band);
2. :func:`choose_threshold`: a percentile of those distances, clamped to a physical range
   (:class:`ThresholdRule`: by default the 75th percentile, within 4 to 8 cm RMS): three
   windows in four have a match that good somewhere. The bounds are what looks right: at
   4 cm and under, a blend of 1/3 s is not seen, so asking for better only throws good
   transitions away (two walks of one subject match within 1.5 cm); above 8 cm limbs
   swing visibly during the blend and the joins are between unlike motions, whatever the
   data (benchmarks/bench_threshold.py; subject 14 at 10.6 cm).

Labels, when given, get their own threshold by the same rule over their own windows, so a
motion that never repeats closely (running) is not held to walking's standard, yet never
beyond the physical cap.

A clip whose closest window in the other clips is above the cap has no transition under
any threshold the rule can choose, and pruning drops it unless it is the only data of a
label (:mod:`motiongraph.build.bridges` joins such labels). That is the rule working: of
three bundled jogs of subject 16, 16_45 (4.0 m/s, the others 2.7 m/s) is 11.4 cm from the
other two at its closest, so 16_35 and 16_36 are kept and it is not, at any threshold up
to 11.4 cm (benchmarks/bench_threshold.py, set "16 three jogs").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from motiongraph.build.decisions import gemm_error_factor, half_norms, reference_half_distance
from motiongraph.build.distance import check_band, pair_distance_block
from motiongraph.build.windows import WindowFeatures

#: Windows sampled for their best match (all of them in sets with fewer windows).
BEST_MATCH_SAMPLES = 2000
# Rows × columns per block of the best-match scan: 256 × 8192 float64 values are 16 MB, and
# the block's column operands 8192·5L float32 values (50 MB at k·J = 310).
_ROW_BLOCK = 256
_COL_BLOCK = 8192


@dataclass(frozen=True)
class ThresholdRule:
    """The default threshold rule.

    Attributes
    ----------
    percentile : float
        Percentile (0–100) of the windows' best-match distances, for the threshold of
        transitions between labels (and of unlabelled sets).
    label_percentile : float
        The same within one label, over that label's own windows: its motions are of one
        kind, so a larger share of their best matches makes seamless transitions.
    floor_m : float
        Lowest threshold, metres RMS: transitions this close always look seamless, so the
        threshold never asks for better (it would only throw good transitions away).
    cap_m : float
        Highest threshold, metres RMS: above it a transition is visible whatever the data.
    min_label_windows : int
        A label with fewer sampled windows takes the global threshold.
    """

    percentile: float = 75.0
    floor_m: float = 0.04
    cap_m: float = 0.08
    min_label_windows: int = 20
    label_percentile: float = 90.0

    def describe(self) -> str:
        """One line, for reports: ``"p75 of best matches, within 4–8 cm"``."""
        return (f"p{self.percentile:g} of best matches, within "
                f"{self.floor_m * 100:g}–{self.cap_m * 100:g} cm")


@dataclass(frozen=True)
class ThresholdChoice:
    """What :func:`choose_threshold` decided.

    Attributes
    ----------
    threshold_m : float
        Global threshold, metres RMS.
    label_threshold_m : dict of int to float
        Threshold of each label present (label code → metres RMS); empty without labels.
    reason : str
        One line saying which bound or percentile set the global threshold.
    """

    threshold_m: float
    label_threshold_m: dict[int, float]
    reason: str


def sample_best_matches(
    features: WindowFeatures,
    diag_band: int,
    n: int = BEST_MATCH_SAMPLES,
    rng: np.random.Generator | int | None = 0,
    other_clips_only: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """The RMS distance of windows to their closest allowed window.

    Allowed pairs are those :func:`motiongraph.build.minima.find_local_minima` reports:
    any two windows except those of one clip within ``diag_band`` windows of each other.

    Parameters
    ----------
    features : WindowFeatures
    diag_band : int
        Same-clip half-width (windows) around the diagonal that is not allowed.
    n : int
        Windows to sample; all ``N`` (in index order) when ``N ≤ n``, else ``n`` drawn
        without replacement and sorted.
    rng : numpy.random.Generator or int or None
        Random source or seed of the sample.
    other_clips_only : bool
        Only windows of other clips count as matches.

    Returns
    -------
    best_m : ndarray, shape (n,), float64
        RMS point distance to the closest allowed window, metres (``inf`` for a window with
        none, e.g. the only clip with ``other_clips_only``).
    rows : ndarray, shape (n,), int64
        The sampled window indices.

    Notes
    -----
    Costs ``n·N`` window pairs (``N²`` when ``N ≤ n``): 40 M pairs at ``N`` = 20,000, in
    blocks whose memory does not grow with ``N``.
    """
    band = check_band(diag_band)
    n_win = features.n_windows
    if n_win <= n:
        rows = np.arange(n_win, dtype=np.int64)
    else:
        gen = np.random.default_rng(rng)
        rows = np.sort(gen.choice(n_win, size=n, replace=False)).astype(np.int64)
    clip = np.asarray(features.window_clip)
    start = np.asarray(features.window_start)
    best = np.full(rows.size, np.inf)
    kappa, tau = gemm_error_factor(features.n_points, features.dtype)
    h = half_norms(features)
    for lo in range(0, rows.size, _ROW_BLOCK):
        r = rows[lo : lo + _ROW_BLOCK]
        # The float32 GEMM's values depend on the BLAS summation order; so that the
        # threshold (and the graph's bytes) do not, each row's best match is the exact
        # float64 minimum over every window the GEMM error bound cannot rule out: those
        # whose lower bound is under the least upper bound of the row. Column blocks keep
        # memory bounded; a block's candidates are kept under the upper bound known so far
        # (a superset, pruned at the end, of the same exact minimum).
        upper = np.full(r.size, np.inf)
        cand_i, cand_j, cand_lower = [], [], []
        for c0 in range(0, n_win, _COL_BLOCK):
            cols = slice(c0, min(c0 + _COL_BLOCK, n_win))
            d = pair_distance_block(features, r, cols).astype(np.float64)
            same = clip[r][:, None] == clip[None, cols]
            banned = same if other_clips_only else (
                same & (np.abs(start[r][:, None] - start[None, cols]) <= band)
            )
            d[banned] = np.inf
            err = 2.0 * (kappa * (h[r][:, None] + h[None, cols]) + tau)  # bound on |D32 - D|
            np.minimum(upper, np.min(d + err, axis=1), out=upper)
            d -= err
            i, j = np.nonzero(np.isfinite(d) & (d <= upper[:, None]))
            cand_i.append(i)
            cand_j.append(j + c0)
            cand_lower.append(d[i, j])
        i = np.concatenate(cand_i)
        j = np.concatenate(cand_j)
        keep = np.concatenate(cand_lower) <= upper[i]
        i, j = i[keep], j[keep]
        if i.size:
            exact = 2.0 * reference_half_distance(features, r[i], j)
            np.minimum.at(best, lo + i, exact)
    return np.sqrt(np.maximum(best, 0.0) / features.total_weight), rows


def window_labels_from_clips(
    features: WindowFeatures, clip_labels: Sequence[str]
) -> np.ndarray | None:
    """(N,) int label code of each window from one label per clip (codes in first-seen
    order of ``clip_labels``), or None when all clips share one label."""
    names = list(dict.fromkeys(clip_labels))
    if len(names) < 2:
        return None
    code = np.array([names.index(lab) for lab in clip_labels], dtype=np.int64)
    return code[features.window_clip]


def choose_threshold(
    best_match_m: np.ndarray,
    labels: np.ndarray | None = None,
    rule: ThresholdRule = ThresholdRule(),
) -> ThresholdChoice:
    """The transition threshold from sampled windows' best-match distances.

    Parameters
    ----------
    best_match_m : ndarray, shape (S,)
        RMS distance of each sampled window to its best match, metres
        (:func:`sample_best_matches`); ``inf`` entries (windows with no match) count as
        matching nothing.
    labels : ndarray of int, shape (S,), optional
        Label code of each sampled window (per-window labels of the build, indexed by the
        sampled rows).
    rule : ThresholdRule

    Returns
    -------
    ThresholdChoice
        ``clip(percentile(best_match_m, p), floor, cap)``, and the same per label.

    Raises
    ------
    ValueError
        No sample, a sample that is negative or NaN, or labels of another shape.

    Examples
    --------
    Best matches spread evenly over 2–10 cm have their 75th percentile at 8 cm, the cap:

    >>> round(choose_threshold(np.linspace(0.02, 0.10, 101)).threshold_m, 6)
    0.08
    """
    best = np.asarray(best_match_m, dtype=np.float64)
    if best.ndim != 1 or best.size == 0:
        raise ValueError(f"best_match_m must be a non-empty (S,) array, got shape {best.shape}")
    if np.any(np.isnan(best)) or np.any(best < 0):
        raise ValueError("best_match_m must hold distances ≥ 0 (metres), found NaN or < 0")
    if not 0 < rule.floor_m <= rule.cap_m:
        raise ValueError(f"need 0 < floor_m ≤ cap_m, got {rule.floor_m}, {rule.cap_m}")
    thr, reason = _clamped(best, rule)
    label_rule = dataclasses.replace(rule, percentile=rule.label_percentile)
    per_label: dict[int, float] = {}
    if labels is not None:
        lab = np.asarray(labels)
        if lab.shape != best.shape:
            raise ValueError(f"labels must have shape {best.shape}, got {lab.shape}")
        for code in np.unique(lab):
            own = best[lab == code]
            per_label[int(code)] = (
                _clamped(own, label_rule)[0] if own.size >= rule.min_label_windows else thr
            )
    return ThresholdChoice(threshold_m=thr, label_threshold_m=per_label, reason=reason)


def _clamped(best: np.ndarray, rule: ThresholdRule) -> tuple[float, str]:
    # inf (no match) sorts last: it raises the percentile only as far as the finite data do
    value = float(np.percentile(best, rule.percentile, method="lower"))
    if value < rule.floor_m:
        return rule.floor_m, (f"p{rule.percentile:g} of best matches is "
                              f"{value * 100:.1f} cm, under the floor")
    if value > rule.cap_m:
        shown = "none" if not np.isfinite(value) else f"{value * 100:.1f} cm"
        return rule.cap_m, f"p{rule.percentile:g} of best matches is {shown}, over the cap"
    return value, f"p{rule.percentile:g} of best matches"
