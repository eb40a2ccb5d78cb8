"""The scene file: JSON that describes a :class:`~motiongraph.scene.room.Room`.

::

    {"name": "corridor",
     "bounds": [-6, -2, 6, 2],
     "obstacles": [{"wall": [0, -2, 0, -0.6], "thickness": 0.2},
                   {"box": [3, 1, 1.2, 0.6], "yaw": 30},
                   {"circle": [-3, 0, 0.3]}]}

Metres on the floor plane (x, z). ``bounds`` is ``[xmin, zmin, xmax, zmax]``, walls all
around. Each obstacle is an object with exactly one shape key:

======== ========================== ==================================================
key      value                      options
======== ========================== ==================================================
wall     ``[x1, z1, x2, z2]``       ``thickness`` (m, default 0.2), ``height`` (m, 2.5)
box      ``[cx, cz, width_x,        ``yaw`` (degrees, heading convention: 90 turns the
         depth_z]``                 depth axis onto +X; default 0), ``height`` (m, 1.0)
circle   ``[cx, cz, radius]``       ``height`` (m, 2.5)
======== ========================== ==================================================

Reading does bounded work: a file over :data:`MAX_SCENE_BYTES` is refused before it is read,
and nesting deeper than Python's parser can follow is refused, not a crash. Every problem is
one :class:`~motiongraph.core.errors.FormatError` line naming the file, what was expected and
what was found: not UTF-8 or not JSON (with the line), NaN or Infinity, an unknown key or
obstacle kind, a wrong count of numbers, a size that is zero or negative, inverted bounds,
an obstacle outside the bounds.
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path
from typing import Any

from motiongraph.core.atomic import atomic_write_text
from motiongraph.core.errors import FormatError
from motiongraph.scene.room import (
    WALL_THICKNESS,
    Box,
    Circle,
    Obstacle,
    Room,
    RoomError,
    Wall,
)

#: Largest scene file read, bytes (a thousand obstacles take about 100 kB).
MAX_SCENE_BYTES = 1024 * 1024

#: Shape key -> (numbers it takes, their names, the options it allows).
KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "wall": (("x1", "z1", "x2", "z2"), ("thickness", "height")),
    "box": (("cx", "cz", "width_x", "depth_z"), ("yaw", "height")),
    "circle": (("cx", "cz", "radius"), ("height",)),
}
_TOP_KEYS = ("bounds", "obstacles", "name")


def load_room(path: str | os.PathLike[str]) -> Room:
    """Read a scene file.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    Room

    Raises
    ------
    FormatError
        One line naming the file: missing or unreadable, not a regular file, over
        :data:`MAX_SCENE_BYTES`, not UTF-8, not JSON, nested too deep, or a scene that breaks
        a rule (see the module docstring).

    Examples
    --------
    >>> load_room("room.json").bounds  # doctest: +SKIP
    (-6.0, -6.0, 6.0, 6.0)
    """
    return parse_room(_read_json(Path(path)), path)


def parse_room(data: Any, path: str | os.PathLike[str] = "<scene>") -> Room:
    """A :class:`Room` from parsed JSON data.

    Parameters
    ----------
    data : object
        What ``json.load`` gave for a scene file.
    path : path-like
        Named in messages.

    Raises
    ------
    FormatError
        The data breaks a rule of the format.
    """
    if not isinstance(data, dict):
        raise FormatError(path, None, "a JSON object with 'bounds' and 'obstacles'",
                          _kind_of(data))
    extra = sorted(set(data) - set(_TOP_KEYS))
    if extra:
        raise FormatError(path, None, "only the keys 'bounds', 'obstacles' and 'name'",
                          f"'{extra[0]}'")
    if "bounds" not in data:
        raise FormatError(path, None, "'bounds': [xmin, zmin, xmax, zmax]", "no bounds")
    bounds = _numbers(data["bounds"], ("xmin", "zmin", "xmax", "zmax"), "bounds", path)
    name = data.get("name", "")
    if not isinstance(name, str):
        raise FormatError(path, None, "'name' a string", _kind_of(name))
    items = data.get("obstacles", [])
    if not isinstance(items, list):
        raise FormatError(path, None, "'obstacles' a list", _kind_of(items))
    obstacles = tuple(_obstacle(item, i, path) for i, item in enumerate(items))
    try:
        return Room(bounds=tuple(bounds), obstacles=obstacles, name=name)  # type: ignore[arg-type]
    except RoomError as exc:
        raise FormatError(path, None, exc.expected, exc.found) from None


def room_json(room: Room) -> dict[str, Any]:
    """The scene-file data of a room (what :func:`parse_room` reads back to an equal room)."""
    out: list[dict[str, Any]] = []
    for ob in room.obstacles:
        if isinstance(ob, Wall):
            out.append({"wall": [*ob.start, *ob.end], "thickness": ob.thickness,
                        "height": ob.height})
        elif isinstance(ob, Box):
            out.append({"box": [*ob.centre, ob.width, ob.depth], "yaw": ob.yaw_deg,
                        "height": ob.height})
        else:
            out.append({"circle": [*ob.centre, ob.radius], "height": ob.height})
    data: dict[str, Any] = {"bounds": list(room.bounds), "obstacles": out}
    if room.name:
        data["name"] = room.name
    return data


def save_room(path: str | os.PathLike[str], room: Room) -> None:
    """Write a room as a scene file (atomically; one obstacle a line)."""
    data = room_json(room)
    lines = ",\n  ".join(json.dumps(o) for o in data["obstacles"])
    head = f'"name": {json.dumps(room.name)}, ' if room.name else ""
    atomic_write_text(path, f'{{{head}"bounds": {json.dumps(data["bounds"])},\n'
                            f' "obstacles": [\n  {lines}\n ]}}\n')


# ------------------------------------------------------------------------------ reading
def _read_json(path: Path) -> Any:
    """The JSON in ``path``, with the work bounded by the file's size."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise FormatError(path, None, "a scene file", "no such file") from None
    except OSError as exc:
        raise FormatError(path, None, "a readable scene file", exc.strerror or str(exc)) \
            from None
    if not stat.S_ISREG(info.st_mode):
        raise FormatError(path, None, "a scene file",
                          "a folder" if stat.S_ISDIR(info.st_mode) else "a special file")
    if info.st_size > MAX_SCENE_BYTES:
        raise FormatError(path, None, f"a scene file of at most {MAX_SCENE_BYTES} bytes",
                          f"{info.st_size} bytes")
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_SCENE_BYTES + 1)  # a file grown since stat() is refused too
    except OSError as exc:
        raise FormatError(path, None, "a readable scene file", exc.strerror or str(exc)) \
            from None
    if len(raw) > MAX_SCENE_BYTES:
        raise FormatError(path, None, f"a scene file of at most {MAX_SCENE_BYTES} bytes",
                          "a larger file")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FormatError(path, None, "UTF-8 text",
                          f"byte {exc.start}: {raw[exc.start:exc.start + 1]!r}") from None
    try:
        return json.loads(text, parse_constant=_no_constant)
    except _NotFinite as exc:
        raise FormatError(path, None, "finite numbers", exc.args[0]) from None
    except json.JSONDecodeError as exc:
        line = text.splitlines()[exc.lineno - 1] if text.strip() else ""
        found = line[exc.colno - 1:].strip()
        raise FormatError(path, exc.lineno if text.strip() else None,
                          f"JSON ({exc.msg.lower()} at column {exc.colno})",
                          repr(found[:40]) if found else "the end of the file") from None
    except RecursionError:
        raise FormatError(path, None, "JSON nested a few levels deep",
                          "nesting too deep to read") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise FormatError(path, None, "JSON numbers Python can read", str(exc)) from None


