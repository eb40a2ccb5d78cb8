"""Scripted runs with no window: a script drives the simulation as fast as it can go.

The same script and graph give the same log and recording, byte for byte: the simulation
steps at a fixed rate, and search is bounded by expansion counts as well as time (see
``deterministic`` in :func:`run_script`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from motiongraph.core.motion import Motion
from motiongraph.runtime.controller import Command, ControllerParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.sim.commands import ScriptPlayer
from motiongraph.sim.loop import TICK_HZ, Simulation
from motiongraph.sim.script import Script
from motiongraph.sim.ticklog import clearance

if TYPE_CHECKING:
    from motiongraph.scene.floormap import FloorMap


@dataclass
class RunResult:
    """What a scripted run produced.

    Attributes
    ----------
    ticks : int
        Ticks run.
    motion : Motion or None
        One frame per tick at :data:`~motiongraph.sim.loop.TICK_HZ` (None unless recorded);
        its arrays map a temporary file rather than fill memory.
    records : list of dict
        One log record per tick with ``keep_records``, else empty.
    last_record : dict or None
        The last tick's log record (None for a run of no ticks).
    events : list of (time s, name)
        The controller's events (e.g. ``"target"``, ``"jump"``).
    messages : list of str
        The controller's warnings.
    actions : list of str
        The controller's action names.
    """

    ticks: int
    motion: Motion | None
    records: list[dict]
    last_record: dict | None
    events: list[tuple[float, str]]
    messages: list[str]
    actions: list[str]


def run_script(
    graph: MotionGraph,
    script: Script,
    log_path: str | os.PathLike[str] | None = None,
    params: ControllerParams | None = None,
    deterministic: bool = True,
    *,
    record: bool = True,
    keep_records: bool = False,
    scene: FloorMap | None = None,
    position: tuple[float, float] = (0.0, 0.0),
    heading_deg: float = 0.0,
) -> RunResult:
    """Run ``script`` on ``graph`` at :data:`~motiongraph.sim.loop.TICK_HZ` with no window.

    Parameters
    ----------
    graph : MotionGraph
    script : Script
        Its ``duration`` sets the number of ticks; with no ``camera_heading`` the camera
        looks along the character's initial heading.
    log_path : path-like, optional
        Per-tick JSON-lines log, streamed to a temporary file beside it as the run goes and
        renamed over it at the end.
    params : ControllerParams, optional
    deterministic : bool
        Search budgets count expansions, not wall time, so the run does not depend on
        the machine's speed (the default for scripted runs); the log's ``search_ms`` is then
        0 so that it is the same on every machine too.
    record : bool
        Record the motion (``RunResult.motion``); the frames go to a temporary file, so
        memory stays flat however long the script.
    keep_records : bool
        Keep every tick's log record in ``RunResult.records`` (memory grows with the run).
    scene : FloorMap, optional
        The room: the controller walks round its obstacles and every log record gains
        ``clearance`` (see :class:`~motiongraph.sim.loop.Simulation`).
    position : (x, z)
        Start of the character, metres.
    heading_deg : float
        Its start heading, degrees.

    Returns
    -------
    RunResult
        The motion at the tick rate (for ``--record``), the last log record, and every
        record when asked.
    """
    sim = Simulation(graph, ScriptPlayer(script), params, deterministic=deterministic,
                     log_path=log_path, record=record, keep_records=keep_records,
                     scene=scene, position=position, heading_deg=heading_deg)
    with sim:
        ctl = sim.controller
        cam = (
            math.radians(script.camera_heading)
            if script.camera_heading is not None
            else ctl.pose.heading
        )
        annotate = _no_search_time if deterministic else None
        n = round(script.duration * TICK_HZ)
        for _ in range(n):
            sim.tick(cam, annotate)
    last = sim.last_record
    if last is None and n:
        # no log and no kept records: the tick made no record, the controller still can
        last = ctl.log_record()
        if scene is not None:
            last["clearance"] = clearance(scene, ctl.pose.root)
        if deterministic:
            last["search_ms"] = 0.0
    motion = sim.motion(Path(str(log_path or "run")).stem) if record else None
    return RunResult(n, motion, sim.records or [], last, list(ctl.events),
                     list(ctl.messages), ctl.actions)


def _no_search_time(record: dict, command: Command, pose: object) -> None:
    """Zero the wall-clock search time, the one field of a deterministic run's record that
    depends on the machine."""
    record["search_ms"] = 0.0
