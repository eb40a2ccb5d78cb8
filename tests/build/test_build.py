"""mgbuild, mginfo, the graph they bake, and playback of walks over it."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motiongraph.build.structure import strongly_connected
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.graphschema import CLIP
from motiongraph.core.motion import Motion
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.playback import play_walk, random_walk
from tests.paths import ROOT

ASSETS = ROOT / "assets" / "mocap"


def run_tool(module: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=300
    )


def test_mgbuild_without_clips_builds_the_bundled_set_strongly_connected(default_graph_path):
    info = run_tool("motiongraph.cli.info", str(default_graph_path), "--json")
    assert info.returncode == 0, info.stderr
    data = json.loads(info.stdout)
    for key in ("frames", "frames_kept", "clips", "nodes", "edges", "transitions", "labels",
                "fps", "strongly_connected", "build_params"):
        assert key in data
    assert data["clips"] == 64
    assert data["frames"] > 4000 and 0 < data["frames_kept"] <= data["frames"]
    assert data["strongly_connected"] is True
    assert data["fps"] == 30
    assert data["labels"]["walk"]["reachable"] and data["labels"]["run"]["reachable"]


def test_the_default_character_has_six_actions_or_more_from_three_actors_or_more(
        default_graph):
    from motiongraph.runtime.control.actions import offered_actions

    g = default_graph
    actions = ["walk", "run", "jump", *offered_actions(g, 0.5)]
    assert len(actions) >= 6, actions
    label = np.asarray(g.arrays["edge_label"])
    clip = np.asarray(g.arrays["frame_clip"])[np.asarray(g.arrays["edge_frame"])]
    actors = {}
    for name in actions:
        clips = {g.meta["clips"][c]["name"].split("_")[0]
                 for c in np.unique(clip[label == g.label_index(name)])}
        actors[name] = clips
    assert len(set().union(*actors.values())) >= 3, actors
    assert {"sprint", "hop", "sneak"} <= set(actions)


def test_every_node_has_an_exit_and_the_graph_is_one_component(default_graph):
    g = default_graph
    out_degree = np.diff(g.arrays["node_edge_ptr"])
    assert np.all(out_degree > 0)
    count, _ = strongly_connected(g.num_nodes, g.arrays["edge_src"], g.arrays["edge_dst"])
    assert count == 1


def test_walk_and_run_reach_each_other_through_edges(default_graph):
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    g = default_graph
    a = g.arrays
    n = g.num_nodes
    adj = csr_matrix((np.ones(g.num_edges), (a["edge_src"], a["edge_dst"])), shape=(n, n))
    for frm, to in (("walk", "run"), ("run", "walk")):
        start = int(a["edge_src"][np.flatnonzero(a["edge_label"] == g.label_index(frm))[0]])
        reached = breadth_first_order(adj, start, return_predecessors=False)
        targets = a["edge_src"][a["edge_label"] == g.label_index(to)]
        assert np.isin(targets, reached).any(), f"{to} is not reachable from {frm}"


def test_same_inputs_give_a_byte_identical_graph_file(tmp_path, default_graph_path):
    out = tmp_path / "again.bin"
    r = run_tool("motiongraph.cli.build", "-q", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == Path(default_graph_path).read_bytes()


def test_edge_deltas_compose_to_the_played_root_path(default_graph):
    from motiongraph.core import planar

    g = default_graph
    edges = random_walk(g, 120.0, seed=3)
    motion, _ = play_walk(g, edges)
    a = g.arrays
    pose = np.zeros(3)
    index = 0
    checked = 0
    since_switch = np.inf  # seconds since a takeoff switch started (its offset decays)
    for e in edges:
        # a clip edge starts exactly on its node's frame (a transition's first frame is
        # already blended a little, α(0) < 1), once a switch's decaying offset is gone
        if a["edge_kind"][e] == CLIP and since_switch > 2.0:
            root = motion.root_positions[index]
            assert np.hypot(root[0] - pose[1], root[2] - pose[2]) < 1e-9
            checked += 1
        switch = a["edge_kind"][e] != CLIP and a["trans_switch"][a["edge_transition"][e]]
        since_switch = 0.0 if switch else since_switch + a["edge_duration"][e]
        pose = planar.compose(pose, a["edge_delta"][e])
        index += int(a["edge_length"][e])
    assert checked > 100


def test_ten_minute_random_walk_has_no_pose_jump_larger_than_inside_source_clips(default_graph):
    g = default_graph
    motion, _ = play_walk(g, random_walk(g, 600.0, seed=1))
    pos, _ = forward_kinematics(motion)
    walk_jump = np.linalg.norm(np.diff(pos, axis=0), axis=2).max()
    src = Motion(g.skeleton, np.array(g.arrays["frame_root"]),
                 np.array(g.arrays["frame_rot"], dtype=np.float64), g.fps)
    spos, _ = forward_kinematics(src)
    clip = np.asarray(g.arrays["frame_clip"])
    source = np.asarray(g.arrays["frame_source"])
    step = 120.0 / g.fps
    consecutive = (clip[1:] == clip[:-1]) & (np.abs(np.diff(source) - step) < 1e-6)
    src_jump = np.linalg.norm(np.diff(spos, axis=0), axis=2).max(axis=1)[consecutive].max()
    assert motion.duration >= 600.0
    assert walk_jump <= src_jump


def test_an_hour_of_walking_keeps_the_root_exact_in_float64(default_graph):
    g = default_graph
    edges = random_walk(g, 3600.0, seed=7)
    from motiongraph.core import planar

    pose = np.zeros(3)
    for e in edges:
        pose = planar.compose(pose, g.arrays["edge_delta"][e])
    motion, _ = play_walk(g, edges[-200:])
    assert np.all(np.isfinite(pose))
    assert motion.root_positions.dtype == np.float64


def test_mgsynth_random_walk_exports_a_readable_bvh(tmp_path, default_graph_path):
    out = tmp_path / "walk 60s.bvh"
    r = run_tool("motiongraph.cli.synth", str(default_graph_path), "--random", "60", "--seed",
                 "1", "-o", str(out))
    assert r.returncode == 0, r.stderr
    from motiongraph.mocap.bvh import read_bvh

    m = read_bvh(out)
    assert abs(m.duration - 60.0) < 0.05
    assert m.skeleton.num_joints == default_graph_from(default_graph_path).skeleton.num_joints


def default_graph_from(path) -> MotionGraph:
    return MotionGraph.load(path)


@pytest.mark.parametrize(
    "damage",
    ["magic", "version", "truncate", "flip"],
)
def test_a_damaged_graph_file_gives_one_line_and_exit_code_2(tmp_path, default_graph_path, damage):
    data = bytearray(Path(default_graph_path).read_bytes())
    if damage == "magic":
        data[0:8] = b"NOTGRAPH"
    elif damage == "version":
        data[8:12] = (99).to_bytes(4, "little")
    elif damage == "truncate":
        data = data[: len(data) // 2]
    else:
        data[len(data) // 3] ^= 0x40
    bad = tmp_path / "bad.bin"
    bad.write_bytes(bytes(data))
    for module in ("motiongraph.cli.info", "motiongraph.cli.synth"):
        extra = [] if module.endswith("info") else ["--random", "1", "-o", str(tmp_path / "x.bvh")]
        r = run_tool(module, str(bad), *extra)
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "bad.bin" in lines[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "x.bvh").exists()


def test_clips_on_different_skeletons_build_one_graph_on_the_first_clips(tmp_path):
    # the BVH conversion of the same take has no hip joints and another rest pose
    r = run_tool("motiongraph.cli.build", "-q", "-o", str(tmp_path / "g.bin"),
                 str(ASSETS / "cmu16" / "16_15.amc"), str(ASSETS / "bvh" / "16_15.bvh"))
    assert r.returncode == 0, r.stderr
    from motiongraph.mocap.asf import read_asf
    from motiongraph.runtime.graph import MotionGraph

    g = MotionGraph.load(tmp_path / "g.bin")
    assert g.skeleton.same_structure(read_asf(ASSETS / "cmu16" / "16.asf").skeleton)


def test_a_clip_shorter_than_the_window_is_refused(tmp_path):
    r = run_tool("motiongraph.cli.build", "-q", "-o", str(tmp_path / "g.bin"), "--window", "5",
                 str(ASSETS / "cmu16" / "16_15.amc"), str(ASSETS / "cmu16" / "16_16.amc"))
    assert r.returncode == 2
    assert "shorter" in r.stderr and "--window" in r.stderr


def test_no_transition_found_says_which_threshold_would_give_some(tmp_path):
    r = run_tool("motiongraph.cli.build", "-q", "-o", str(tmp_path / "g.bin"),
                 "--threshold", "0.0001", "--bridges", "0",
                 str(ASSETS / "cmu16" / "16_15.amc"), str(ASSETS / "cmu16" / "16_16.amc"))
    assert r.returncode == 2
    assert "no transition found" in r.stderr and "--threshold" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_unreadable_clip_gives_one_line(tmp_path):
    bad = tmp_path / "broken.amc"
    bad.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 oops 5 6\n")
    (tmp_path / "16.asf").write_bytes((ASSETS / "cmu16" / "16.asf").read_bytes())
    r = run_tool("motiongraph.cli.build", "-q", "-o", str(tmp_path / "g.bin"), str(bad))
    assert r.returncode == 2
    assert "broken.amc:4" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_mgsynth_follows_a_circle_and_exports_it(tmp_path, default_graph_path):
    import math

    pts = [[3 * math.sin(2 * math.pi * i / 96), 3 - 3 * math.cos(2 * math.pi * i / 96)]
           for i in range(97)]
    path = tmp_path / "circle.json"
    path.write_text(json.dumps({"points": pts}))
    out = tmp_path / "circle.bvh"
    r = run_tool("motiongraph.cli.synth", str(default_graph_path), "--path", str(path), "-o",
                 str(out))
    assert r.returncode == 0, r.stderr
    from motiongraph.mocap.bvh import read_bvh
    from motiongraph.sim.quality import path_error

    m = read_bvh(out)
    root = m.root_positions[:, [0, 2]]
    assert np.hypot(*root[0]) < 1e-6  # starts at the first point
    rms, _ = path_error(root, np.array(pts))
    assert rms <= 0.25
    assert np.hypot(*(root[-1] - np.array(pts[-1]))) <= 0.5  # ends at the last point
    assert m.duration > 10.0  # it went round, not stopped at the start


def _figure_eight() -> np.ndarray:
    s = np.linspace(0, 2 * np.pi, 120)
    return (np.c_[3 * np.sin(s), 3 * np.sin(s) * np.cos(s)][::-1] * [1, 2])


def test_the_turn_assist_follows_a_tight_figure_eight_the_pure_graph_cannot(default_graph):
    """Lobes 2 m wide: tighter than the bundled walking turns."""
    from motiongraph.runtime.assist import AssistParams
    from motiongraph.sim.pathfollow import follow_path

    pts = _figure_eight()
    pure_motion, pure = follow_path(default_graph, pts, assist=AssistParams(0.0))
    motion, assisted = follow_path(default_graph, pts)
    assert assisted["reached"]
    assert assisted["rms_m"] <= 0.3 < pure["rms_m"]
    # the assist turns about the planted foot: no more foot skate than the pure walk has
    from motiongraph.core.fk import forward_kinematics
    from motiongraph.sim.quality import foot_skate

    toes = np.asarray(default_graph.arrays["leg_chains"])[:, 3]
    pos, _ = forward_kinematics(motion)
    skate = foot_skate(pos, motion.fps, toes)
    pure_pos, _ = forward_kinematics(pure_motion)
    assert skate <= 1.2 * foot_skate(pure_pos, pure_motion.fps, toes)


def test_mgsynth_turn_assist_zero_plays_the_pure_graph_walk(tmp_path, default_graph_path):
    """With the assist off, the synthesised motion is exactly the graph walk it took."""
    from motiongraph.runtime.assist import AssistParams
    from motiongraph.runtime.graph import MotionGraph
    from motiongraph.runtime.playback import play_walk
    from motiongraph.sim.pathfollow import follow_path

    graph = MotionGraph.load(default_graph_path)
    pts = np.array([[0.0, 0.0], [0.0, 3.0], [2.0, 5.0]])
    motion, info = follow_path(graph, pts, assist=AssistParams(0.0))
    # replay the same edges with the plain player: the same frames
    edges = info["walk"]
    heading = math.atan2(pts[1, 0] - pts[0, 0], pts[1, 1] - pts[0, 1])
    plain, _ = play_walk(graph, edges, position=pts[0], heading=heading)
    n = motion.num_frames
    np.testing.assert_allclose(plain.root_positions[:n], motion.root_positions, atol=1e-9)
    r = run_tool("motiongraph.cli.synth", str(default_graph_path), "--path",
                 str(_write_path(tmp_path, pts)), "-o", str(tmp_path / "o.bvh"),
                 "--turn-assist", "-1")
    assert r.returncode == 2 and "--turn-assist" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def _write_path(tmp_path, pts) -> Path:
    p = tmp_path / "p.json"
    p.write_text(json.dumps({"points": np.asarray(pts).tolist()}))
    return p


@pytest.mark.parametrize(
    ("text", "message"),
    [('{"points": [[0, 0]]}', "2 or more"), ('{"points": [[0, 0], [0, "a"]]}', "point 1"),
     ('{"points": [[1, 1], [1, 1]]}', "all the same"), ("[1,", "expected JSON")],
)
def test_mgsynth_bad_path_files_give_one_line(tmp_path, default_graph_path, text, message):
    path = tmp_path / "p.json"
    path.write_text(text)
    r = run_tool("motiongraph.cli.synth", str(default_graph_path), "--path", str(path), "-o",
                 str(tmp_path / "o.bvh"))
    assert r.returncode == 2 and message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o.bvh").exists()


def test_mgbuild_report_writes_a_png_of_the_build(tmp_path):
    out, png = tmp_path / "g.bin", tmp_path / "report.png"
    r = run_tool("motiongraph.cli.build", "-q", "-o", str(out), "--report", str(png),
                 "--report-clips", "16_15", "16_16",
                 str(ASSETS / "cmu16" / "16_15.amc"), str(ASSETS / "cmu16" / "16_16.amc"),
                 str(ASSETS / "cmu16" / "16_31.amc"))
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import pygame

    img = pygame.image.load(str(png))
    assert img.get_width() > 800 and img.get_height() > 300


def test_mgbuild_report_names_an_unknown_clip(tmp_path):
    r = run_tool("motiongraph.cli.build", "-q", "-o", str(tmp_path / "g.bin"), "--report",
                 str(tmp_path / "r.png"), "--report-clips", "16_15", "nope",
                 str(ASSETS / "cmu16" / "16_15.amc"), str(ASSETS / "cmu16" / "16_16.amc"))
    assert r.returncode == 2 and "no clip named 'nope'" in r.stderr
    assert not (tmp_path / "g.bin").exists()  # checked before anything is built
