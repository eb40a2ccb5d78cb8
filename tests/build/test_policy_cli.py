"""``mgbuild --policies`` bakes the steering policies into the graph file, its summary and
``mginfo`` report their solve time and size, and graphs without them say so."""

from __future__ import annotations

import json
import subprocess
import sys

from motiongraph.cli.info import main as mginfo
from motiongraph.core.graphfile import write_graph_file
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.policy import PolicySet


def test_mgbuild_policies_bakes_walk_and_run_tables_and_mginfo_reports_them(tmp_path, capsys):
    out = tmp_path / "p.bin"
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-q", "--policies",
                        "--policy-bins", "16", "-o", str(out)],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if x.strip().startswith("policies:"))
    assert "run (16 bins" in line and "walk (16 bins" in line and "MB" in line
    assert "policies " in next(x for x in r.stdout.splitlines() if "time:" in x)
    g = MotionGraph.load(out)
    assert g.meta["format_version"] == 2
    assert [t.bins for t in PolicySet.of(g).tables] == [16, 16]
    assert mginfo([str(out)]) == 0
    text = capsys.readouterr().out
    assert "policies: steering run (16 heading bins, horizon 1 s" in text
    assert mginfo([str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["policies"]["bytes"] == sum(
        g.arrays[k].nbytes for k in g.arrays if k.startswith("policy_"))


def test_mginfo_says_a_graph_without_policies_has_none(bare_graph, tmp_path, capsys):
    path = tmp_path / "bare.bin"
    write_graph_file(path, dict(bare_graph.arrays), dict(bare_graph.meta))
    assert mginfo([str(path)]) == 0
    assert "policies: none (format 2); mgbuild --policies bakes them" in capsys.readouterr().out
