"""How the character is drawn: bone thickness by joint name."""

from __future__ import annotations

import numpy as np

from motiongraph.core.skeleton import Skeleton


def bone_radii(skeleton: Skeleton) -> np.ndarray:
    """(J,) radius of the bone drawn to each joint, metres, by joint name: a thicker torso,
    thin fingers."""
    names = skeleton.names
    r = np.full(len(names), 0.035)
    for j, n in enumerate(names):
        low = n.lower()
        if any(s in low for s in ("back", "thorax", "hip")):
            r[j] = 0.07
        elif "neck" in low or "head" in low:
            r[j] = 0.05
        elif any(s in low for s in ("finger", "thumb", "hand")):
            r[j] = 0.018
        elif any(s in low for s in ("femur", "tibia")):
            r[j] = 0.05
    return r
