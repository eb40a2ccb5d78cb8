"""Input scripts: timed key presses and floor clicks, for headless runs and exact replays.

A script is JSON::

    {"duration": 20.0, "camera_heading": 0.0,
     "events": [{"t": 0.0, "key": "up", "down": true},
                {"t": 5.0, "key": "up", "down": false},
                {"t": 6.0, "click": [3.0, 8.0]}]}

Keys are ``up``, ``down``, ``left``, ``right``, ``shift`` and ``space``; a click is a floor
point ``[x, z]`` in metres. ``camera_heading`` (degrees) fixes the camera yaw for the run;
when absent the camera looks along the character's initial heading. An event
``{"t": 2.5, "camera_heading": 30.0}`` turns the camera from then on: a live run saved with
``mgplay --save-script`` records its follow camera this way, so that the arrow keys mean the
same in the replay.
"""

from __future__ import annotations

import json
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

from motiongraph.core.atomic import atomic_write_text
from motiongraph.core.errors import ScriptError
from motiongraph.runtime.control.intent import KEYS
from motiongraph.sim.jsonfile import read_json_file

log = logging.getLogger(__name__)

#: Clicks farther than this from the origin (metres) are clamped, with a warning.
MAX_CLICK_M = 500.0
#: Longest script, seconds.
MAX_DURATION_S = 24 * 3600.0


@dataclass(frozen=True)
class Event:
    """One scripted input: a key change or a click, at time ``t`` seconds."""

    t: float
    key: str | None = None
    down: bool = False
    click: tuple[float, float] | None = None
    camera: float | None = None

    def as_json(self) -> dict:
        """The event as it appears in a script file."""
        if self.camera is not None:
            return {"t": round(self.t, 6), "camera_heading": round(self.camera, 6)}
        if self.click is not None:
            return {"t": round(self.t, 6), "click": [round(v, 6) for v in self.click]}
        return {"t": round(self.t, 6), "key": self.key, "down": self.down}


@dataclass(frozen=True)
class Script:
    """A parsed script: duration (s), camera heading (degrees or None), sorted events."""

    duration: float
    camera_heading: float | None
    events: tuple[Event, ...]

    def as_json(self) -> dict:
        """The script as JSON data."""
        out: dict = {"duration": round(self.duration, 6)}
        if self.camera_heading is not None:
            out["camera_heading"] = self.camera_heading
        out["events"] = [e.as_json() for e in self.events]
        return out

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the script atomically."""
        atomic_write_text(path, json.dumps(self.as_json(), indent=1) + "\n")


def load_script(path: str | os.PathLike[str]) -> Script:
    """Read and check a script file.

    The file is refused unread when larger than
    :data:`~motiongraph.sim.jsonfile.MAX_JSON_BYTES` or nested deeper than
    :data:`~motiongraph.sim.jsonfile.MAX_JSON_DEPTH`.

    Raises
    ------
    ScriptError
        One line naming the file, the event and what is wrong.
    """
    p = Path(path)
    data = read_json_file(p, "script")
    return parse_script(data, str(p))


def parse_script(data: object, where: str = "script") -> Script:
    """Check script data (as loaded from JSON)."""
    if not isinstance(data, dict):
        raise ScriptError(f"{where}: expected a JSON object with 'duration' and 'events'")
    unknown = set(data) - {"duration", "camera_heading", "events"}
    if unknown:
        raise ScriptError(f"{where}: unknown key '{sorted(unknown)[0]}' (expected duration, "
                          "camera_heading, events)")
    duration = data.get("duration")
    if not _number(duration) or not 0 < duration <= MAX_DURATION_S:
        raise ScriptError(f"{where}: expected 'duration' in seconds (0 < d ≤ 86400), "
                          f"found {duration!r}")
    cam = data.get("camera_heading")
    if cam is not None and not _number(cam):
        raise ScriptError(f"{where}: expected 'camera_heading' in degrees, found {cam!r}")
    events_in = data.get("events", [])
    if not isinstance(events_in, list):
        raise ScriptError(f"{where}: expected 'events' to be a list")
    events = []
    for i, ev in enumerate(events_in):
        at = f"{where}: event {i}"
        if not isinstance(ev, dict):
            raise ScriptError(f"{at}: expected an object, found {ev!r}"[:120])
        t = ev.get("t")
        if not _number(t) or t < 0:
            raise ScriptError(f"{at}: expected 't' ≥ 0 in seconds, found {t!r}")
        if "camera_heading" in ev:
            cam_ev = ev["camera_heading"]
            if not _number(cam_ev):
                raise ScriptError(f"{at}: expected 'camera_heading' in degrees, found {cam_ev!r}")
            events.append(Event(float(t), camera=float(cam_ev)))
        elif "click" in ev:
            c = ev["click"]
            if not (isinstance(c, list) and len(c) == 2 and all(_number(v) for v in c)):
                raise ScriptError(f"{at}: expected 'click': [x, z] in metres, found {c!r}")
            x, z = float(c[0]), float(c[1])
            r = math.hypot(x, z)
            if r > MAX_CLICK_M:
                log.warning("%s: click [%g, %g] is %g m away; clamped to %g m",
                            at, x, z, r, MAX_CLICK_M)
                x, z = x * MAX_CLICK_M / r, z * MAX_CLICK_M / r
            events.append(Event(float(t), click=(x, z)))
        elif "key" in ev:
            key = ev["key"]
            if key not in KEYS:
                raise ScriptError(f"{at}: unknown key {key!r}; keys are {', '.join(KEYS)}")
            down = ev.get("down", True)
            if not isinstance(down, bool):
                raise ScriptError(f"{at}: expected 'down': true or false, found {down!r}")
            events.append(Event(float(t), key=key, down=down))
        else:
            raise ScriptError(f"{at}: expected a 'key', a 'click' or a 'camera_heading'")
    events.sort(key=lambda e: e.t)
    return Script(float(duration), None if cam is None else float(cam), tuple(events))


def _number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
