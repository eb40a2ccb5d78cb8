"""Fixtures of the window distance tests."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.build import windows
from tests.build.windowdata import clips, random_walk


@pytest.fixture(scope="module")
def multi_clip() -> tuple[np.ndarray, windows.WindowFeatures]:
    """Three clips of 50, 12 and 58 frames (k = 5 → 46 + 8 + 54 = 108 windows)."""
    rng = np.random.default_rng(7)
    pos = random_walk(rng, 120, 3)
    starts, stops = clips([50, 12, 58])
    return pos, windows.window_features(pos, starts, stops, 5, dtype=np.float64)
