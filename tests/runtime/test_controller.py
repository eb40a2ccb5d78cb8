"""The runtime controller, scripts and headless runs on the bundled graph."""

from __future__ import annotations

import json
import math
import resource
import subprocess
import sys

import numpy as np
import pytest

from motiongraph.core.errors import ScriptError
from motiongraph.runtime.controller import Command, Controller, ControllerParams
from motiongraph.sim.headless import run_script
from motiongraph.sim.script import load_script, parse_script

FAST = ControllerParams(max_expansions=200, plan_expansions=1500)


def drive(ctl: Controller, seconds: float, keys=(), click=None, cam=0.0, dt=1 / 60):
    out = []
    for i in range(round(seconds / dt)):
        c = click if i == 0 else None
        out.append(ctl.step(dt, Command(frozenset(keys), c, cam)))
    return out


def test_holding_up_walks_away_from_the_camera(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    start = ctl.pose.root.copy()
    cam = 0.0  # the camera looks along +Z
    drive(ctl, 4.0, keys={"up"}, cam=cam)
    moved = ctl.pose.root - start
    assert moved[2] > 2.0  # metres along the camera's forward
    assert abs(moved[0]) < moved[2]


def test_holding_right_turns_toward_screen_right(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    drive(ctl, 2.0, keys={"up"})
    before = math.degrees(ctl.pose.heading)
    drive(ctl, 4.0, keys={"right"})
    after = math.degrees(ctl.pose.heading)
    # with the camera looking along +Z, screen-right is heading -90°
    turned = (after - before + 180) % 360 - 180
    assert turned < -45


def test_a_click_sends_the_character_to_the_point(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    target = (0.5, 4.0)
    drive(ctl, 12.0, click=target)
    assert any(e == "arrived" for _, e in ctl.events)


def test_space_performs_a_jump_when_the_graph_has_one(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    assert "jump" in ctl.actions
    drive(ctl, 0.1, keys={"space"})
    drive(ctl, 20.0)
    assert any(e == "jump" for _, e in ctl.events)


def test_log_record_has_the_documented_fields(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    drive(ctl, 0.5, keys={"up"})
    rec = ctl.log_record()
    for key in ("t", "root", "heading", "wanted_heading", "target", "speed", "gait", "edge",
                "in_transition", "clip", "frame", "search_ms"):
        assert key in rec
    json.dumps(rec)


def test_poses_are_continuous_from_tick_to_tick(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    poses = drive(ctl, 10.0, keys={"up", "left"})
    pos = np.array([p.positions for p in poses])
    step = np.linalg.norm(np.diff(pos, axis=0), axis=2).max()
    assert step < 0.15  # metres per 1/60 s tick for any joint


def test_the_same_script_gives_the_same_log_and_recording(tmp_path, default_graph_path):
    script = tmp_path / "run.json"
    script.write_text(json.dumps({"duration": 6.0, "camera_heading": 0.0, "events": [
        {"t": 0.0, "key": "up", "down": True}, {"t": 2.0, "key": "right", "down": True},
        {"t": 3.0, "key": "right", "down": False}, {"t": 4.0, "click": [2.0, 4.0]}]}))
    outs = []
    for k in range(2):
        log, rec = tmp_path / f"log{k}.jsonl", tmp_path / f"rec{k}.bvh"
        r = subprocess.run([sys.executable, "-m", "game.play.main", str(default_graph_path),
                            "--headless", "--script", str(script), "--log", str(log),
                            "--record", str(rec)], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        outs.append((log.read_bytes(), rec.read_bytes()))
    assert outs[0] == outs[1]
    lines = outs[0][0].decode().splitlines()
    assert len(lines) == 360
    from motiongraph.mocap.bvh import read_bvh

    m = read_bvh(tmp_path / "rec0.bvh")
    assert m.num_frames == 360


def test_headless_recording_shows_the_motion_the_log_claims(tmp_path, default_graph):
    sc = parse_script({"duration": 3.0, "events": [{"t": 0.0, "key": "up", "down": True}]})
    log = tmp_path / "l.jsonl"
    result = run_script(default_graph, sc, log_path=log)
    from motiongraph.mocap.bvh import read_bvh
    from motiongraph.mocap.save import save_motion

    save_motion(tmp_path / "r.bvh", result.motion)
    m = read_bvh(tmp_path / "r.bvh", unit_m=0.01)
    roots = [json.loads(x)["root"] for x in log.read_text().splitlines()]
    assert np.allclose(m.root_positions, np.array(roots), atol=1e-4)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"duration": 5, "events": [{"t": 0, "key": "jumpp", "down": True}]}, "unknown key"),
        ({"events": []}, "duration"),
        ({"duration": 5, "events": [{"t": -1, "key": "up"}]}, "'t'"),
        ({"duration": 5, "events": [{"t": 0, "click": [1]}]}, "click"),
        ({"duration": 5, "events": "up"}, "list"),
        ([1, 2], "JSON object"),
    ],
)
def test_malformed_scripts_give_one_clear_error(data, message):
    with pytest.raises(ScriptError, match=message):
        parse_script(data)


def test_a_far_click_is_clamped_with_a_warning(caplog):
    sc = parse_script({"duration": 1, "events": [{"t": 0, "click": [1e6, 0]}]})
    assert sc.events[0].click == pytest.approx((500.0, 0.0))
    assert "clamped" in caplog.text


def test_script_file_errors_name_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"duration": 5,\n "events": [}')
    with pytest.raises(ScriptError, match=r"bad.json:2"):
        load_script(bad)


def test_mgplay_headless_bad_script_exits_2_with_one_line(tmp_path, default_graph_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"duration": 5, "events": [{"t": 0, "key": "fly"}]}')
    r = subprocess.run([sys.executable, "-m", "game.play.main", str(default_graph_path),
                        "--headless", "--script", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "unknown key" in r.stderr


def test_an_hour_of_random_input_never_freezes_drifts_or_leaks(default_graph):
    """Soak: 1 h of simulated time at a coarse 0.25 s step with random keys, clicks, jumps."""
    rng = np.random.default_rng(11)
    params = ControllerParams(max_expansions=60, plan_expansions=300)
    ctl = Controller(default_graph, params, clock=lambda: 0.0)
    keys: set[str] = set()
    dt = 0.25
    last_root = ctl.pose.root.copy()
    stuck = 0
    rss0 = None
    for i in range(round(3600 / dt)):
        if rng.random() < 0.05:
            k = str(rng.choice(["up", "down", "left", "right", "shift", "space"]))
            keys.symmetric_difference_update({k})
        click = None
        if rng.random() < 0.01:
            click = tuple(ctl.pose.root[[0, 2]] + rng.uniform(-10, 10, 2))
        pose = ctl.step(dt, Command(frozenset(keys), click, float(rng.uniform(-3, 3))))
        assert np.all(np.isfinite(pose.positions))
        if np.linalg.norm(pose.root - last_root) < 1e-6:
            stuck += 1
            assert stuck < 20, "the character froze"
        else:
            stuck = 0
        last_root = pose.root.copy()
        if i == 2000:
            rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert ctl.time == pytest.approx(3600.0)
    # root drift: the character stays on the floor at a human height
    assert 0.5 < ctl.pose.root[1] < 1.5
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert rss1 - rss0 < 100_000  # KiB: memory stays bounded


def test_a_recorded_run_read_by_an_independent_bvh_reader_shows_the_logged_motion(
    tmp_path, default_graph_path
):
    """Turn, run, jump and stand at a click in one scripted run; pybvh reads the recording."""
    import warnings

    pybvh = pytest.importorskip("pybvh")
    script = tmp_path / "run.json"
    # (the default character starts running as soon as Shift is pressed, where subject 16
    # alone took 2.4 s, so it is 18 m out at the click and stands at the origin after
    # 34.5 s, not 22 s)
    script.write_text(json.dumps({"duration": 40.0, "camera_heading": 0.0, "events": [
        {"t": 0.0, "key": "up", "down": True}, {"t": 2.0, "key": "left", "down": True},
        {"t": 4.0, "key": "left", "down": False}, {"t": 4.0, "key": "shift", "down": True},
        {"t": 7.0, "key": "shift", "down": False}, {"t": 7.0, "key": "up", "down": False},
        {"t": 7.0, "key": "space", "down": True}, {"t": 7.2, "key": "space", "down": False},
        {"t": 14.0, "click": [0.0, 0.0]}]}))
    log, rec = tmp_path / "log.jsonl", tmp_path / "rec.bvh"
    r = subprocess.run([sys.executable, "-m", "game.play.main", str(default_graph_path),
                        "--headless", "--script", str(script), "--log", str(log),
                        "--record", str(rec)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    records = [json.loads(x) for x in log.read_text().splitlines()]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = pybvh.read_bvh_file(rec, world_up="+y")
    names = [n.name for n in theirs.nodes]
    root_cm = theirs.node_positions()[:, names.index("root")]
    logged = np.array([x["root"] for x in records]) * 100.0
    np.testing.assert_allclose(root_cm, logged, atol=1e-2)
    headings = np.array([x["heading"] for x in records])
    turned = (headings[239] - headings[110] + 180) % 360 - 180
    assert turned > 20  # Left with the camera along +Z turns toward +X: heading grows
    gaits = [x["gait"] for x in records]
    assert "run" in gaits[240:480]  # Shift held from 4 s to 7 s
    assert "jump" in gaits[420:]
    events = json.loads(r.stdout.strip().splitlines()[-1])["events"]
    assert "jump" in events and "arrived" in events and "standing" in events
    # the target is done when the character stands there, and it idles from then on
    done = 14 * 60 + next(i for i, x in enumerate(records[14 * 60 :]) if x["target"] is None)
    for x in records[done:]:
        assert math.hypot(x["root"][0], x["root"][2]) <= 0.5
        assert x["gait"] == "idle"


def test_releasing_shift_walks_again_within_two_seconds(default_graph):
    ctl = Controller(default_graph)
    gaits = []
    for i in range(round(9.0 * 60)):
        keys = {"up", "shift"} if i < 6 * 60 else {"up"}
        ctl.step(1 / 60, Command(frozenset(keys), None, 0.0))
        gaits.append(ctl.log_record()["gait"])
    assert "run" in gaits[: 6 * 60]
    assert "walk" in gaits[6 * 60 : 8 * 60]
    assert gaits[-1] == "walk"


# -- Shift and Space answer at once (issue 11, items 2 and 4) --------------------------------
STEADY = ControllerParams(max_expansions=400)  # with a still clock: the same on any machine


def _label_at(ctl: Controller) -> str:
    return ctl.graph.labels[int(ctl.graph.arrays["edge_label"][ctl.playhead.segment.edge])]


@pytest.mark.parametrize("run_s", [3.0, 3.4, 3.9, 4.5])
def test_releasing_shift_mid_run_walks_within_two_seconds_on_the_default_graph(default_graph,
                                                                               run_s):
    """Let go of Shift at several phases of the run: a walk edge plays within 2 s each time
    (a way out into walking leaves every half second of each run clip)."""
    ctl = Controller(default_graph, STEADY, clock=lambda: 0.0)
    drive(ctl, 2.0, keys={"up"})
    drive(ctl, run_s, keys={"up", "shift"})
    assert _label_at(ctl) == "run"
    for _ in range(round(2.0 * 60)):
        ctl.step(1 / 60, Command(frozenset({"up"})))
        if _label_at(ctl) == "walk":
            break
    assert _label_at(ctl) == "walk", f"still {_label_at(ctl)} 2 s after letting Shift go"


def test_holding_shift_runs_on_and_does_not_drop_back_to_walking(default_graph):
    """Shift's route leads into the run edges that go on into each other, not into a short
    run clip whose only way on is back into walking."""
    ctl = Controller(default_graph, STEADY, clock=lambda: 0.0)
    drive(ctl, 2.0, keys={"up"})
    labels = []
    for _ in range(round(7.0 * 60)):
        ctl.step(1 / 60, Command(frozenset({"up", "shift"})))
        labels.append(_label_at(ctl))
    first = labels.index("run")
    assert first < 90  # running within 1.5 s of pressing Shift (2.4 s before the bridges)
    assert "walk" not in labels[first:]


@pytest.mark.parametrize("walk_s", [2.5, 2.8, 3.1, 3.4])
def test_space_while_walking_takes_off_within_a_second_and_a_half(default_graph, walk_s):
    """Space while walking takes the quickest way into a jump's takeoff: a bridge from
    walking into the jump clip's approach, not a stop and the standing start."""
    ctl = Controller(default_graph, STEADY, clock=lambda: 0.0)
    walking = drive(ctl, walk_s, keys={"up"})
    assert _label_at(ctl) == "walk"
    pressed = ctl.time
    after = drive(ctl, 0.1, keys={"up", "space"}) + drive(ctl, 2.9, keys={"up"})
    jumps = [t for t, e in ctl.events if e == "jump"]
    assert jumps and jumps[0] - pressed <= 1.5
    # a flight, played on to its landing while Up is held (not cut short into walking)
    height = max(p.root[1] for p in walking[-60:])
    assert max(p.root[1] for p in after) > height + 0.15


def test_space_while_running_takes_off_within_three_seconds(default_graph):
    ctl = Controller(default_graph, STEADY, clock=lambda: 0.0)
    drive(ctl, 2.0, keys={"up"})
    drive(ctl, 3.0, keys={"up", "shift"})
    assert _label_at(ctl) == "run"
    pressed = ctl.time
    drive(ctl, 0.1, keys={"up", "shift", "space"})
    drive(ctl, 2.9, keys={"up", "shift"})
    jumps = [t for t, e in ctl.events if e == "jump"]
    assert jumps and jumps[0] - pressed <= 3.0


def test_a_jump_from_walking_flies_to_its_landing_before_walking_on(default_graph):
    """The input of a live window session (Up, Shift for 3.7 s, Space after walking again):
    steering, which prices jump edges, must not leave the jump clip at its takeoff for a
    cheaper way back to walking; the root rises above its walking height."""
    sc = parse_script({"duration": 10.5, "camera_heading": 0.0, "events": [
        {"t": 0.333333, "key": "up", "down": True}, {"t": 1.083333, "key": "shift", "down": True},
        {"t": 4.816667, "key": "shift", "down": False},
        {"t": 7.5, "key": "space", "down": True}, {"t": 7.583333, "key": "space", "down": False},
        {"t": 9.983333, "key": "up", "down": False}]})
    result = run_script(default_graph, sc, keep_records=True, record=False)
    heights = np.array([r["root"][1] for r in result.records])
    t = np.array([r["t"] for r in result.records])
    assert "jump" in [e for _, e in result.events]
    walking = heights[(t > 6.0) & (t < 7.5)].max()
    assert heights[t > 7.5].max() > walking + 0.15
