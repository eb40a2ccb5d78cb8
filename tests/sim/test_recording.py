"""Recordings spilled to a temporary file: the same clip as kept in memory, flat memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.mocap.bvh_writer import bvh_text
from motiongraph.sim.commands import ScriptPlayer
from motiongraph.sim.headless import run_script
from motiongraph.sim.loop import TICK_HZ, Simulation
from motiongraph.sim.recording import Recording
from motiongraph.sim.script import parse_script

WANDER = parse_script({"duration": 60.0, "camera_heading": 0.0, "events": [
    {"t": 0.0, "key": "up"}, {"t": 5.0, "key": "left"}, {"t": 9.0, "key": "left", "down": False},
    {"t": 12.0, "key": "shift"}, {"t": 20.0, "click": [4.0, -3.0]}]})


def _frames(skeleton, n, seed=0):
    rng = np.random.default_rng(seed)
    roots = rng.normal(size=(n, 3))
    rots = quat.normalize(rng.normal(size=(n, skeleton.num_joints, 4)))
    return roots, rots


def test_a_recording_gives_back_every_frame_across_chunks(default_graph):
    sk = default_graph.skeleton
    roots, rots = _frames(sk, 23)
    rec = Recording(sk, TICK_HZ, chunk_frames=5)
    for r, q in zip(roots, rots, strict=True):
        rec.append(r, q)
    assert len(rec) == 23
    motion = rec.motion("m")
    np.testing.assert_array_equal(motion.root_positions, roots)
    np.testing.assert_array_equal(motion.rotations, rots)
    assert motion.fps == TICK_HZ and motion.name == "m"


def test_a_clip_stays_valid_after_the_recording_is_closed(default_graph):
    sk = default_graph.skeleton
    roots, rots = _frames(sk, 7)
    rec = Recording(sk, TICK_HZ, chunk_frames=3)
    for r, q in zip(roots, rots, strict=True):
        rec.append(r, q)
    motion = rec.motion("m")
    rec.close()
    rec.close()
    np.testing.assert_array_equal(motion.rotations, rots)
    assert len(rec) == 0


def test_an_empty_recording_is_a_clip_of_no_frames(default_graph):
    motion = Recording(default_graph.skeleton, TICK_HZ).motion("none")
    assert motion.num_frames == 0


def test_a_recording_rejects_an_empty_chunk(default_graph):
    with pytest.raises(ValueError, match="chunk_frames must be >= 1"):
        Recording(default_graph.skeleton, TICK_HZ, chunk_frames=0)


def test_a_spilled_recording_writes_the_same_bvh_as_frames_kept_in_memory(default_graph):
    sim = Simulation(default_graph, ScriptPlayer(WANDER), record=True)
    sim.recording = Recording(default_graph.skeleton, TICK_HZ, chunk_frames=7)
    roots, rots = [], []
    for _ in range(100):
        pose = sim.tick(0.0)
        roots.append(pose.root.copy())
        rots.append(pose.rotations.copy())
    spilled = sim.motion("walk")
    kept = type(spilled)(default_graph.skeleton, np.array(roots), np.array(rots), TICK_HZ,
                         name="walk")
    assert bvh_text(spilled) == bvh_text(kept)


def test_a_run_without_a_log_or_kept_records_still_reports_its_last_record(default_graph):
    result = run_script(default_graph, WANDER, record=False)
    assert result.motion is None and result.records == []
    assert result.last_record is not None and result.last_record["search_ms"] == 0.0
    assert result.last_record["t"] == pytest.approx(WANDER.duration)


def test_memory_stays_flat_while_a_run_logs_and_records(default_graph, tmp_path):
    """Python allocations after a warm-up do not grow with the ticks run (3,000 ticks)."""
    sim = Simulation(default_graph, ScriptPlayer(WANDER), log_path=tmp_path / "run.jsonl",
                     record=True)
    with sim:
        for _ in range(600):  # warm-up: the graph's derived tables, the search's caches
            sim.tick(0.0)
        tracemalloc.start()
        try:
            base = tracemalloc.get_traced_memory()[0]
            for _ in range(3000):
                sim.tick(0.0)
            grown = tracemalloc.get_traced_memory()[0] - base
        finally:
            tracemalloc.stop()
    # kept in memory, the rotations (J * 32 bytes) and log records (about 2 KB) of 3,000
    # ticks would take about 9 MB; what remains is caches that fill once and short lists
    kept = 3000 * (default_graph.skeleton.num_joints * 32 + 2000)
    assert grown < 1_000_000 < kept
    assert sim.recorded_ticks == 3600
