"""Tests of the AMC frame rate: written in a header comment, read back, overridden."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motiongraph.cli.convert import main as mgconvert
from motiongraph.core.errors import FormatError
from motiongraph.core.resample import resample
from motiongraph.mocap.amc import CMU_FPS, read_amc
from motiongraph.mocap.amc_writer import write_amc
from motiongraph.mocap.bvh import read_bvh
from motiongraph.mocap.load import load_motion
from tests.paths import DATA, ROOT

TURN_AMC = (DATA / "turn.amc").read_text()
BVH = ROOT / "assets" / "mocap" / "bvh" / "16_15.bvh"


def with_header(tmp_path: Path, header: str) -> Path:
    """turn.amc with ``header`` lines before its own, beside a copy of turn.asf."""
    (tmp_path / "turn.asf").write_text((DATA / "turn.asf").read_text())
    p = tmp_path / "turn.amc"
    p.write_text(header + TURN_AMC)
    return p


@pytest.fixture(scope="module")
def walk_30(tmp_path_factory) -> Path:
    """The first second of 16_15.bvh resampled to 30 Hz and written as BVH."""
    from motiongraph.mocap.bvh_writer import write_bvh

    m = read_bvh(BVH)
    out = tmp_path_factory.mktemp("walk") / "walk30.bvh"
    write_bvh(out, resample(m.slice(0, 121), 30.0))
    return out


def test_the_writer_records_the_rate_in_a_header_comment(tmp_path, walk_30):
    m = read_bvh(walk_30)
    write_amc(tmp_path / "w.amc", m, tmp_path / "w.asf")
    head = (tmp_path / "w.amc").read_text().split("\n")[:4]
    assert head == ["#!OML:ASF w.asf", "# motiongraph: fps 30", ":FULLY-SPECIFIED", ":DEGREES"]
    assert read_amc(tmp_path / "w.amc", tmp_path / "w.asf").fps == 30.0


def test_an_odd_rate_reads_back_as_the_same_float(tmp_path, walk_30):
    m = resample(read_bvh(walk_30), 1 / 0.0333)
    write_amc(tmp_path / "w.amc", m, tmp_path / "w.asf")
    assert read_amc(tmp_path / "w.amc", tmp_path / "w.asf").fps == m.fps


def test_a_comment_after_the_first_frame_is_not_a_rate(tmp_path):
    lines = TURN_AMC.split("\n")
    body = lines.index("1")
    text = "\n".join([*lines[: body + 1], "# motiongraph: fps 30", *lines[body + 1:]])
    p = with_header(tmp_path, "")
    p.write_text(text)
    assert read_amc(p, tmp_path / "turn.asf").fps == CMU_FPS


def test_without_a_comment_the_rate_is_cmus(tmp_path):
    p = with_header(tmp_path, "#!OML:ASF turn.asf\n")
    assert read_amc(p, tmp_path / "turn.asf").fps == CMU_FPS == 120.0


def test_an_explicit_rate_overrides_the_comment(tmp_path):
    p = with_header(tmp_path, "# motiongraph: fps 30\n")
    assert read_amc(p, tmp_path / "turn.asf").fps == 30.0
    assert read_amc(p, tmp_path / "turn.asf", fps=60.0).fps == 60.0
    assert load_motion(p).fps == 30.0
    assert load_motion(p, fps=24.0).fps == 24.0


def test_the_comment_is_read_whatever_its_spacing_and_case(tmp_path):
    p = with_header(tmp_path, "#MotionGraph:  FPS   25.5\n")
    assert read_amc(p, tmp_path / "turn.asf").fps == 25.5


@pytest.mark.parametrize(("comment", "found"), [
    ("# motiongraph: fps", "nothing"),
    ("# motiongraph: fps thirty", "'thirty'"),
    ("# motiongraph: fps 30 Hz", "30 Hz"),
    ("# motiongraph: fps 0", "0"),
    ("# motiongraph: fps 1e9", "1e9"),
    ("# motiongraph: fps nan", "'nan'"),
])
def test_a_malformed_rate_comment_names_the_line(tmp_path, comment, found):
    p = with_header(tmp_path, ":FULLY-SPECIFIED\n" + comment + "\n")
    with pytest.raises(FormatError, match=r"turn\.amc:2: expected .*frame rate") as exc:
        read_amc(p, tmp_path / "turn.asf")
    assert found in str(exc.value)


def test_bvh_at_30_fps_to_amc_and_back_keeps_30_fps(tmp_path, walk_30, capsys):
    src = read_bvh(walk_30)
    assert mgconvert([str(walk_30), "-o", str(tmp_path / "w.amc")]) == 0
    assert mgconvert([str(tmp_path / "w.amc"), "-o", str(tmp_path / "back.bvh")]) == 0
    back = read_bvh(tmp_path / "back.bvh")
    assert back.fps == 30.0 and back.num_frames == src.num_frames == 31
    names = src.skeleton.names  # (the AMC adds connector bones; compare the BVH's joints)
    pb = back.positions()[:, [back.skeleton.index(n) for n in names]]
    assert np.max(np.abs(pb - src.positions())) < 1e-5
    assert "31 frames at 30 fps (1.000 s)" in capsys.readouterr().out


def test_mgconvert_amc_fps_overrides_the_comment(tmp_path, walk_30):
    assert mgconvert([str(walk_30), "-o", str(tmp_path / "w.amc")]) == 0
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.convert", str(tmp_path / "w.amc"),
                        "-o", str(tmp_path / "fast.bvh"), "--amc-fps", "120"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert read_bvh(tmp_path / "fast.bvh").fps == 120.0
