"""Clip manifests: paths confined to the manifest's folder unless allowed, and no file is
read or quoted unless it is named as a mocap file."""

from __future__ import annotations

import os
import shutil

import pytest

from motiongraph.build.manifest import read_manifest
from motiongraph.build.pipeline import specs_from_paths
from motiongraph.cli import build
from motiongraph.core.errors import FormatError
from tests.paths import MOCAP

SECRET = "root:x:0:0:secret line that must never be printed"


@pytest.fixture
def layout(tmp_path):
    """``sets/set.toml`` beside ``sets/cmu/`` (a skeleton and a clip), and files outside."""
    sets = tmp_path / "sets"
    (sets / "cmu").mkdir(parents=True)
    shutil.copy(MOCAP / "cmu16" / "16.asf", sets / "cmu" / "16.asf")
    shutil.copy(MOCAP / "cmu16" / "16_15.amc", sets / "cmu" / "16_15.amc")
    outside = tmp_path / "outside"
    outside.mkdir()
    shutil.copy(MOCAP / "cmu16" / "16_16.amc", outside / "16_16.amc")
    (tmp_path / "passwd").write_text(SECRET + "\n")
    (outside / "passwd.amc").write_text(SECRET + "\n")
    return sets


def _manifest(sets, clip: str, skeleton: str = "cmu/16.asf"):
    path = sets / "set.toml"
    path.write_text(f'skeleton = "{skeleton}"\nfps = 120\n[[clip]]\nfile = "{clip}"\n'
                    'label = "walk"\n')
    return path


def test_a_manifest_inside_its_folder_reads(layout):
    specs = read_manifest(_manifest(layout, "cmu/16_15.amc"))
    assert [s.path.name for s in specs] == ["16_15.amc"]
    assert specs[0].asf == layout / "cmu" / "16.asf"


@pytest.mark.parametrize("clip", ["../outside/16_16.amc", "{abs}/outside/16_16.amc",
                                  "cmu/../../outside/16_16.amc"])
def test_a_clip_outside_the_manifest_folder_is_refused(layout, clip):
    clip = clip.format(abs=layout.parent)
    with pytest.raises(FormatError, match=r"inside the manifest's folder.*allow-outside-paths"):
        read_manifest(_manifest(layout, clip))


def test_a_skeleton_outside_the_manifest_folder_is_refused(layout):
    shutil.copy(layout / "cmu" / "16.asf", layout.parent / "outside" / "16.asf")
    with pytest.raises(FormatError, match="inside the manifest's folder for the skeleton"):
        read_manifest(_manifest(layout, "cmu/16_15.amc", skeleton="../outside/16.asf"))


def test_a_symlink_that_leaves_the_folder_is_refused(layout):
    os.symlink(layout.parent / "outside" / "16_16.amc", layout / "cmu" / "link.amc")
    with pytest.raises(FormatError, match="inside the manifest's folder"):
        read_manifest(_manifest(layout, "cmu/link.amc"))


def test_outside_paths_are_read_when_allowed(layout):
    specs = read_manifest(_manifest(layout, "../outside/16_16.amc"), allow_outside=True)
    assert specs[0].path.resolve() == (layout.parent / "outside" / "16_16.amc").resolve()


@pytest.mark.parametrize("clip", ["../passwd", "{abs}/passwd", "cmu/16.asf", "cmu/notes.txt"])
def test_a_file_that_is_not_a_clip_is_refused_by_name_not_read(layout, clip):
    clip = clip.format(abs=layout.parent)
    with pytest.raises(FormatError, match=r"a \.amc or \.bvh file for clip 1") as exc:
        read_manifest(_manifest(layout, clip), allow_outside=True)
    assert "secret" not in str(exc.value)


def test_mgbuild_never_prints_a_line_of_a_file_outside_the_manifest(layout, capsys, tmp_path):
    manifest = _manifest(layout, "../outside/passwd.amc")
    code = build.main(["-q", "-o", str(tmp_path / "g.bin"), str(manifest)])
    assert code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--allow-outside-paths" in err
    assert "secret" not in err


def test_mgbuild_allow_outside_paths_reads_a_clip_outside(layout, tmp_path):
    shutil.copy(MOCAP / "cmu16" / "16_17.amc", layout.parent / "outside" / "16_17.amc")
    path = layout / "set.toml"
    path.write_text('skeleton = "cmu/16.asf"\nfps = 120\n'
                    '[[clip]]\nfile = "cmu/16_15.amc"\nlabel = "walk"\n'
                    '[[clip]]\nfile = "../outside/16_16.amc"\nlabel = "walk"\n'
                    '[[clip]]\nfile = "../outside/16_17.amc"\nlabel = "walk"\n')
    out = tmp_path / "g.bin"
    assert build.main(["-q", "-o", str(out), str(path)]) == 2
    assert not out.exists()
    assert build.main(["-q", "-o", str(out), "--allow-outside-paths", str(path)]) == 0
    assert out.exists()


