"""Tests of motiongraph.runtime.graph: a graph file is checked against the schema and for
sense when loaded, every defect one GraphFileError line, and the loaded graph keeps the
tables derived from it."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from motiongraph.core.errors import GraphFileError
from motiongraph.core.graphfile import read_graph_file, write_graph_file
from motiongraph.core.graphschema import ARRAYS, GraphDims
from motiongraph.runtime.graph import MotionGraph
from tests.runtime.toygraph import toy_arrays_and_meta

S = 4


def small() -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """A 2-node, 3-edge graph: 0 -> 0, 0 -> 1, 1 -> 0."""
    u = np.arange(1, S + 1) / S
    samples = np.stack([np.column_stack([0 * u, 0.3 * u])] * 3)
    delta = np.array([[0.0, 0.0, 0.3]] * 3)
    return toy_arrays_and_meta([0, 0, 1], [0, 1, 0], samples, delta, ["walk", "stop"],
                               [0, 1, 0], [0.0, 0.05, 0.05], fps=30.0, window=5)


def load_damaged(tmp_path: Path, damage: Callable[[dict, dict], None]) -> MotionGraph:
    """Write the small graph after ``damage(arrays, meta)`` (a valid file, right CRC) and
    load it."""
    arrays, meta = small()
    damage(arrays, meta)
    path = tmp_path / "g.mgraph"
    write_graph_file(path, arrays, meta)
    return MotionGraph.load(path)


def expect(tmp_path: Path, damage: Callable[[dict, dict], None], match: str) -> None:
    with pytest.raises(GraphFileError, match=match) as info:
        load_damaged(tmp_path, damage)
    message = str(info.value)
    assert "\n" not in message and str(tmp_path / "g.mgraph") in message


def test_the_small_graph_loads_with_its_sizes(tmp_path):
    g = load_damaged(tmp_path, lambda a, m: None)
    assert g.dims == GraphDims(F=12, N=2, E=3, T=3, J=2, S=S, C=1)
    assert (g.num_nodes, g.num_edges, g.num_frames) == (2, 3, 12)
    assert g.fps == 30.0 and g.window == 5 and g.labels == ["walk", "stop"]
    assert list(g.out_edges(0)) == [0, 1]


def test_the_schema_names_every_array_the_bundled_graph_has(default_graph):
    # and the steering policies mgbuild bakes by default, two arrays each
    policies = {k for k in default_graph.arrays if k.startswith("policy_")}
    assert policies == {f"policy_{n}_{a}" for n in ("walk", "run") for a in ("q", "act")}
    assert set(ARRAYS) == set(default_graph.arrays) - policies
    d = default_graph.dims
    assert default_graph.arrays["frame_rot"].shape == (d.F, d.J, 4)
    assert default_graph.arrays["edge_samples"].shape == (d.E, d.S, 2)


# -- schema: presence, dtype, shape -----------------------------------------------------------


def test_a_missing_array_is_named(tmp_path):
    expect(tmp_path, lambda a, m: a.pop("edge_src"), "incomplete graph file: no array 'edge_src'")


def test_a_wrong_dtype_is_named_with_what_was_expected(tmp_path):
    def damage(a, m):
        a["edge_length"] = a["edge_length"].astype(np.int32)

    expect(tmp_path, damage, r"'edge_length' should have dtype <i8, found <i4")


def test_a_wrong_shape_is_named_in_terms_of_the_sizes(tmp_path):
    def damage(a, m):
        a["edge_dst"] = a["edge_dst"][:2]

    expect(tmp_path, damage, r"'edge_dst' should have shape \(E,\) = \(3,\), found \(2,\)")


def test_a_shape_that_disagrees_with_another_arrays_size_is_named(tmp_path):
    def damage(a, m):
        a["frame_rot"] = a["frame_rot"][:, :1]

    expect(tmp_path, damage, r"'frame_rot' should have shape \(F, J, 4\) = \(12, 2, 4\)")


def test_a_graph_without_edges_is_refused(tmp_path):
    def damage(a, m):
        for name, (_, shape) in ARRAYS.items():
            if shape[0] == "E":
                a[name] = a[name][:0]
        a["node_edge_ptr"] = np.zeros(3, np.int64)

    expect(tmp_path, damage, "the graph has no edges")


# -- content -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("edge_dst", 2, r"edge_dst\[1\] = 2 is not a valid node \(expected 0 to 1\)"),
        ("edge_src", -1, r"edge_src\[1\] = -1 is not a valid node"),
        ("node_frame", 12, r"node_frame\[1\] = 12 is not a valid frame"),
        ("edge_label", 2, r"edge_label\[1\] = 2 is not a valid label"),
        ("edge_transition", 7, r"edge_transition\[1\] = 7 is not a valid transition"),
        ("edge_kind", 3, r"edge_kind\[1\] = 3 is not a valid edge kind"),
        ("frame_clip", 1, r"frame_clip\[1\] = 1 is not a valid clip"),
        ("trans_dst", 8, r"trans_dst\[1\] = 8 is not a valid blend start frame"),
    ],
)
def test_an_index_out_of_range_is_named_with_its_range(tmp_path, name, value, match):
    def damage(a, m):
        a[name] = a[name].copy()
        a[name][1] = value

    expect(tmp_path, damage, match)


def test_node_edge_ptr_must_rise_to_the_edge_count(tmp_path):
    def damage(a, m):
        a["node_edge_ptr"] = np.array([0, 2, 2], np.int64)

    expect(tmp_path, damage, r"node_edge_ptr should rise from 0 to 3, found 0 … 2")


def test_node_edge_ptr_must_not_fall(tmp_path):
    def damage(a, m):
        a["node_edge_ptr"] = np.array([0, 4, 3], np.int64)

    expect(tmp_path, damage, r"node_edge_ptr should rise from 0 to 3.* falling")


def test_edges_must_be_sorted_by_source(tmp_path):
    def damage(a, m):
        a["edge_src"] = np.array([0, 1, 0], np.int64)

    expect(tmp_path, damage, "edges should be sorted by source node as node_edge_ptr says")


def test_every_node_needs_an_exit(tmp_path):
    def damage(a, m):
        a["node_edge_ptr"] = np.array([0, 3, 3], np.int64)
        a["edge_src"] = np.zeros(3, np.int64)

    expect(tmp_path, damage, "node 1 has no edge leaving it")


def test_edge_lengths_of_zero_frames_are_refused(tmp_path):
    def damage(a, m):
        a["edge_length"] = np.zeros(3, np.int64)

    expect(tmp_path, damage, r"edge_length\[0\] should be at least 1 frame, found 0")


@pytest.mark.parametrize(
    ("value", "match"),
    [(0.0, r"edge_duration\[2\] should be > 0 s, found 0.0"),
     (np.inf, r"edge_duration\[2\] is not finite")],
)
def test_durations_must_be_finite_and_positive(tmp_path, value, match):
    def damage(a, m):
        a["edge_duration"] = a["edge_duration"].copy()
        a["edge_duration"][2] = value

    expect(tmp_path, damage, match)


@pytest.mark.parametrize("name", ["frame_root", "edge_samples", "trans_align", "skel_offsets"])
def test_a_nan_anywhere_is_refused(tmp_path, name):
    def damage(a, m):
        a[name] = a[name].copy()
        a[name].reshape(len(a[name]), -1)[1, 0] = np.nan

    expect(tmp_path, damage, rf"{name}\[1\] is not finite")


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("fps", 1e300, r"fps should be 1 to 1000 Hz, found 1e\+300"),
        ("fps", 0.0, "fps should be 1 to 1000 Hz, found 0.0"),
        ("fps", "30", "metadata 'fps' should be a number"),
        ("window", 0, "window should be 1 to 11 frames, found 0"),
        ("window", 4.5, "metadata 'window' should be an integer"),
    ],
)
def test_rate_and_window_must_be_sane(tmp_path, key, value, match):
    expect(tmp_path, lambda a, m: m.update({key: value}), match)


def test_a_transition_must_last_the_window(tmp_path):
    def damage(a, m):
        a["edge_length"] = np.array([5, 4, 5], np.int64)

    expect(tmp_path, damage, r"edge_length\[1\] of a transition should be the window 5, found 4")


def test_an_edge_must_last_its_frames_at_the_graphs_rate(tmp_path):
    """A tiny positive duration once passed the checks and made the steering search size a
    table by horizon / duration (found by the fuzz benchmark's CRC-valid tampering)."""
    def damage(a, m):
        a["edge_duration"] = a["edge_duration"].copy()
        a["edge_duration"][1] = 1e-300

    expect(tmp_path, damage, r"edge_duration\[1\] should be edge_length / fps = ")


def test_an_edge_must_arrive_at_its_destination_frame(tmp_path):
    def damage(a, m):
        a["trans_dst"] = np.array([0, 2, 0], np.int64)

    expect(tmp_path, damage, "edge 1 should arrive at the frame of its destination node")


def test_a_clip_edge_has_no_transition(tmp_path):
    def damage(a, m):
        a["edge_kind"] = np.array([0, 1, 1], np.int8)

    expect(tmp_path, damage, r"edge_transition\[0\] of a clip edge should be -1, found 0")


@pytest.mark.parametrize("key", ["clips", "labels", "skeleton", "stats", "build_params"])
def test_required_metadata_must_be_present(tmp_path, key):
    expect(tmp_path, lambda a, m: m.pop(key), f"no metadata '{key}'")


def test_not_a_motion_graph_by_its_kind(tmp_path):
    expect(tmp_path, lambda a, m: m.update(kind="other"), "not a motion graph")


def test_clip_metadata_must_match_the_clips_and_their_labels(tmp_path):
    expect(tmp_path, lambda a, m: m["clips"].append(dict(m["clips"][0])),
           "metadata 'clips' should list the 1 clips, found 2")
    expect(tmp_path, lambda a, m: m["clips"][0].update(label="stop"),
           r"clips\[0\] label 'stop' disagrees with clip_label \('walk'\)")
    expect(tmp_path, lambda a, m: m["clips"][0].pop("sha256"),
           r"clips\[0\] should have name, label, source, sha256")


def test_labels_must_be_distinct_names(tmp_path):
    expect(tmp_path, lambda a, m: m.update(labels=["walk", "walk"]), "repeats a name")


def test_the_skeleton_must_agree_with_its_arrays(tmp_path):
    expect(tmp_path, lambda a, m: m["skeleton"]["names"].pop(),
           r"skeleton\['names'\] should list the 2 joints")

    def damage(a, m):
        a["skel_parents"] = np.array([0, -1], np.int32)

    expect(tmp_path, damage, "inconsistent skeleton in graph file")

    def chains(a, m):
        a["leg_chains"] = np.full((2, 5), 2, np.int32)

    expect(tmp_path, chains, r"leg_chains\[0\] = 2 is not a valid joint")


# -- a tampered real graph through the command-line tools ----------------------------------


@pytest.mark.parametrize("damage", ["no edge_src", "zero lengths", "fps 1e300"])
def test_a_tampered_bundled_graph_gives_one_line_and_exit_code_2(
    tmp_path, default_graph_path, damage
):
    gf = read_graph_file(default_graph_path)
    arrays, meta = dict(gf.arrays), dict(gf.meta)
    if damage == "no edge_src":
        del arrays["edge_src"]
    elif damage == "zero lengths":
        arrays["edge_length"] = np.zeros_like(arrays["edge_length"])
    else:
        meta["fps"] = 1e300
    bad = tmp_path / "bad.bin"
    write_graph_file(bad, arrays, meta)  # a valid container with the right CRC
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    script = tmp_path / "run.json"
    script.write_text('{"duration": 1.0, "camera_heading": 0.0, "events": []}')
    for cmd in (["motiongraph.cli.info", str(bad)],
                ["game.play.main", str(bad), "--headless", "--script", str(script)]):
        r = subprocess.run([sys.executable, "-m", *cmd], capture_output=True, text=True,
                           timeout=120, env=env)
        assert r.returncode == 2, (cmd, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "bad.bin" in lines[0] and "Traceback" not in r.stderr


# -- the loaded graph ----------------------------------------------------------------------


def test_a_loaded_graph_is_read_only_and_leaves_the_callers_arrays_alone():
    arrays, meta = small()
    g = MotionGraph.from_arrays(arrays, meta)
    with pytest.raises(ValueError, match="read-only"):
        g.arrays["edge_cost"][0] = 1.0
    arrays["edge_cost"][0] = 1.0  # the caller's array stays writeable


def test_derived_tables_are_computed_once_per_key_and_kept_with_the_graph():
    arrays, meta = small()
    g = MotionGraph.from_arrays(arrays, meta)
    calls = []

    def compute(graph: MotionGraph) -> int:
        calls.append(graph)
        return len(calls)

    assert g.derived("t", compute) == 1 and g.derived("t", compute) == 1
    assert g.derived(("t", 2), compute) == 2
    assert calls == [g, g]
    other = MotionGraph.from_arrays(*small())
    assert other.derived("t", compute) == 3  # another graph, its own tables
