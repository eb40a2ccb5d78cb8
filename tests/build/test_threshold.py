"""The default transition threshold: best matches of windows, a percentile within bounds."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.build import distance, threshold, windows
from motiongraph.build.clipset import load_clipset
from motiongraph.build.manifest import ClipSpec
from motiongraph.build.threshold import ThresholdRule, choose_threshold, sample_best_matches
from motiongraph.build.transitions import TransitionParams, joint_weights
from tests.build.windowdata import clips, move, periodic_motion
from tests.paths import MOCAP

RULE = ThresholdRule(percentile=50.0, floor_m=0.04, cap_m=0.06)


def test_the_default_is_the_75th_percentile_within_4_to_8_cm():
    rule = ThresholdRule()
    assert (rule.percentile, rule.floor_m, rule.cap_m) == (75.0, 0.04, 0.08)
    best = np.linspace(0.02, 0.10, 101)  # 75th percentile 0.08
    assert choose_threshold(best[:76]).threshold_m == pytest.approx(best[56])
    assert choose_threshold(best).threshold_m == pytest.approx(0.08)
    assert rule.describe() == "p75 of best matches, within 4–8 cm"


def test_threshold_is_the_median_best_match_inside_the_bounds():
    best = np.linspace(0.02, 0.08, 101)  # median 0.05
    choice = choose_threshold(best, rule=RULE)
    assert choice.threshold_m == pytest.approx(0.05)
    assert choice.reason == "p50 of best matches"
    assert choice.label_threshold_m == {}


def test_threshold_is_an_observed_best_match_not_an_interpolation():
    choice = choose_threshold(np.array([0.041, 0.043, 0.047, 0.059]), rule=RULE)
    assert choice.threshold_m == 0.043  # the lower of the two middle values


def test_sets_whose_windows_all_match_closely_get_the_floor():
    choice = choose_threshold(np.full(50, 0.012), rule=RULE)
    assert choice.threshold_m == 0.04
    assert "1.2 cm, under the floor" in choice.reason


def test_sets_of_unlike_motions_get_the_cap():
    choice = choose_threshold(np.full(50, 0.15), rule=RULE)
    assert choice.threshold_m == 0.06
    assert "15.0 cm, over the cap" in choice.reason


def test_windows_without_any_match_count_as_matching_nothing():
    best = np.array([0.045, 0.05, np.inf, np.inf, np.inf])
    assert choose_threshold(best, rule=RULE).threshold_m == 0.06  # median is inf: the cap
    best = np.array([0.045, 0.05, 0.055, np.inf, np.inf])
    assert choose_threshold(best, rule=RULE).threshold_m == 0.055


def test_each_label_gets_its_own_percentile_within_the_same_bounds():
    walk = np.full(30, 0.045)
    run = np.full(30, 0.055)
    jump = np.full(30, 0.2)
    best = np.concatenate([walk, run, jump])
    labels = np.repeat([0, 1, 2], 30)
    choice = choose_threshold(best, labels, rule=RULE)
    assert choice.threshold_m == 0.055
    assert choice.label_threshold_m == {0: 0.045, 1: 0.055, 2: 0.06}


def test_a_label_with_few_windows_takes_the_global_threshold():
    best = np.concatenate([np.full(40, 0.05), np.full(3, 0.041)])
    labels = np.repeat([0, 1], [40, 3])
    choice = choose_threshold(best, labels, rule=ThresholdRule(min_label_windows=20))
    assert choice.label_threshold_m == {0: 0.05, 1: 0.05}


@pytest.mark.parametrize(
    ("best", "labels", "match"),
    [
        (np.array([]), None, "non-empty"),
        (np.zeros((3, 2)), None, "non-empty"),
        (np.array([0.05, np.nan]), None, "NaN"),
        (np.array([0.05, -0.01]), None, "≥ 0"),
        (np.array([0.05, 0.06]), np.array([0, 1, 2]), "labels must have shape"),
    ],
)
def test_bad_samples_are_refused_with_what_was_wrong(best, labels, match):
    with pytest.raises(ValueError, match=match):
        choose_threshold(best, labels)


def test_bounds_must_be_ordered():
    with pytest.raises(ValueError, match="floor_m ≤ cap_m"):
        choose_threshold(np.array([0.05]), rule=ThresholdRule(floor_m=0.07, cap_m=0.06))


def _two_copies(k: int = 5) -> windows.WindowFeatures:
    """A clip of 40 frames and the same motion turned and moved: every window of one has an
    exact match (distance 0) in the other."""
    rng = np.random.default_rng(3)
    pos = periodic_motion(rng, 40, 4)
    both = np.concatenate([pos, move(pos, 0.7, 1.5, -2.0)])
    starts, stops = clips([40, 40])
    return windows.window_features(both, starts, stops, k, dtype=np.float64)


def test_a_moved_copy_is_every_window_s_exact_best_match():
    f = _two_copies()
    best, rows = sample_best_matches(f, diag_band=3, other_clips_only=True)
    np.testing.assert_array_equal(rows, np.arange(f.n_windows))
    np.testing.assert_allclose(best, 0.0, atol=1e-6)


def test_best_matches_equal_a_brute_force_minimum_over_allowed_pairs():
    rng = np.random.default_rng(11)
    pos = periodic_motion(rng, 90, 3)
    starts, stops = clips([50, 40])
    f = windows.window_features(pos, starts, stops, 5, dtype=np.float64)
    band = 4
    best, rows = sample_best_matches(f, diag_band=band)
    n = f.n_windows
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    d = distance.pair_distances(f, a.ravel(), b.ravel()).reshape(n, n)
    d[distance.in_band(f.window_clip, f.window_start, a, b, band)] = np.inf
    want = np.sqrt(d.min(axis=1) / f.total_weight)
    np.testing.assert_allclose(best, want[rows], rtol=1e-5, atol=1e-7)


def test_a_single_clip_has_no_match_in_other_clips():
    rng = np.random.default_rng(5)
    pos = periodic_motion(rng, 30, 3)
    f = windows.window_features(pos, np.array([0]), np.array([30]), 5, dtype=np.float64)
    best, _ = sample_best_matches(f, diag_band=2, other_clips_only=True)
    assert np.all(np.isinf(best))


def test_large_sets_sample_distinct_windows_the_same_way_every_time():
    f = _two_copies(k=3)  # 76 windows
    best1, rows1 = sample_best_matches(f, diag_band=2, n=20, rng=4)
    best2, rows2 = sample_best_matches(f, diag_band=2, n=20, rng=4)
    assert rows1.size == 20 and np.unique(rows1).size == 20
    assert np.all(np.diff(rows1) > 0)
    np.testing.assert_array_equal(rows1, rows2)
    np.testing.assert_array_equal(best1, best2)


def test_window_labels_follow_their_clip_and_one_label_means_none():
    f = _two_copies()
    codes = threshold.window_labels_from_clips(f, ("walk", "run"))
    np.testing.assert_array_equal(codes, np.repeat([0, 1], 36))
    assert threshold.window_labels_from_clips(f, ("walk", "walk")) is None


def test_a_jog_faster_than_the_others_has_no_match_in_them_within_the_cap():
    """16_35 and 16_36 jog at 2.7-2.8 m/s, 16_45 at 4.0 m/s (bundled CMU clips, 30 Hz, the
    default window): the rule's threshold is the 75th percentile of the three clips' best
    matches, 5.8 cm, but 16_45's closest window in the other two is 11.4 cm away, above the
    8 cm cap, so no threshold the rule can choose joins it to them."""
    asf = MOCAP / "cmu16" / "16.asf"
    specs = [ClipSpec(path=MOCAP / "cmu16" / f"{n}.amc", label="run", asf=asf)
             for n in ("16_35", "16_36", "16_45")]
    params = TransitionParams()
    k = params.window_frames(30.0)
    jogs = load_clipset(specs, 30.0, min_frames=k + 1)
    f = windows.window_features(jogs.positions, jogs.starts, jogs.stops, k,
                                joint_weights(jogs, params), dtype=np.float32)
    band = round(params.diag_band_s * 30.0)
    best, rows = sample_best_matches(f, band)
    other, _ = sample_best_matches(f, band, other_clips_only=True)
    clip = f.window_clip[rows]
    choice = choose_threshold(best)
    assert choice.threshold_m == pytest.approx(0.0577, abs=5e-4)
    assert choice.reason == "p75 of best matches"
    assert other[clip == 2].min() == pytest.approx(0.1138, abs=5e-4)
    assert other[clip == 2].min() > ThresholdRule().cap_m
    assert other[clip != 2].min() == pytest.approx(0.0296, abs=5e-4)  # 16_35 ↔ 16_36
