"""The steering heading assist: quicker turns on top of the graph, pivoting on the stance
foot, and off when asked (the pure motion graph)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np

from motiongraph.runtime.controller import Command, Controller, ControllerParams

DT = 1 / 60
FAST = ControllerParams(max_expansions=400, plan_expansions=1500)


def _walk_edges(graph) -> np.ndarray:
    a = graph.arrays
    return np.flatnonzero((a["edge_label"] == graph.label_index("walk")) & (a["edge_kind"] == 0))


def _time_to_face(ctl: Controller, keys: set[str], wanted_deg: float, limit_s: float) -> float:
    t = 0.0
    while t < limit_s:
        pose = ctl.step(DT, Command(frozenset(keys), None, 0.0))
        t += DT
        if abs((math.degrees(pose.heading) - wanted_deg + 180) % 360 - 180) <= 15:
            return t
    return math.inf


def _turn_times(graph, rate: float, starts) -> list[float]:
    out = []
    for e in starts:
        params = ControllerParams(max_expansions=400, heading_assist_deg_s=rate)
        ctl = Controller(graph, params, start_edge=int(e), clock=lambda: 0.0)
        for _ in range(round(2.0 / DT)):
            ctl.step(DT, Command(frozenset({"up"}), None, 0.0))
        out.append(_time_to_face(ctl, {"left"}, 90.0, 6.0))
    return out


def test_the_assist_answers_a_90_degree_turn_sooner_than_the_pure_graph(default_graph):
    edges = _walk_edges(default_graph)
    starts = edges[np.linspace(0, len(edges) - 1, 8).astype(int)]
    pure = _turn_times(default_graph, 0.0, starts)
    assisted = _turn_times(default_graph, 90.0, starts)
    assert all(np.isfinite(assisted))
    assert np.median(assisted) < np.median(pure)
    # 90°/s on top of the motion, with a 0.2 s half-life: within about a second
    assert np.median(assisted) <= 1.2


def test_with_no_key_held_the_assist_keeps_the_start_heading(default_graph):
    for e in _walk_edges(default_graph)[::40][:5]:
        ctl = Controller(default_graph, FAST, start_edge=int(e), heading_deg=30.0,
                         clock=lambda: 0.0)
        headings = [ctl.step(DT, Command()).heading for _ in range(round(8.0 / DT))]
        err = (np.degrees(headings[60:]) - 30.0 + 180) % 360 - 180
        assert np.abs(err).max() < 25.0


def test_the_assist_pivots_on_the_planted_foot(default_graph):
    """One assist step moves the root but leaves the planted toe where it was."""
    toes = np.asarray(default_graph.arrays["leg_chains"])[:, 3]
    params = ControllerParams(max_expansions=400, foot_lock=False)
    checked = 0
    for e in _walk_edges(default_graph)[::25][:12]:
        ctl = Controller(default_graph, params, start_edge=int(e), clock=lambda: 0.0)
        for _ in range(30):
            ctl.step(DT, Command(frozenset({"up"}), None, 0.0))
        contacts = ctl.pose.contacts
        if contacts.sum() != 1:
            continue
        toe = toes[contacts][0]
        wanted = ctl.pose.heading + math.pi / 2  # a hard left, as a key would
        before = ctl.posing.pose(ctl.playhead, DT)
        ctl.posing.assist(ctl.playhead, wanted, ctl.pose, DT)
        after = ctl.posing.pose(ctl.playhead, DT)
        assert after.heading - before.heading > math.radians(0.5)  # it did turn
        assert np.linalg.norm(after.positions[toe] - before.positions[toe]) < 1e-3
        assert np.linalg.norm(after.root - before.root) > 1e-4  # about the foot, not the root
        checked += 1
    assert checked >= 3


def test_turn_assist_zero_never_moves_off_the_graph_motion(default_graph):
    params = ControllerParams(max_expansions=400, heading_assist_deg_s=0.0)
    ctl = Controller(default_graph, params, clock=lambda: 0.0)
    for i in range(round(6.0 / DT)):
        keys = {"up"} if i < 120 else {"left"}
        ctl.step(DT, Command(frozenset(keys), None, 0.0))
        assert not ctl.playhead.adjust.any()


def test_mgplay_rejects_a_negative_turn_assist_in_one_line(tmp_path, default_graph_path):
    script = tmp_path / "s.json"
    script.write_text('{"duration": 1.0, "events": []}')
    r = subprocess.run(
        [sys.executable, "-m", "game.play.main", str(default_graph_path), "--headless",
         "--script", str(script), "--turn-assist", "-5"],
        capture_output=True, text=True,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--turn-assist" in lines[0] and "-5" in lines[0]