class _NotFinite(ValueError):
    pass


def _no_constant(name: str) -> float:
    raise _NotFinite(name)


def _kind_of(value: Any) -> str:
    if isinstance(value, bool):
        return f"{str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"the number {value:g}"
    if isinstance(value, str):
        return f"the string {value[:30]!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return "null"


def _numbers(value: Any, names: tuple[str, ...], where: str,
             path: str | os.PathLike[str]) -> list[float]:
    """``value`` as len(names) finite floats, or a FormatError naming ``where``."""
    want = f"{where} [{', '.join(names)}]: {len(names)} numbers"
    if not isinstance(value, list):
        raise FormatError(path, None, want, _kind_of(value))
    if len(value) != len(names):
        raise FormatError(path, None, want, f"{len(value)} values")
    out = []
    for name, v in zip(names, value, strict=True):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise FormatError(path, None, f"{where} {name} a number", _kind_of(v))
        try:
            f = float(v)
        except OverflowError:  # an integer beyond any float
            f = math.inf
        if not math.isfinite(f):
            raise FormatError(path, None, f"{where} {name} a finite number", str(v)[:30])
        out.append(f)
    return out


def _option(item: dict, key: str, where: str, path: str | os.PathLike[str],
            default: float) -> float:
    if key not in item:
        return default
    return _numbers([item[key]], (key,), where, path)[0]


def _obstacle(item: Any, index: int, path: str | os.PathLike[str]) -> Obstacle:
    """One entry of ``obstacles``."""
    where = f"obstacles[{index}]"
    if not isinstance(item, dict):
        raise FormatError(path, None, f"{where} an object such as {{\"box\": [...]}}",
                          _kind_of(item))
    kinds = [k for k in item if k in KINDS]
    if len(kinds) != 1:
        unknown = [k for k in item if k not in KINDS and
                   not any(k in opts for _, opts in KINDS.values())]
        found = (f"the kind '{unknown[0]}'" if unknown and not kinds else
                 f"{len(kinds)} kinds ({', '.join(kinds)})" if kinds else "no kind")
        raise FormatError(path, None, f"{where} one of the kinds 'wall', 'box', 'circle'",
                          found)
    kind = kinds[0]
    names, options = KINDS[kind]
    extra = [k for k in item if k != kind and k not in options]
    if extra:
        allowed = ", ".join(f"'{o}'" for o in options)
        raise FormatError(path, None, f"{where} ({kind}) options {allowed} only",
                          f"'{extra[0]}'")
    where_kind = f"{where} {kind}"
    nums = _numbers(item[kind], names, where_kind, path)
    try:
        if kind == "wall":
            return Wall((nums[0], nums[1]), (nums[2], nums[3]),
                        _option(item, "thickness", where, path, WALL_THICKNESS),
                        **_height(item, where, path))
        if kind == "box":
            return Box((nums[0], nums[1]), nums[2], nums[3],
                       _option(item, "yaw", where, path, 0.0), **_height(item, where, path))
        return Circle((nums[0], nums[1]), nums[2], **_height(item, where, path))
    except RoomError as exc:
        raise FormatError(path, None, f"{where} ({kind}) {exc.expected}", exc.found) from None


def _height(item: dict, where: str, path: str | os.PathLike[str]) -> dict[str, float]:
    return {"height": _numbers([item["height"]], ("height",), where, path)[0]} \
        if "height" in item else {}
