"""Skeleton tables derived from the hierarchy."""

from __future__ import annotations

import numpy as np

from motiongraph.core.skeleton import make_skeleton


def test_ancestor_tables_jump_powers_of_two_and_are_kept_on_the_skeleton():
    # a chain 0 → 1 → 2 → 3 → 4 plus a branch 0 → 5: depth 4 needs jumps 1, 2 and 4
    sk = make_skeleton([f"j{i}" for i in range(6)], [-1, 0, 1, 2, 3, 0], np.zeros((6, 3)))
    tables = sk.ancestor_tables
    assert [t.tolist() for t in tables] == [
        [6, 0, 1, 2, 3, 0, 6],
        [6, 6, 0, 1, 2, 6, 6],
        [6, 6, 6, 6, 0, 6, 6],
    ]
    assert sk.ancestor_tables is tables
    assert not any(t.flags.writeable for t in tables)
