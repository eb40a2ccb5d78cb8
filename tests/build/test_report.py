"""mgbuild --report: the image, its panels and its path checks."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from motiongraph.build.manifest import ClipSpec
from motiongraph.build.pipeline import BuildParams, build
from motiongraph.build.report import (
    kept_transitions,
    report_figure,
    report_format,
    write_report,
)
from motiongraph.build.transitions import TransitionParams
from motiongraph.core.errors import BuildError
from motiongraph.core.graphschema import CLIP
from tests.paths import MOCAP

CLIPS = (("16_15", "walk"), ("16_16", "walk"), ("16_35", "run"), ("16_36", "run"))


@pytest.fixture(scope="module")
def result():
    """A build of two walks and two runs, labelled, with bridges: these walks and runs
    come no closer than 18 cm, so bridges are allowed up to 20 cm."""
    asf = MOCAP / "cmu16" / "16.asf"
    specs = [ClipSpec(path=MOCAP / "cmu16" / f"{n}.amc", label=lab, asf=asf) for n, lab in CLIPS]
    return build(specs, BuildParams(transitions=TransitionParams(bridge_max_m=0.2)), None)


def run_build(*args: str) -> subprocess.CompletedProcess:
    clips = [str(MOCAP / "cmu16" / f"{n}.amc") for n in ("16_15", "16_16")]
    return subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-q", *args, *clips],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize(("name", "fmt"), [("r.png", "png"), ("r.JPG", "jpeg"),
                                           ("a/b.jpeg", "jpeg")])
def test_report_format_follows_the_extension(name, fmt):
    assert report_format(name) == fmt


@pytest.mark.parametrize(("name", "found"), [("r.gif", "'.gif'"), ("report", "no extension")])
def test_other_report_formats_are_refused_naming_the_path(name, found):
    with pytest.raises(BuildError, match=rf"--report {name}: expected a \.png or \.jpg file, "
                                         rf"found {found}"):
        report_format(name)


def test_kept_transitions_are_those_left_after_pruning_cheapest_first(result):
    kept = kept_transitions(result)
    graph = result.graph
    on_graph = np.unique(graph.edge_transition[graph.edge_kind != CLIP])
    np.testing.assert_array_equal(np.sort(kept["index"]), on_graph)
    cost = result.search.transitions.cost[kept["index"]]
    assert np.all(np.diff(cost) >= 0)
    assert len(kept["index"]) < len(result.search.transitions)  # some were pruned away
    # bridges join walk and run above the threshold; the rest are under their label's
    assert kept["bridge"].any()
    assert np.all(cost[kept["bridge"]] >= result.search.threshold_m)
    limits = max(result.search.label_threshold_m.values())
    assert np.all(cost[~kept["bridge"]] < limits)


def test_the_histogram_counts_kept_transitions_and_draws_the_threshold(result):
    fig = report_figure(result)
    kept = kept_transitions(result)
    hist = fig.axes[2]  # distance image, its colour bar, the histogram
    n_br = int(kept["bridge"].sum())
    assert hist.get_title() == (f"{len(kept['index'])} transitions kept, {n_br} of them "
                                f"bridges ({len(result.search.transitions)} found)")
    thr = result.search.threshold_m * 100
    lines = [ln for ln in hist.get_lines() if ln.get_label().startswith("threshold")]
    assert len(lines) == 1 and lines[0].get_xdata()[0] == pytest.approx(thr)
    assert lines[0].get_label() == f"threshold {thr:.1f} cm"


def test_the_distance_image_is_labelled_with_clip_and_label_names(result):
    fig = report_figure(result)
    image = fig.axes[0]
    assert [t.get_text() for t in image.get_xticklabels()] == [n for n, _ in CLIPS]
    assert [t.get_text() for t in image.get_yticklabels()] == [n for n, _ in CLIPS]
    texts = {t.get_text() for ax in fig.axes for t in ax.get_xticklabels()}
    assert {"walk", "run"} <= texts  # on the image's top axis
    legend = [t.get_text() for t in image.get_legend().get_texts()]
    assert any(t.startswith("kept transitions (") for t in legend)
    assert any(t.startswith("bridges (") for t in legend)


def test_the_bottom_row_shows_transitions_from_the_best_to_a_bridge(result):
    fig = report_figure(result)
    titles = [ax.get_title() for ax in fig.axes[4:]]
    assert 2 <= len(titles) <= 5
    assert "bridge" in titles[-1] and "bridge" not in titles[0]
    best = result.search.transitions.cost[kept_transitions(result)["index"][0]] * 100
    assert f"{best:.1f} cm RMS" in titles[0]


@pytest.mark.parametrize(("name", "magic"), [("r.png", b"\x89PNG\r\n\x1a\n"),
                                             ("r.jpg", b"\xff\xd8\xff")])
def test_write_report_writes_the_format_of_its_extension_and_nothing_else(
    result, tmp_path, name, magic
):
    write_report(tmp_path / name, result)
    assert (tmp_path / name).read_bytes()[: len(magic)] == magic
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no temp file left


def test_write_report_names_an_unknown_clip(result, tmp_path):
    with pytest.raises(BuildError, match="no clip named 'nope'"):
        write_report(tmp_path / "r.png", result, clip_pair=("16_15", "nope"))
    assert not list(tmp_path.iterdir())


def test_mgbuild_report_jpg_writes_a_jpeg(tmp_path):
    r = run_build("-o", str(tmp_path / "g.bin"), "--report", str(tmp_path / "r.jpg"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "r.jpg").read_bytes()[:3] == b"\xff\xd8\xff"


def test_mgbuild_refuses_another_report_format_before_the_build(tmp_path):
    r = run_build("-o", str(tmp_path / "g.bin"), "--report", str(tmp_path / "r.gif"))
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f"mgbuild: error: --report {tmp_path / 'r.gif'}: expected a .png or .jpg file, "
        "found '.gif'"
    ]
    assert not (tmp_path / "g.bin").exists()


def test_mgbuild_report_in_a_missing_folder_fails_naming_it_before_the_build(tmp_path):
    target = tmp_path / "missing" / "r.png"
    r = run_build("-o", str(tmp_path / "g.bin"), "--report", str(target))
    assert r.returncode == 2
    (line,) = r.stderr.strip().splitlines()
    assert str(target) in line and "does not exist" in line and ".tmp" not in line
    assert not (tmp_path / "g.bin").exists()
