"""mgplay's command line: numbers checked as they are parsed, outputs checked before the run."""

from __future__ import annotations

import json
import os
import stat

import pytest

from game.play.main import main
from motiongraph.sim.script import parse_script

WALK = {"duration": 0.5, "camera_heading": 0.0, "events": [{"t": 0.0, "key": "up"}]}


@pytest.fixture
def script(tmp_path):
    path = tmp_path / "walk.json"
    path.write_text(json.dumps(WALK))
    return path


@pytest.mark.parametrize(("option", "value", "message"), [
    ("--duration", "nan", "--duration: expected above 0 and at most 86400 seconds"),
    ("--duration", "-5", "--duration: expected above 0 and at most 86400 seconds"),
    ("--duration", "inf", "--duration: expected above 0 and at most 86400 seconds"),
    ("--duration", "1e12", "--duration: expected above 0 and at most 86400 seconds"),
    ("--turn-assist", "nan", "--turn-assist: expected 0 to 720 degrees per s"),
    ("--turn-assist", "-1", "--turn-assist: expected 0 to 720 degrees per s"),
    ("--screenshot-every", "-1", "--screenshot-every: expected 0 to 1000000 frames"),
    ("--screenshot-every", "2.5", "--screenshot-every: expected a whole number"),
    ("--size", "10x10", "--size: 10x10: width and height must be 64 to 16384 pixels"),
    ("--size", "wide", "--size: expects WIDTHxHEIGHT"),
])
def test_a_bad_number_is_refused_at_parse_time_in_one_line(capsys, option, value, message):
    with pytest.raises(SystemExit) as info:
        main(["--headless", "--script", "never-read.json", option, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("mgplay: error:")


@pytest.mark.parametrize("option", ["--log", "--record", "--save-script", "--stats"])
def test_an_output_in_a_missing_folder_fails_before_the_run(tmp_path, capsys, script, option):
    target = tmp_path / "nowhere" / ("out.bvh" if option == "--record" else "out.json")
    # the graph is never loaded: the output is refused first
    code = main([str(tmp_path / "no-graph.bin"), "--headless", "--script", str(script),
                 option, str(target)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and f"{option} {target}: the folder" in err
    assert "does not exist" in err


def test_a_record_with_an_unknown_extension_fails_before_the_run(tmp_path, capsys, script):
    code = main([str(tmp_path / "no-graph.bin"), "--headless", "--script", str(script),
                 "--record", str(tmp_path / "out.fbx")])
    assert code == 2
    assert "expected a .bvh or .amc file, found '.fbx'" in capsys.readouterr().err


def test_a_folder_as_the_log_fails_before_the_run(tmp_path, capsys, script):
    code = main([str(tmp_path / "no-graph.bin"), "--headless", "--script", str(script),
                 "--log", str(tmp_path)])
    assert code == 2
    assert f"--log {tmp_path}: is a folder" in capsys.readouterr().err


def test_a_deeply_nested_script_is_one_line_and_exit_2(tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 50_000 + "]" * 50_000)
    code = main([str(tmp_path / "no-graph.bin"), "--headless", "--script", str(deep)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "levels deep" in err


def test_headless_outputs_get_the_umask_mode(default_graph_path, tmp_path, capsys, script):
    old = os.umask(0o022)
    try:
        code = main([str(default_graph_path), "--headless", "--script", str(script),
                     "--log", str(tmp_path / "run.jsonl"), "--record", str(tmp_path / "run.bvh"),
                     "--save-script", str(tmp_path / "again.json")])
    finally:
        os.umask(old)
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["ticks"] == 30 and len(summary["final_root"]) == 3
    for name in ("run.jsonl", "run.bvh", "again.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644
    assert len((tmp_path / "run.jsonl").read_text().splitlines()) == 30
    saved = parse_script(json.loads((tmp_path / "again.json").read_text()))
    assert saved.duration == 0.5
