"""Graph validation: the leg chains a CRC-valid graph file holds must be legs of its skeleton.

Found by ``benchmarks/bench_fuzz.py`` (seed 1, graph cases 163 and 173): a tampered
``leg_chains`` passed the checks and the controller's foot locker then failed with a
ValueError.
"""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core.errors import GraphFileError
from motiongraph.core.graphschema import check_graph


def real_arrays(default_graph) -> tuple[dict[str, np.ndarray], dict]:
    return {n: np.array(a) for n, a in default_graph.arrays.items()}, dict(default_graph.meta)


def test_the_bundled_graph_has_legs_that_pass(default_graph):
    arrays, meta = real_arrays(default_graph)
    parents = arrays["skel_parents"]
    for leg in arrays["leg_chains"]:
        np.testing.assert_array_equal(parents[leg[1:]], leg[:-1])
    check_graph(arrays, meta, "g.bin")


@pytest.mark.parametrize(("side", "k", "joint"), [(0, 0, 1), (1, 2, 1)])
def test_a_leg_chain_that_skips_or_leaves_its_leg_is_refused(default_graph, side, k, joint):
    arrays, meta = real_arrays(default_graph)
    chains = arrays["leg_chains"].copy()
    chains[side, k] = joint  # the fuzz cases: [1, 3, 4, 5, 6] and [8, 9, 1, 11, 12]
    arrays["leg_chains"] = chains
    with pytest.raises(GraphFileError, match=rf"g.bin: invalid graph file: leg_chains\[{side}\]"
                       r" = \[.*\] is not a run of joints from parent to child") as info:
        check_graph(arrays, meta, "g.bin")
    assert "\n" not in str(info.value)


def test_a_leg_through_the_root_is_refused(default_graph):
    arrays, meta = real_arrays(default_graph)
    chains = arrays["leg_chains"].copy()
    chains[0, 0] = 0
    arrays["leg_chains"] = chains
    with pytest.raises(GraphFileError, match=r"leg_chains\[0\] = 0 is not a valid non-root joint"):
        check_graph(arrays, meta, "g.bin")


def test_all_zero_chains_stand_for_a_skeleton_without_legs(default_graph):
    arrays, meta = real_arrays(default_graph)
    arrays["leg_chains"] = np.zeros((2, 5), np.int32)
    check_graph(arrays, meta, "g.bin")
