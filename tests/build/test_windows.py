"""Windows never straddle clips; window features are read-only and validate their input."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.build import windows

# ----------------------------------------------------------------------------- windows


def test_windows_never_straddle_clips():
    pos = np.zeros((30, 2, 3))
    starts, stops = np.array([0, 10, 13, 20]), np.array([10, 13, 20, 30])
    f = windows.window_features(pos, starts, stops, 4)
    assert f.n_windows == 7 + 0 + 4 + 7
    np.testing.assert_array_equal(f.clip_window_starts, [0, 7, 7, 11])
    np.testing.assert_array_equal(f.clip_window_stops, [7, 7, 11, 18])
    c = f.window_clip
    assert np.all(f.window_start >= starts[c])
    assert np.all(f.window_start + f.k <= stops[c])
    np.testing.assert_array_equal(f.window_start[7:11], [13, 14, 15, 16])


def test_features_are_read_only(multi_clip):
    _, f = multi_clip
    for name in ("xz", "y", "centroid", "window_start", "window_clip", "clip_window_starts"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(f, name)[0] = 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"positions": np.zeros((10, 2))}, r"shape \(F, J, 3\)"),
        ({"stops": [11]}, "clip 0 is frames 0..11"),
        ({"k": 0}, "k must be an integer >= 1"),
        ({"weights": np.ones(3)}, r"weights must have shape \(2,\) or \(4, 2\)"),
        ({"weights": [1.0, -1.0]}, "finite and >= 0"),
        ({"weights": [0.0, 0.0]}, "all zero"),
        ({"dtype": np.float16}, "float32 or float64"),
        ({"starts": [0.0]}, "starts must be integers"),
    ],
)
def test_window_features_rejects_bad_input(kwargs, match):
    args = {"positions": np.zeros((10, 2, 3)), "starts": [0], "stops": [10], "k": 4}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        windows.window_features(**args)


def test_window_features_rejects_nan_positions():
    pos = np.zeros((10, 2, 3))
    pos[6, 1, 2] = np.nan
    with pytest.raises(ValueError, match="frame 6"):
        windows.window_features(pos, [0], [10], 4)


