"""A simulation in a room: every log record says how close the root came to an obstacle."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.scene import FloorMap, load_room
from motiongraph.sim.headless import run_script
from motiongraph.sim.script import parse_script
from tests.paths import DATA

WALK = {"duration": 4.0, "camera_heading": 0.0, "events": [{"t": 0.0, "key": "up"}]}


def test_records_kept_and_the_last_one_carry_the_clearance(default_graph):
    # the corridor's wall crosses z = 0 west of x = 0.5: the character starts inside it
    floor = FloorMap(load_room(DATA / "scenes" / "corridor.json"))
    script = parse_script(WALK, "walk.json")
    kept = run_script(default_graph, script, scene=floor, keep_records=True, record=False)
    roots = np.array([r["root"] for r in kept.records])[:, [0, 2]]
    got = np.array([r["clearance"] for r in kept.records])
    # 0.1 mm rounding, of the clearance and of the logged root
    assert got == pytest.approx(floor.clearance(roots), abs=6e-5)
    # it starts inside the wall and walks out into the open; steering keeps it off the
    # bounds at z = 3 (it used to walk on through them)
    assert got[0] < 0.0 and got.max() > 1.0 and got[-1] > floor.radius
    assert roots[-1, 1] < 3.0 - floor.radius
    bare = run_script(default_graph, script, scene=floor, record=False)
    assert bare.last_record["clearance"] == kept.records[-1]["clearance"]
    plain = run_script(default_graph, script, record=False)
    assert "clearance" not in plain.last_record
