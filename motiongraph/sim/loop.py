"""The fixed-step simulation shared by headless runs and the game window.

:class:`Simulation` owns one tick: it asks its command source what the player wants, steps
the controller by ``1 / TICK_HZ`` seconds, writes the tick's log record and records the root
and joint rotations. A headless run calls :meth:`Simulation.tick` as fast as it can; the game
window turns wall time into ticks with :class:`FixedStep` (an accumulator with a catch-up cap)
and draws the pose interpolated between the last two ticks
(:meth:`Simulation.interpolated_positions`).

A deterministic simulation bounds search by expansion counts and gives the controller a clock
that stands still within a tick, so the same input gives the same run on any machine.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace
from types import TracebackType
from typing import TYPE_CHECKING

import numpy as np

from motiongraph.core.motion import Motion
from motiongraph.runtime.controller import Command, Controller, ControllerParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.sim.commands import CommandSource
from motiongraph.sim.recording import Recording
from motiongraph.sim.ticklog import TickLog, clearance

if TYPE_CHECKING:
    import os

    from motiongraph.runtime.controller import Pose
    from motiongraph.scene.floormap import FloorMap

#: Simulation rate of scripted runs and of the game loop, Hz.
TICK_HZ = 60.0
#: One tick, seconds.
DT = 1.0 / TICK_HZ
#: At most this many ticks per rendered frame in the window (the catch-up cap).
MAX_CATCH_UP = 5
#: Expansions one steering search may make in a deterministic run (about what the
#: real-time budget allows on the reference machine).
DETERMINISTIC_EXPANSIONS = 400
#: Expansions one A* plan may make in a deterministic run (a partial plan is followed and
#: planning resumes from its end).
DETERMINISTIC_PLAN_EXPANSIONS = 3000

#: Adds fields to a tick's log record in place: ``annotate(record, command, pose)``.
Annotate = Callable[[dict, Command, "Pose"], None]


class TickClock:
    """A fake clock that stands still within a tick, so that search budgets never expire
    and the expansion cap alone bounds each search: the run does not depend on the machine."""

    def __init__(self) -> None:
        self.now = 0.0

    def tick(self) -> None:
        """Move on to the next tick."""
        self.now += 1.0

    def __call__(self) -> float:
        return self.now


def deterministic_setup(params: ControllerParams) -> tuple[ControllerParams, TickClock]:
    """Parameters and clock that make a run independent of the machine's speed: search is
    bounded by expansion counts and the clock stands still within a tick."""
    return (
        replace(params, max_expansions=DETERMINISTIC_EXPANSIONS,
                plan_expansions=DETERMINISTIC_PLAN_EXPANSIONS),
        TickClock(),
    )


class FixedStep:
    """Turns elapsed wall time into whole simulation ticks.

    Time is added to an accumulator; :meth:`due` yields once per whole tick it holds, at most
    ``max_catch_up`` times per call. When the cap is reached the rest of the accumulated time
    is dropped: a machine too slow to keep up then runs the game slower instead of spending
    ever more ticks catching up (the "spiral of death").

    Parameters
    ----------
    dt : float
        One tick, seconds (> 0).
    max_catch_up : int
        Most ticks per call of :meth:`due` (>= 1).
    """

    def __init__(self, dt: float = DT, max_catch_up: int = MAX_CATCH_UP) -> None:
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0 seconds, got {dt}")
        if max_catch_up < 1:
            raise ValueError(f"max_catch_up must be >= 1, got {max_catch_up}")
        self.dt = dt
        self.max_catch_up = max_catch_up
        self.accumulated = 0.0

    def add(self, seconds: float) -> None:
        """Add ``seconds`` of simulation time to run."""
        self.accumulated += seconds

    def due(self) -> Iterator[int]:
        """Yield 0, 1, ... once per tick to run now; each tick is taken from the accumulator
        after the caller's loop body has run it."""
        n = 0
        while self.accumulated >= self.dt and n < self.max_catch_up:
            yield n
            self.accumulated -= self.dt
            n += 1
        if n == self.max_catch_up:
            self.accumulated = 0.0

    @property
    def alpha(self) -> float:
        """How far the accumulator is into the next tick, in [0, 1]: the weight of the latest
        tick's pose when drawing between the last two."""
        return min(self.accumulated / self.dt, 1.0)