def test_an_asf_option_that_is_not_a_skeleton_is_refused_before_reading(tmp_path):
    (tmp_path / "passwd").write_text(SECRET + "\n")
    with pytest.raises(FormatError, match=r"an \.asf skeleton for --asf") as exc:
        specs_from_paths([str(MOCAP / "cmu16" / "16_15.amc")], str(tmp_path / "passwd"), None)
    assert "secret" not in str(exc.value)


@pytest.mark.parametrize("fps", ["nan", "inf", "-inf", "0", "-120", "1e6", "true", '"120"'])
def test_a_manifest_fps_that_is_not_a_finite_rate_is_refused(layout, fps):
    path = layout / "set.toml"
    path.write_text(f'fps = {fps}\n[[clip]]\nfile = "cmu/16_15.amc"\n')
    with pytest.raises(FormatError, match=r"fps = a number from 1 to 1000 Hz"):
        read_manifest(path)


@pytest.mark.parametrize(("key", "value"), [("first", "true"), ("last", "false"),
                                            ("first", "0"), ("last", "1.5")])
def test_a_manifest_trim_that_is_not_a_frame_number_is_refused(layout, key, value):
    path = layout / "set.toml"
    path.write_text(f'skeleton = "cmu/16.asf"\n[[clip]]\nfile = "cmu/16_15.amc"\n{key} = {value}\n')
    with pytest.raises(FormatError, match=f"{key} = a frame number"):
        read_manifest(path)


# -- segments and per-clip skeletons --------------------------------------------------------

def _seg_manifest(tmp_path, segments: str, extra: str = ""):
    import shutil

    from tests.paths import DATA, MOCAP

    for src in (MOCAP / "cmu16" / "16.asf", MOCAP / "cmu16" / "16_35.amc",
                DATA / "127.asf", DATA / "127_03_walk60.amc"):
        shutil.copy(src, tmp_path / src.name)
    m = tmp_path / "m.toml"
    m.write_text(
        'skeleton = "16.asf"\nfps = 120\n'
        '[[clip]]\nfile = "16_35.amc"\nlabel = "run"\n' + segments + "\n"
        '[[clip]]\nfile = "127_03_walk60.amc"\nskeleton = "127.asf"\nlabel = "walk"\n' + extra)
    return m


def test_segments_give_their_frames_their_own_label(tmp_path):
    from motiongraph.build.clipset import load_clipset
    from motiongraph.build.manifest import Segment, read_manifest

    specs = read_manifest(_seg_manifest(
        tmp_path, 'segments = [{ first = 41, last = 80, label = "stride" }]'))
    assert specs[0].segments == (Segment(41, 80, "stride"),)
    assert specs[1].asf.name == "127.asf"
    clips = load_clipset(specs, 30.0, min_frames=4)
    names = clips.frame_label_names()
    run = names[: clips.stops[0]]
    # 120 Hz source frames 41..80 are table frames 10..19 at 30 Hz (source 41, 45, ..., 77)
    assert [i for i, n in enumerate(run) if n == "stride"] == list(range(10, 20))
    assert set(run[:10]) == set(run[20:]) == {"run"}
    assert set(names[clips.starts[1]:]) == {"walk"}
    assert set(clips.label_names) == {"run", "stride", "walk"}


@pytest.mark.parametrize("segments, found", [
    ('segments = [{ first = 10, last = 5, label = "x" }]', "10..5"),
    ('segments = [{ first = 1, last = 9, label = "x" }, { first = 5, last = 12, label = "y" }]',
     "1..9 and 5..12"),
    ('segments = [{ first = 1, last = 9, label = "auto" }]', "'auto'"),
    ('segments = [{ first = 1, label = "x" }]', "{'first': 1"),
    ('segments = "1-9"', "'1-9'"),
])
def test_bad_segments_are_one_clear_error(tmp_path, segments, found):
    from motiongraph.build.manifest import read_manifest
    from motiongraph.core.errors import FormatError

    with pytest.raises(FormatError) as e:
        read_manifest(_seg_manifest(tmp_path, segments))
    assert found in str(e.value) and "clip 1" in str(e.value)
    assert "\n" not in str(e.value)
