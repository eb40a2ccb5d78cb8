"""Per-frame labels in the build: the manifest's label wins, clips without one are labelled
from their motion, clip edges split where the label changes, and mginfo reports each
label's seconds and whether walking reaches it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from motiongraph.build.clipset import load_clipset
from motiongraph.build.manifest import read_manifest
from motiongraph.build.pipeline import BuildParams, build, specs_from_paths
from motiongraph.cli.info import graph_summary, main
from motiongraph.core.graphschema import CLIP, check_graph
from motiongraph.runtime.graph import MotionGraph
from tests.paths import MOCAP

CMU = MOCAP / "cmu16"
#: A standing jump, two walks, a walk that stops, two runs (CMU subject 16).
CLIPS = ("16_01", "16_15", "16_16", "16_33", "16_35", "16_36")


def copy_clips(folder: Path, clips: tuple[str, ...] = CLIPS) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(CMU / "16.asf", folder)
    for name in clips:
        shutil.copy(CMU / f"{name}.amc", folder)
    return folder


def write_manifest(folder: Path, entries: list[tuple[str, str | None]]) -> Path:
    lines = ['skeleton = "16.asf"', "fps = 120"]
    for name, label in entries:
        lines += ["[[clip]]", f'file = "{name}.amc"']
        if label is not None:
            lines.append(f'label = "{label}"')
    path = folder / "clips.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def auto_build(tmp_path_factory):
    """The clips given as a folder (no manifest), built at 30 Hz."""
    folder = copy_clips(tmp_path_factory.mktemp("clips"))
    out = folder.parent / "auto.bin"
    specs = specs_from_paths([folder], asf=None, fps=120.0)
    result = build(specs, BuildParams(), out)
    return result, out


def test_a_manifest_label_is_every_frame_of_its_clip(tmp_path):
    folder = copy_clips(tmp_path, ("16_01", "16_15"))
    # 16_01 stands, jumps and stands; the manifest calls all of it 'hop'
    specs = read_manifest(write_manifest(folder, [("16_01", "hop"), ("16_15", "walk")]))
    clips = load_clipset(specs, 30.0)
    assert clips.labels == ("hop", "walk")
    got = clips.frame_label_names()
    assert set(got[clips.starts[0] : clips.stops[0]]) == {"hop"}
    assert set(got[clips.starts[1] : clips.stops[1]]) == {"walk"}


def test_a_manifest_clip_without_a_label_or_with_auto_is_labelled_from_its_motion(tmp_path):
    folder = copy_clips(tmp_path, ("16_01", "16_15"))
    for label in (None, "auto"):
        specs = read_manifest(write_manifest(folder, [("16_01", label), ("16_15", "walk")]))
        clips = load_clipset(specs, 30.0)
        jump = clips.frame_label_names()[clips.starts[0] : clips.stops[0]]
        # standing, then the jump, then standing again
        assert [k for k, _ in _runs(jump)] == ["stand", "jump", "stand"]
        assert clips.clip_labels == ("auto", "walk")


def _runs(names: np.ndarray) -> list[tuple[str, int]]:
    cut = np.flatnonzero(names[1:] != names[:-1]) + 1
    lo = np.concatenate([[0], cut])
    hi = np.concatenate([cut, [len(names)]])
    return [(str(names[a]), int(b - a)) for a, b in zip(lo, hi, strict=True)]


def test_clips_without_a_manifest_get_labels_found_in_the_motion_not_their_names(auto_build):
    result, _ = auto_build
    clips = result.clips
    assert set(clips.clip_labels) == {"auto"}
    names = clips.frame_label_names()
    by_clip = {n: names[a:b] for n, a, b in zip(clips.clip_names, clips.starts, clips.stops,
                                                 strict=True)}
    assert {"stand", "walk", "run", "jump"} <= set(clips.labels)
    assert "jump" in set(by_clip["16_01"])
    assert set(by_clip["16_15"]) == {"walk"}
    assert set(by_clip["16_35"]) == {"run"}
    # the walk that stops ends standing
    assert [k for k, _ in _runs(by_clip["16_33"])] == ["walk", "stand"]


def test_every_clip_edge_plays_frames_of_one_label_and_carries_it(auto_build):
    result, out = auto_build
    clips, full = result.clips, result.full
    # before pruning: a node sits where 16_01's label changes, so stand, jump, stand are
    # edges of their own
    c = clips.clip_names.index("16_01")
    mine = (full.edge_kind == CLIP) & (full.edge_frame >= clips.starts[c]) & (
        full.edge_frame < clips.stops[c])
    for f0, n in zip(full.edge_frame[mine], full.edge_length[mine], strict=True):
        assert len(set(clips.frame_labels[f0 : f0 + n].tolist())) == 1
    played = {clips.labels[clips.frame_labels[f]] for f in full.edge_frame[mine]}
    assert played == {"stand", "jump"}
    # in the file: each clip edge's label is that of every frame it plays
    g = MotionGraph.load(out)
    a = g.arrays
    for e in np.flatnonzero(a["edge_kind"] == CLIP):
        f0, n = int(a["edge_frame"][e]), int(a["edge_length"][e])
        assert set(a["frame_label"][f0 : f0 + n].tolist()) == {int(a["edge_label"][e])}
    assert all(c["labels_from"] == "motion" for c in g.meta["clips"])


def test_a_clip_edge_across_a_label_change_is_refused_by_the_schema(auto_build):
    _, out = auto_build
    g = MotionGraph.load(out)
    arrays = {k: np.array(v) for k, v in g.arrays.items()}
    a = arrays
    e = int(np.flatnonzero((a["edge_kind"] == CLIP) & (a["edge_length"] > 2))[0])
    f0 = int(a["edge_frame"][e])
    other = (int(a["frame_label"][f0]) + 1) % len(g.labels)
    a["frame_label"][f0 + 1] = other
    from motiongraph.core.errors import GraphFileError

    with pytest.raises(GraphFileError, match=f"clip edge {e} plays frames of more than one"):
        check_graph(arrays, g.meta, "g.bin")


def test_stats_give_each_labels_seconds_and_reachability_from_walking(auto_build):
    result, _ = auto_build
    labels = result.stats["labels"]
    fps = result.clips.fps
    total = sum(d["seconds"] for d in labels.values())
    assert total == pytest.approx(result.clips.num_frames / fps)
    for d in labels.values():
        assert d["seconds_kept"] <= d["seconds"]
        assert d["seconds"] == pytest.approx(d["frames"] / fps)
        assert d["from_walk"] is d["reachable"]  # the pruned graph is strongly connected
    assert labels["walk"]["from_walk"] is True


def test_mginfo_prints_label_seconds_and_reachability_from_walking(auto_build, capsys):
    result, out = auto_build
    assert main([str(out)]) == 0
    text = capsys.readouterr().out
    for lab, d in result.stats["labels"].items():
        line = next(x for x in text.splitlines() if x.strip().startswith(f"{lab}:"))
        assert f"{d['seconds_kept']:.1f} s kept of" in line
        assert f"of {d['seconds']:6.1f} s" in line
        want = "reachable from walking" if d["from_walk"] else "NOT reachable from walking"
        assert line.endswith(want)
    info = graph_summary(str(out))
    assert main([str(out), "--json"]) == 0
    back = json.loads(capsys.readouterr().out)
    assert back["label_seconds"] == info["label_seconds"]
    assert set(info["label_seconds"]) == set(result.stats["labels"])


def test_a_graph_written_before_frame_labels_loads_with_its_clip_labels(auto_build):
    _, out = auto_build
    g = MotionGraph.load(out)
    arrays = {k: np.array(v) for k, v in g.arrays.items() if k != "frame_label"}
    old = MotionGraph.from_arrays(arrays, g.meta)
    want = g.arrays["clip_label"][g.arrays["frame_clip"]]
    assert np.array_equal(old.arrays["frame_label"], want)
