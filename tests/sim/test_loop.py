"""The fixed-step simulation shared by headless runs and the window: accumulator, ticks, log
and recording."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motiongraph.runtime.controller import Command
from motiongraph.sim.commands import ScriptPlayer
from motiongraph.sim.headless import run_script
from motiongraph.sim.loop import DT, FixedStep, Simulation
from motiongraph.sim.script import parse_script
from motiongraph.sim.ticklog import TickLog

WALK = parse_script({"duration": 1.0, "camera_heading": 0.0,
                     "events": [{"t": 0.0, "key": "up", "down": True}]})


class _Failing:
    """A command source that breaks at a given tick."""

    def __init__(self, at: int) -> None:
        self.at = at
        self.n = 0

    def command(self, t: float, camera_heading: float) -> Command:
        self.n += 1
        if self.n > self.at:
            raise RuntimeError("input device gone")
        return Command(frozenset({"up"}), None, camera_heading)


def test_fixed_step_runs_whole_ticks_and_keeps_the_remainder_for_interpolation():
    steps = FixedStep(dt=0.25)  # binary fractions: no rounding in the accumulator
    steps.add(0.625)
    assert list(steps.due()) == [0, 1]
    assert steps.alpha == 0.5
    steps.add(0.125)
    assert len(list(steps.due())) == 1
    assert steps.alpha == 0.0


def test_fixed_step_drops_the_backlog_at_the_catch_up_cap():
    steps = FixedStep(max_catch_up=5)
    steps.add(12 * DT)
    assert len(list(steps.due())) == 5
    assert steps.accumulated == 0.0
    assert list(steps.due()) == []


def test_fixed_step_rejects_a_bad_tick_or_cap():
    with pytest.raises(ValueError, match="dt must be > 0 seconds"):
        FixedStep(dt=0.0)
    with pytest.raises(ValueError, match="max_catch_up must be >= 1"):
        FixedStep(max_catch_up=0)


def test_simulation_tick_writes_one_log_line_and_one_recorded_frame_per_tick(
        default_graph, tmp_path):
    log = tmp_path / "run.jsonl"
    with Simulation(default_graph, ScriptPlayer(WALK), log_path=log, record=True) as sim:
        for _ in range(30):
            sim.tick(0.0)
        assert not log.exists()  # atomic: the log appears when the run ends
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    assert len(lines) == 30 == sim.recorded_ticks
    assert sim.time == pytest.approx(30 * DT)
    assert lines[-1]["t"] == pytest.approx(30 * DT)
    motion = sim.motion("walk")
    assert motion.num_frames == 30
    np.testing.assert_array_equal(motion.root_positions[-1], sim.controller.pose.root)


def test_a_failed_run_leaves_no_log(default_graph, tmp_path):
    log = tmp_path / "run.jsonl"
    with pytest.raises(RuntimeError, match="input device gone"):
        with Simulation(default_graph, _Failing(at=5), log_path=log) as sim:
            for _ in range(10):
                sim.tick(0.0)
    assert list(tmp_path.iterdir()) == []


def test_a_followed_log_can_be_read_while_the_run_goes_on(default_graph, tmp_path):
    log = tmp_path / "live.jsonl"
    sim = Simulation(default_graph, ScriptPlayer(WALK), deterministic=False, log_path=log,
                     follow_log=True)
    for _ in range(3):
        sim.tick(0.0)
    assert len(log.read_text().splitlines()) == 3
    sim.close()
    sim.close()  # idempotent
    assert len(log.read_text().splitlines()) == 3


def test_annotate_adds_fields_to_the_tick_record(default_graph):
    seen = []

    def annotate(record: dict, command: Command, pose) -> None:
        record["keys"] = sorted(command.keys)
        seen.append(pose.root.copy())

    sim = Simulation(default_graph, ScriptPlayer(WALK), keep_records=True)
    sim.tick(0.0, annotate)
    assert sim.records[0]["keys"] == ["up"]
    np.testing.assert_array_equal(seen[0], sim.controller.pose.root)


def test_reset_restarts_the_character_but_keeps_the_recording(default_graph):
    sim = Simulation(default_graph, ScriptPlayer(WALK), record=True)
    start = sim.controller.pose.root.copy()
    for _ in range(20):
        sim.tick(0.0)
    sim.reset()
    assert sim.ticks == 0 and sim.time == 0.0
    np.testing.assert_array_equal(sim.controller.pose.root, start)
    assert sim.recorded_ticks == 20


def test_interpolated_positions_run_from_the_previous_tick_to_the_latest(default_graph):
    sim = Simulation(default_graph, ScriptPlayer(WALK))
    for _ in range(10):
        sim.tick(0.0)
    before, after = sim.previous_positions, sim.controller.pose.positions
    np.testing.assert_array_equal(sim.interpolated_positions(0.0), before)
    np.testing.assert_array_equal(sim.interpolated_positions(1.0), after)
    np.testing.assert_allclose(sim.interpolated_positions(0.5), (before + after) / 2)


def test_deterministic_runs_repeat_exactly(default_graph):
    a = Simulation(default_graph, ScriptPlayer(WALK), keep_records=True)
    b = Simulation(default_graph, ScriptPlayer(WALK), keep_records=True)
    for _ in range(60):
        a.tick(0.0)
        b.tick(0.0)
    strip = [{k: v for k, v in r.items() if k != "search_ms"} for r in a.records]
    assert strip == [{k: v for k, v in r.items() if k != "search_ms"} for r in b.records]


def test_run_script_is_a_simulation_ticked_for_the_script_duration(default_graph, tmp_path):
    result = run_script(default_graph, WALK, log_path=tmp_path / "walk.jsonl",
                        keep_records=True)
    sim = Simulation(default_graph, ScriptPlayer(WALK), keep_records=True)
    for _ in range(60):
        sim.tick(0.0)
    assert result.ticks == 60 and result.motion.name == "walk"
    assert all(r["search_ms"] == 0.0 for r in result.records)
    assert [r["root"] for r in result.records] == [r["root"] for r in sim.records]


def test_script_player_camera_event_overrides_the_offered_heading():
    script = parse_script({"duration": 1.0, "events": [
        {"t": 0.0, "key": "up"}, {"t": 0.5, "camera_heading": 90.0},
        {"t": 0.5, "click": [1.0, 2.0]}]})
    player = ScriptPlayer(script)
    first = player.command(0.0, 0.25)
    assert first.camera_heading == 0.25 and first.keys == {"up"} and first.click is None
    later = player.command(0.5, 0.25)
    assert later.camera_heading == pytest.approx(np.pi / 2) and later.click == (1.0, 2.0)
    assert player.command(0.6, 0.25).click is None  # a click lasts one tick


def test_tick_log_writes_compact_json_lines(tmp_path):
    path = tmp_path / "x.jsonl"
    with TickLog(path) as log:
        log.write({"t": 0.0, "root": [1, 2]})
        log.write({"t": 0.5})
    assert path.read_bytes() == b'{"t":0.0,"root":[1,2]}\n{"t":0.5}\n'


def test_a_log_write_error_names_the_log_not_its_temporary_file(tmp_path):
    path = tmp_path / "run.jsonl"

    class _Full:
        def write(self, text: str) -> int:
            raise OSError(28, "No space left on device")

    log = TickLog(path)
    log._file.close()
    log._file = _Full()
    with pytest.raises(OSError, match="No space left") as info:
        log.write({"t": 0.0})
    assert info.value.filename == str(path)