class Simulation:
    """A controller stepped at :data:`TICK_HZ` by a command source, with its log and recording.

    Parameters
    ----------
    graph : MotionGraph
    source : CommandSource
        Asked for the command at the start of every tick.
    params : ControllerParams, optional
    deterministic : bool
        Bound search by expansion counts and give the controller a :class:`TickClock`, so the
        run does not depend on the machine's speed (scripted runs and runs saved for replay).
    log_path : path-like, optional
        Write one JSON record per tick (see :class:`TickLog`).
    follow_log : bool
        Write the log in place, flushed per line, instead of atomically at :meth:`close`.
    record : bool
        Record each tick's root and joint rotations for :meth:`motion` (spilled to a
        temporary file, see :class:`~motiongraph.sim.recording.Recording`, so memory stays
        flat however long the run).
    keep_records : bool
        Keep each tick's log record in :attr:`records` (memory grows with the run: for
        tests and short runs).
    scene : FloorMap, optional
        The room the character walks in: each log record then gains ``clearance``, the
        distance from the root to the nearest obstacle surface (see
        :func:`~motiongraph.sim.ticklog.clearance`), and the controller walks round its
        obstacles (``Controller(scene=...)``).
    position : (x, z)
        Start of the character, metres.
    heading_deg : float
        Its start heading, degrees.
    """

    def __init__(
        self,
        graph: MotionGraph,
        source: CommandSource,
        params: ControllerParams | None = None,
        *,
        deterministic: bool = True,
        log_path: str | os.PathLike[str] | None = None,
        follow_log: bool = False,
        record: bool = False,
        keep_records: bool = False,
        scene: FloorMap | None = None,
        position: tuple[float, float] = (0.0, 0.0),
        heading_deg: float = 0.0,
    ) -> None:
        self.graph = graph
        #: Where the character starts (x, z metres) and its heading, degrees.
        self.position = (float(position[0]), float(position[1]))
        self.heading_deg = float(heading_deg)
        #: The room (None: the endless floor).
        self.scene = scene
        self.source = source
        self.params = params if params is not None else ControllerParams()
        self.deterministic = deterministic
        self.record = record
        self.records: list[dict] | None = [] if keep_records else None
        #: The latest tick's log record (None before the first tick, or with no log and no
        #: kept records).
        self.last_record: dict | None = None
        self.recording = Recording(graph.skeleton, TICK_HZ) if record else None
        self.log = TickLog(log_path, follow=follow_log) if log_path else None
        self.reset()

    def reset(self) -> None:
        """Start the character over with a new controller at time 0. The log and the
        recording go on: they hold the whole session."""
        params = self.params
        self.clock: TickClock | None = None
        if self.deterministic:
            params, self.clock = deterministic_setup(params)
        self.controller = Controller(
            self.graph, params, self.position, self.heading_deg,
            **({"clock": self.clock} if self.clock else {}), scene=self.scene)
        self.ticks = 0
        self.previous_positions = self.controller.pose.positions.copy()

    @property
    def time(self) -> float:
        """Simulation time, seconds: ticks times the tick length (no accumulated drift, so a
        replay reaches the same times)."""
        return self.ticks * DT

    def tick(self, camera_heading: float, annotate: Annotate | None = None) -> Pose:
        """Run one tick.

        Parameters
        ----------
        camera_heading : float
            Camera yaw offered to the command source, radians.
        annotate : callable, optional
            ``annotate(record, command, pose)`` adds fields to the tick's log record in place
            before it is written or kept.

        Returns
        -------
        Pose
            The character after the tick.
        """
        command = self.source.command(self.time, camera_heading)
        if self.clock is not None:
            self.clock.tick()
        self.previous_positions = self.controller.pose.positions.copy()
        pose = self.controller.step(DT, command)
        if self.log is not None or self.records is not None:
            record = self.controller.log_record()
            if self.scene is not None:
                record["clearance"] = clearance(self.scene, pose.root)
            if annotate is not None:
                annotate(record, command, pose)
            self.last_record = record
            if self.records is not None:
                self.records.append(record)
            if self.log is not None:
                self.log.write(record)
        if self.recording is not None:
            self.recording.append(pose.root, pose.rotations)
        self.ticks += 1
        return pose

    def interpolated_positions(self, alpha: float) -> np.ndarray:
        """Joint positions between the previous tick (``alpha`` 0) and the latest (1).

        Returns
        -------
        (J, 3) float64 array, metres
        """
        return self.previous_positions * (1 - alpha) + self.controller.pose.positions * alpha

    @property
    def recorded_ticks(self) -> int:
        """Ticks recorded so far (0 unless ``record``)."""
        return 0 if self.recording is None else len(self.recording)

    def motion(self, name: str) -> Motion:
        """The recorded motion at :data:`TICK_HZ`: one frame per tick since the start.

        Raises
        ------
        ValueError
            The simulation was made without ``record``.
        """
        if self.recording is None:
            raise ValueError("this simulation records no motion (made without record=True)")
        return self.recording.motion(name)

    def close(self, error: BaseException | None = None) -> None:
        """Finish the log (see :meth:`TickLog.close`); idempotent."""
        if self.log is not None:
            self.log.close(error)

    def __enter__(self) -> Simulation:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close(error)
