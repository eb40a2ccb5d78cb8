"""``mgsynth --control``: the option parses, bad values and misuse are one line with exit
status 2, a graph without policies asked for the policy says so, and the same inputs give
the same file byte for byte."""

from __future__ import annotations

import json

import pytest

from motiongraph.cli import synth
from motiongraph.core.graphfile import write_graph_file
from motiongraph.sim.pathfollow import CONTROLS
from motiongraph.sim.pathsets import zigzag


@pytest.fixture
def path_file(tmp_path):
    """A 45° zigzag of two 3 m legs."""
    p = tmp_path / "zigzag.json"
    p.write_text(json.dumps({"points": zigzag(45, 3.0, legs=2).tolist()}))
    return p


@pytest.fixture(scope="module")
def bare_graph_path(bare_graph, tmp_path_factory):
    """The bundled graph written without its steering policies."""
    out = tmp_path_factory.mktemp("bare") / "bare.bin"
    write_graph_file(out, dict(bare_graph.arrays), dict(bare_graph.meta))
    return out


def test_the_cli_names_the_controllers_of_path_following():
    assert synth.CONTROLS == CONTROLS


@pytest.mark.parametrize("control", CONTROLS)
def test_control_parses_each_controller(control):
    args = synth.build_parser().parse_args(["g.bin", "--path", "p.json", "--control", control,
                                            "-o", "o.bvh"])
    assert args.control == control


def test_control_defaults_to_none_which_follow_path_resolves():
    args = synth.build_parser().parse_args(["g.bin", "--path", "p.json", "-o", "o.bvh"])
    assert args.control is None and args.turn_assist is None


@pytest.mark.parametrize(("argv", "needle"), [
    (["--path", "p.json", "--control", "astar"], "invalid choice: 'astar'"),
    (["--path", "p.json", "--control", ""], "--control"),
    (["--random", "5", "--control", "policy"], "--control needs --path"),
])
def test_a_bad_control_is_one_line_and_exit_2(capsys, tmp_path, argv, needle):
    out = tmp_path / "o.bvh"
    with pytest.raises(SystemExit) as exc:
        synth.main(["missing.bin", *argv, "-o", str(out)])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mgsynth: error: ") and needle in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("control", ["policy", "hybrid"])
def test_the_policy_on_a_graph_without_policies_is_one_clear_line(capsys, tmp_path, path_file,
                                                                 bare_graph_path, control):
    out = tmp_path / "o.bvh"
    code = synth.main([str(bare_graph_path), "--path", str(path_file), "--control", control,
                       "-o", str(out)])
    assert code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f"mgsynth: error: {bare_graph_path}: --control {control} needs")
    assert "--control search" in lines[0]
    assert not out.exists()


def test_a_graph_without_policies_follows_by_search_by_default(capsys, tmp_path, path_file,
                                                              bare_graph_path):
    out = tmp_path / "o.bvh"
    assert synth.main([str(bare_graph_path), "--path", str(path_file), "-o", str(out)]) == 0
    assert "by search:" in capsys.readouterr().out and out.exists()


@pytest.mark.parametrize("control", [None, "search", "hybrid"])
def test_the_same_inputs_give_a_byte_identical_file(capsys, tmp_path, path_file,
                                                    default_graph_path, control):
    extra = [] if control is None else ["--control", control]
    files = []
    for name in ("a.bvh", "b.bvh"):
        out = tmp_path / name
        assert synth.main([str(default_graph_path), "--path", str(path_file), *extra,
                           "-o", str(out)]) == 0
        files.append(out.read_bytes())
    said = capsys.readouterr().out
    assert f"by {control or 'policy'}:" in said
    assert files[0] == files[1] and len(files[0]) > 1000
