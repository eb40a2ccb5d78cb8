"""Scripted runs with no window: a script drives the controller as fast as it can go.

The same script and graph give the same log and recording, byte for byte: the simulation
steps at a fixed rate, and search is bounded by expansion counts as well as time (see
``deterministic`` in :func:`run_script`).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from motiongraph.core.atomic import atomic_open
from motiongraph.core.motion import Motion
from motiongraph.runtime.controller import Command, Controller, ControllerParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.sim.script import Script

#: Simulation rate of scripted runs and of the game loop, Hz.
TICK_HZ = 60.0
#: Expansions one steering search may make in a deterministic run (about what the
#: real-time budget allows on the reference machine).
DETERMINISTIC_EXPANSIONS = 400
#: Expansions one A* plan may make in a deterministic run (a partial plan is followed and
#: planning resumes from its end).
DETERMINISTIC_PLAN_EXPANSIONS = 3000


@dataclass
class RunResult:
    """What a scripted run produced."""

    ticks: int
    motion: Motion
    records: list[dict]
    events: list[tuple[float, str]]
    messages: list[str]
    actions: list[str]


class ScriptPlayer:
    """Feeds a script's events to a controller tick by tick (also used by the window)."""

    def __init__(self, script: Script) -> None:
        self.script = script
        self.next = 0
        self.keys: set[str] = set()
        self.camera: float | None = None

    def command(self, t: float, camera_heading: float) -> Command:
        """The command at simulation time ``t`` (events up to and including ``t``).

        ``camera_heading`` (radians) is used until a ``camera_heading`` event overrides it.
        """
        click = None
        events = self.script.events
        # 1e-6: script times are printed to 6 decimals; a tick is 1/60 s, so no ambiguity
        while self.next < len(events) and events[self.next].t <= t + 1e-6:
            ev = events[self.next]
            self.next += 1
            if ev.camera is not None:
                self.camera = math.radians(ev.camera)
            elif ev.click is not None:
                click = ev.click
            elif ev.down:
                self.keys.add(ev.key)
            else:
                self.keys.discard(ev.key)
        cam = camera_heading if self.camera is None else self.camera
        return Command(frozenset(self.keys), click, cam)


def deterministic_setup(params: ControllerParams) -> tuple[ControllerParams, _TickClock]:
    """Parameters and clock that make a run independent of the machine's speed: search is
    bounded by expansion counts and the clock stands still within a tick. Used by scripted
    runs and by live runs that save their input, so that the replay is exact."""
    return (
        replace(params, max_expansions=DETERMINISTIC_EXPANSIONS,
                plan_expansions=DETERMINISTIC_PLAN_EXPANSIONS),
        _TickClock(),
    )


def run_script(
    graph: MotionGraph,
    script: Script,
    log_path: str | os.PathLike[str] | None = None,
    params: ControllerParams | None = None,
    deterministic: bool = True,
) -> RunResult:
    """Run ``script`` on ``graph`` at :data:`TICK_HZ` with no window.

    Parameters
    ----------
    deterministic : bool
        Search budgets count expansions, not wall time, so the run does not depend on
        the machine's speed (the default for scripted runs).

    Returns
    -------
    RunResult
        The motion at the tick rate (for ``--record``) and one log record per tick.
    """
    params = params or ControllerParams()
    clock = None
    if deterministic:
        params, clock = deterministic_setup(params)
    ctl = Controller(graph, params, **({"clock": clock} if clock else {}))
    cam = (
        math.radians(script.camera_heading)
        if script.camera_heading is not None
        else ctl.pose.heading
    )
    player = ScriptPlayer(script)
    dt = 1.0 / TICK_HZ
    n = round(script.duration * TICK_HZ)
    j = graph.skeleton.num_joints
    roots = np.empty((n, 3))
    rots = np.empty((n, j, 4))
    records = []
    handle = atomic_open(log_path, "w", newline="\n") if log_path else None
    out = handle.__enter__() if handle else None
    try:
        for i in range(n):
            if clock is not None:
                clock.tick()
            pose = ctl.step(dt, player.command(i * dt, cam))
            roots[i] = pose.root
            rots[i] = pose.rotations
            rec = ctl.log_record()
            if deterministic:
                rec = dict(rec, search_ms=0.0)
            records.append(rec)
            if out is not None:
                out.write(json.dumps(rec, separators=(",", ":")) + "\n")
    except BaseException as exc:
        if handle is not None:
            handle.__exit__(type(exc), exc, exc.__traceback__)
        raise
    if handle is not None:
        handle.__exit__(None, None, None)
    motion = Motion(graph.skeleton, roots, rots, TICK_HZ, name=Path(str(log_path or "run")).stem)
    return RunResult(n, motion, records, list(ctl.events), list(ctl.messages), ctl.actions)


class _TickClock:
    """A fake clock that stands still within a tick, so that search budgets never expire
    and the expansion cap alone bounds each search: the run does not depend on the machine."""

    def __init__(self) -> None:
        self.now = 0.0

    def tick(self) -> None:
        self.now += 1.0

    def __call__(self) -> float:
        return self.now

