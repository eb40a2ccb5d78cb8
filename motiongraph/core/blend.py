"""Kovar's transition blend: the weight of the source clip over a transition window."""

from __future__ import annotations

import numpy as np


def blend_weights(k: int) -> np.ndarray:
    """Kovar's α(p) = 2((p+1)/k)³ − 3((p+1)/k)² + 1, the weight of A, for p = 0 … k-1.

    Falls from just under 1 to exactly 0, so the last blended frame is all B.
    """
    return blend_weight(np.arange(k), k)


def blend_weight(p: np.ndarray, k: np.ndarray | int) -> np.ndarray:
    """α(p) of :func:`blend_weights` elementwise: step ``p`` of blends of ``k`` frames
    (arrays that broadcast), for many transitions of different lengths at once."""
    x = (np.asarray(p) + 1.0) / k
    return 2 * x**3 - 3 * x**2 + 1
