"""Kovar's transition blend: the weight of the source clip over a transition window."""

from __future__ import annotations

import numpy as np


def blend_weights(k: int) -> np.ndarray:
    """Kovar's α(p) = 2((p+1)/k)³ − 3((p+1)/k)² + 1, the weight of A, for p = 0 … k-1.

    Falls from just under 1 to exactly 0, so the last blended frame is all B.
    """
    x = (np.arange(k) + 1.0) / k
    return 2 * x**3 - 3 * x**2 + 1
