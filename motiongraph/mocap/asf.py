"""Acclaim ASF skeleton files: reading.

The whole format is read: ``:version``, ``:name``, ``:units`` (mass, length,
``angle deg|rad``), ``:documentation``, ``:root`` (order, axis, position, orientation),
``:bonedata`` (id, name, direction, length, axis with its order, dof in any order
including ``tx ty tz l``, multi-line limits, bodymass, cofmass) and ``:hierarchy``.

Units
-----
ASF lengths are in "ASF units": one inch divided by the ``:units length`` scale (CMU's
files say ``length 0.45``, so one unit is 0.0254 / 0.45 = 0.056444 m, the CMU FAQ's
conversion). Pass ``length_unit_m`` to override.

Rotation convention (checked against two independent readers)
-------------------------------------------------------------
With E(order, angles) applying the axes in ``order`` (``XYZ``: X first):
C = E(axis), M = E(dof angles), world(bone) = world(parent) · C · M · C⁻¹, and the bone
ends at its start plus world(bone) · direction · length. The root's rotation is
E(RX, RY, RZ) in the order of its ``order`` line.

Limits
------
Bounds from :mod:`motiongraph.mocap.limits`: every number finite and bounded, bone ids of
bounded length, a length unit within range, and a hierarchy depth limit. The skeleton is
assembled without recursion, in time linear in the number of bones.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motiongraph.core import conventions, quat
from motiongraph.core.errors import FormatError
from motiongraph.core.skeleton import Skeleton
from motiongraph.mocap.limits import MAX_DEPTH, MAX_UNIT_M, MIN_UNIT_M
from motiongraph.mocap.textio import check_range, parse_float, parse_int, quote, read_text

_DOFS = ("rx", "ry", "rz", "tx", "ty", "tz", "l")
#: Most characters in an ASF file: a skeleton of some 200,000 bones, far beyond any rig, and
#: a bound on the text the parser holds whole.
MAX_ASF_CHARS = 1 << 25


@dataclass
class AsfBone:
    """One ``:bonedata`` entry, in file units (lengths in ASF units, angles as read)."""

    name: str
    id: int | None = None
    direction: np.ndarray = field(default_factory=lambda: np.zeros(3))
    length: float = 0.0
    axis: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axis_order: str = "xyz"
    dof: tuple[str, ...] = ()
    limits: list[tuple[float, float]] = field(default_factory=list)
    bodymass: float | None = None
    cofmass: float | None = None
    line: int = 0


@dataclass
class AsfFile:
    """A parsed ASF file (file units), plus the :class:`Skeleton` built from it."""

    path: str
    version: str
    name: str
    mass_scale: float
    length_scale: float
    angle_unit: str  # "deg" or "rad"
    documentation: str
    root_order: tuple[str, ...]
    root_axis_order: str
    root_position: np.ndarray
    root_orientation: np.ndarray
    bones: dict[str, AsfBone]
    children: dict[str, list[str]]
    skeleton: Skeleton
    #: For each skeleton joint, the ASF bone it stands for ("root" for joint 0, None for end sites).
    joint_bones: tuple[str | None, ...]
    length_unit_m: float


def read_asf(path: str | os.PathLike[str], length_unit_m: float | None = None) -> AsfFile:
    """Read an ASF file.

    Parameters
    ----------
    path : path-like
    length_unit_m : float, optional
        Metres per ASF length unit. Default: 0.0254 / ``:units length``. Either must lie
        from :data:`~motiongraph.mocap.limits.MIN_UNIT_M` to ``MAX_UNIT_M``.

    Returns
    -------
    AsfFile
        With ``.skeleton`` in metres (see :mod:`motiongraph.core.conventions`).

    Raises
    ------
    FormatError
        On any malformed content, naming the file, line, expected and found.
    """
    text = read_text(path, "an ASF skeleton", MAX_ASF_CHARS)
    return _Parser(str(path), text, length_unit_m).parse()


class _Parser:
    def __init__(self, path: str, text: str, length_unit_m: float | None) -> None:
        self.path = path
        self.lines = text.split("\n")
        #: the last line with content, for errors at the end of the file
        self.last_line = len(text.rstrip().split("\n"))
        self.length_unit_m = length_unit_m
        self.i = 0  # index of the next line to read

    # -- helpers -------------------------------------------------------------------------
    def err(self, line: int | None, expected: str, found: str) -> FormatError:
        return FormatError(self.path, line, expected, found)

    def next_line(self) -> tuple[int, list[str]] | None:
        """The next non-blank, non-comment line as (1-based number, tokens)."""
        while self.i < len(self.lines):
            raw = self.lines[self.i]
            self.i += 1
            stripped = raw.split("#", 1)[0].strip()
            if stripped:
                return self.i, stripped.split()
        return None

    def peek(self) -> tuple[int, list[str]] | None:
        save = self.i
        item = self.next_line()
        self.i = save
        return item

    def floats(self, tokens: list[str], n: int, line: int, what: str) -> np.ndarray:
        if len(tokens) != n:
            raise self.err(line, f"{n} numbers for {what}", f"{len(tokens)} values")
        return np.array([parse_float(t, self.path, line, f"a number for {what}") for t in tokens])

    # -- sections ------------------------------------------------------------------------
    def parse(self) -> AsfFile:
        self.version = ""
        self.name = ""
        self.mass = 1.0
        self.length = 1.0
        self.angle = "deg"
        self.doc: list[str] = []
        self.root_order: tuple[str, ...] | None = None
        self.root_axis = "xyz"
        self.root_position = np.zeros(3)
        self.root_orientation = np.zeros(3)
        self.bones: dict[str, AsfBone] = {}
        self.hierarchy: dict[str, list[str]] | None = None
        seen_root = seen_bones = False
        first = self.peek()
        if first is None:
            raise self.err(None, "an ASF skeleton", "no content")
        if not first[1][0].startswith(":"):
            raise self.err(first[0], "an ASF keyword such as ':version' or ':root'",
                           quote(" ".join(first[1])))
        while (item := self.next_line()) is not None:
            line, tok = item
            key = tok[0].lower()
            if key == ":version":
                self.version = " ".join(tok[1:])
            elif key == ":name":
                self.name = " ".join(tok[1:])
            elif key == ":units":
                self.parse_units(tok[1:], line)
            elif key == ":documentation":
                self.parse_documentation(tok[1:])
            elif key == ":root":
                self.parse_root(tok[1:], line)
                seen_root = True
            elif key == ":bonedata":
                self.parse_bonedata(line)
                seen_bones = True
            elif key == ":hierarchy":
                self.parse_hierarchy(line)
            elif key.startswith(":"):
                # Unknown sections (e.g. ':skin') are skipped up to the next keyword.
                self.skip_section()
            else:
                raise self.err(line, "an ASF keyword starting with ':'", quote(" ".join(tok)))
        if not seen_root:
            raise self.err(None, "a ':root' section", "none")
        if not seen_bones:
            raise self.err(None, "a ':bonedata' section", "none")
        if self.hierarchy is None:
            raise self.err(None, "a ':hierarchy' section", "none")
        return _assemble(self)

    def skip_section(self) -> None:
        while (nxt := self.peek()) is not None and not nxt[1][0].startswith(":"):
            self.next_line()

    def parse_units(self, rest: list[str], line: int) -> None:
        items = [rest] if rest else []
        while (nxt := self.peek()) is not None and not nxt[1][0].startswith(":"):
            self.next_line()
            items.append(nxt[1])
            line = nxt[0]
        for tok in items:
            if len(tok) != 2:
                raise self.err(line, "'mass|length|angle VALUE' in :units",
                               quote(" ".join(tok)))
            unit, value = tok[0].lower(), tok[1]
            if unit == "angle":
                if value.lower() not in ("deg", "rad", "degree", "degrees", "radian", "radians"):
                    raise self.err(line, "angle deg or rad", quote(value))
                self.angle = "deg" if value.lower().startswith("deg") else "rad"
            elif unit in ("mass", "length"):
                v = parse_float(value, self.path, line, f"a {unit} scale")
                if v <= 0:
                    raise self.err(line, f"a positive {unit} scale", quote(value))
                if unit == "length":
                    # the scale divides an inch: the unit it gives must be in range
                    check_range(conventions.INCH_M / v, MIN_UNIT_M, MAX_UNIT_M, self.path,
                                line, "a length unit (0.0254 / scale) in metres", value)
                if unit == "mass":
                    self.mass = v
                else:
                    self.length = v
            else:
                raise self.err(line, "mass, length or angle in :units", quote(tok[0]))

    def parse_documentation(self, rest: list[str]) -> None:
        if rest:
            self.doc.append(" ".join(rest))
        while (nxt := self.peek()) is not None and not nxt[1][0].startswith(":"):
            self.next_line()
            self.doc.append(" ".join(nxt[1]))

    def parse_root(self, rest: list[str], line: int) -> None:
        while (nxt := self.peek()) is not None and not nxt[1][0].startswith(":"):
            self.next_line()
            line, tok = nxt
            key = tok[0].lower()
            if key == "order":
                order = tuple(t.lower() for t in tok[1:])
                bad = [t for t in order if t not in ("tx", "ty", "tz", "rx", "ry", "rz")]
                if bad or len(set(order)) != len(order) or not order:
                    raise self.err(line, "root order from TX TY TZ RX RY RZ",
                                   quote(" ".join(tok[1:])))
                self.root_order = order
            elif key == "axis":
                if len(tok) != 2:
                    raise self.err(line, "root axis order such as XYZ", quote(" ".join(tok[1:])))
                self.root_axis = _axis_order(tok[1], self.path, line)
            elif key == "position":
                self.root_position = self.floats(tok[1:], 3, line, "root position")
            elif key == "orientation":
                self.root_orientation = self.floats(tok[1:], 3, line, "root orientation")
            else:
                raise self.err(line, "order, axis, position or orientation in :root",
                               quote(tok[0]))
        if self.root_order is None:
            raise self.err(line, "an 'order' line in :root", "none")

    def parse_bonedata(self, line: int) -> None:
        while (nxt := self.peek()) is not None and not nxt[1][0].startswith(":"):
            self.next_line()
            line, tok = nxt
            if tok[0].lower() != "begin":
                raise self.err(line, "'begin' of a bone", quote(" ".join(tok)))
            bone = self.parse_bone(line)
            if bone.name in self.bones or bone.name == "root":
                raise self.err(bone.line, "a unique bone name", f"'{quote(bone.name)}' again")
            self.bones[bone.name] = bone
        if not self.bones:
            raise self.err(line, "at least one bone in :bonedata", "none")

    def parse_bone(self, begin_line: int) -> AsfBone:
        bone = AsfBone(name="", line=begin_line)
        have = set()
        while True:
            item = self.next_line()
            if item is None:
                raise self.err(self.last_line, f"'end' of the bone begun at line {begin_line}",
                               "the end of the file")
            line, tok = item
            key = tok[0].lower()
            if key == "end":
                break
            if key.startswith(":"):
                raise self.err(line, f"'end' of the bone begun at line {begin_line}",
                               quote(tok[0]))
            have.add(key)
            if key == "id":
                if len(tok) != 2 or not re.fullmatch(r"-?[0-9]+", tok[1]):
                    raise self.err(line, "an integer bone id", quote(" ".join(tok[1:])))
                bone.id = parse_int(tok[1], self.path, line, "an integer bone id")
            elif key == "name":
                if len(tok) != 2:
                    raise self.err(line, "one bone name", quote(" ".join(tok[1:])))
                bone.name = tok[1]
                bone.line = line
            elif key == "direction":
                bone.direction = self.floats(tok[1:], 3, line, "bone direction")
            elif key == "length":
                bone.length = self.floats(tok[1:], 1, line, "bone length")[0]
                if bone.length < 0:
                    raise self.err(line, "a non-negative bone length", quote(tok[1]))
            elif key == "axis":
                if len(tok) != 5:
                    raise self.err(line, "axis: 3 angles and an order such as XYZ",
                                   quote(" ".join(tok[1:])))
                bone.axis = self.floats(tok[1:4], 3, line, "bone axis")
                bone.axis_order = _axis_order(tok[4], self.path, line)
            elif key == "dof":
                dof = tuple(t.lower() for t in tok[1:])
                bad = [t for t in dof if t not in _DOFS]
                if bad:
                    raise self.err(line, "dof names from rx ry rz tx ty tz l", quote(bad[0]))
                if len(set(dof)) != len(dof):
                    raise self.err(line, "each dof once", quote(" ".join(tok[1:])))
                bone.dof = dof
            elif key == "limits":
                bone.limits = self.parse_limits(tok[1:], line, bone)
            elif key in ("bodymass", "cofmass"):
                setattr(bone, key, self.floats(tok[1:], 1, line, key)[0])
            else:
                raise self.err(line, "a bone field (id, name, direction, length, axis, dof, "
                               "limits, bodymass, cofmass) or 'end'", quote(tok[0]))
        for needed in ("name", "direction", "length"):
            if needed not in have:
                raise self.err(begin_line, f"a '{needed}' in the bone", "none")
        if "limits" in have and len(bone.limits) != len(bone.dof):
            raise self.err(begin_line, f"{len(bone.dof)} limits for bone '{quote(bone.name)}'",
                           f"{len(bone.limits)}")
        norm = float(np.linalg.norm(bone.direction))
        if norm < 1e-12 and bone.length > 0:
            raise self.err(bone.line, f"a non-zero direction for bone '{quote(bone.name)}'",
                           "0 0 0")
        if norm > 0:
            bone.direction = bone.direction / norm
        return bone

    def parse_limits(self, first: list[str], line: int, bone: AsfBone) -> list[tuple[float, float]]:
        """Limits ``(lo hi)`` pairs, one per dof, possibly over several lines."""
        text = " ".join(first)
        count = len(bone.dof)
        pairs = _limit_pairs(text)
        while len(pairs) < count:
            nxt = self.peek()
            if nxt is None or not nxt[1][0].startswith("("):
                break
            self.next_line()
            line = nxt[0]
            text += " " + " ".join(nxt[1])
            pairs = _limit_pairs(text)
        out = []
        for lo, hi in pairs:
            out.append((_limit_value(lo, self.path, line), _limit_value(hi, self.path, line)))
        if len(out) != count:
            raise self.err(line, f"{count} limit pairs for bone '{quote(bone.name or '?')}'",
                           f"{len(out)}")
        return out

    def parse_hierarchy(self, line: int) -> None:
        item = self.next_line()
        if item is None or item[1][0].lower() != "begin":
            raise self.err(item[0] if item else self.last_line, "'begin' after :hierarchy",
                           quote(" ".join(item[1])) if item else "the end of the file")
        hierarchy: dict[str, list[str]] = {}
        parent_of: dict[str, str] = {}
        #: the :hierarchy line that names each bone as a child, for depth errors
        self.parent_line: dict[str, int] = {}
        while True:
            item = self.next_line()
            if item is None:
                raise self.err(self.last_line, "'end' of :hierarchy", "the end of the file")
            line, tok = item
            if tok[0].lower() == "end":
                break
            if tok[0].startswith(":"):
                raise self.err(line, "'end' of :hierarchy", quote(tok[0]))
            parent, kids = tok[0], tok[1:]
            if parent != "root" and parent not in self.bones:
                raise self.err(line, "a bone defined in :bonedata",
                               f"unknown bone '{quote(parent)}'")
            for kid in kids:
                if kid not in self.bones:
                    what = ("the root as a child" if kid == "root"
                            else f"unknown bone '{quote(kid)}'")
                    raise self.err(line, "a bone defined in :bonedata", what)
                if kid in parent_of:
                    raise self.err(line, f"one parent for bone '{quote(kid)}'",
                                   f"'{quote(parent_of[kid])}' and '{quote(parent)}'")
                parent_of[kid] = parent
                self.parent_line[kid] = line
            hierarchy.setdefault(parent, []).extend(kids)
        # every bone must hang off the root, with no cycles
        reached = set()
        stack = ["root"]
        while stack:
            node = stack.pop()
            for kid in hierarchy.get(node, []):
                if kid in reached:
                    continue
                reached.add(kid)
                stack.append(kid)
        missing = [b for b in self.bones if b not in reached]
        if missing:
            cyc = [b for b in missing if b in parent_of]
            if cyc:
                raise self.err(line, "a hierarchy without cycles reaching every bone from root",
                               f"a cycle through '{quote(cyc[0])}'")
            raise self.err(line, f"bone '{quote(missing[0])}' in :hierarchy",
                           "no parent for it")
        self.hierarchy = hierarchy


def _assemble(p: _Parser) -> AsfFile:
    """The AsfFile of a parsed file: its skeleton, with one joint per bone (at the bone's
    start) plus an end site at the tip of every leaf bone, in metres."""
    assert p.hierarchy is not None and p.root_order is not None
    unit = p.length_unit_m if p.length_unit_m else conventions.INCH_M / p.length
    check_range(unit, MIN_UNIT_M, MAX_UNIT_M, p.path, None, "a length unit in metres",
                repr(unit))
    deg = p.angle == "deg"
    names: list[str] = ["root"]
    parents: list[int] = [-1]
    offsets: list[np.ndarray] = [p.root_position * unit]
    channels: list[tuple[str, ...]] = [p.root_order]
    rot_orders: list[str] = ["".join(c[1] for c in p.root_order if c.startswith("r"))]
    axes: list[np.ndarray] = [quat.from_euler(p.root_orientation, p.root_axis, deg)]
    ends: list[bool] = [False]
    joint_bones: list[str | None] = ["root"]
    taken = set(p.bones) | {"root"}

    # Depth first, children in file order, each leaf bone followed by its end site: the
    # order a recursive walk gives, with an explicit stack of (bone, parent joint, level).
    # The root is level 1; every joint, end sites included, must be under MAX_DEPTH.
    stack = [(kid, 0, 2) for kid in reversed(p.hierarchy.get("root", []))]
    #: joint indices of the bones with each axis order
    by_axis_order: dict[str, list[int]] = {}
    while stack:
        bone_name, parent_index, level = stack.pop()
        kids = p.hierarchy.get(bone_name, [])
        if level + (0 if kids else 1) >= MAX_DEPTH:
            raise p.err(p.parent_line.get(bone_name), f"a bone hierarchy under {MAX_DEPTH} "
                        "levels deep", "deeper nesting")
        bone = p.bones[bone_name]
        if parent_index == 0:
            offset = np.zeros(3)
        else:
            pb = p.bones[names[parent_index]]
            offset = pb.direction * pb.length * unit
        index = len(names)
        names.append(bone_name)
        parents.append(parent_index)
        offsets.append(offset)
        channels.append(bone.dof)
        rot_orders.append("".join(d[1] for d in bone.dof if d.startswith("r")))
        axes.append(quat.identity())  # filled in below, one batch per axis order
        by_axis_order.setdefault(bone.axis_order, []).append(index)
        ends.append(False)
        joint_bones.append(bone_name)
        stack.extend((kid, index, level + 1) for kid in reversed(kids))
        if not kids:
            end_name = f"{bone_name}_end"
            while end_name in taken:
                end_name += "_"
            taken.add(end_name)
            names.append(end_name)
            parents.append(index)
            offsets.append(bone.direction * bone.length * unit)
            channels.append(())
            rot_orders.append("")
            axes.append(quat.identity())
            ends.append(True)
            joint_bones.append(None)

    axes_array = np.array(axes)
    for order, joints in by_axis_order.items():
        # one call per order rather than per bone: the same numbers, in linear time
        angles = np.array([p.bones[names[j]].axis for j in joints])
        axes_array[joints] = quat.from_euler(angles, order, deg)
    skeleton = Skeleton(
        tuple(names),
        np.array(parents),
        np.array(offsets),
        tuple(channels),
        tuple(rot_orders),
        axes_array,
        np.array(ends),
    )
    return AsfFile(
        path=p.path,
        version=p.version,
        name=p.name,
        mass_scale=p.mass,
        length_scale=p.length,
        angle_unit=p.angle,
        documentation="\n".join(p.doc),
        root_order=p.root_order,
        root_axis_order=p.root_axis,
        root_position=p.root_position,
        root_orientation=p.root_orientation,
        bones=p.bones,
        children=p.hierarchy,
        skeleton=skeleton,
        joint_bones=tuple(joint_bones),
        length_unit_m=unit,
    )


def _axis_order(token: str, path: str, line: int) -> str:
    order = token.lower()
    if len(order) != 3 or set(order) != {"x", "y", "z"}:
        raise FormatError(path, line, "an axis order such as XYZ", quote(token))
    return order


def _limit_pairs(text: str) -> list[tuple[str, str]]:
    body = text.replace("(", " ( ").replace(")", " ) ").split()
    pairs = []
    k = 0
    while k + 3 < len(body) + 1 and k < len(body):
        if body[k] != "(" or k + 3 >= len(body) or body[k + 3] != ")":
            break
        pairs.append((body[k + 1], body[k + 2]))
        k += 4
    return pairs


def _limit_value(token: str, path: str, line: int) -> float:
    t = token.lower()
    if t in ("inf", "+inf", "infinity"):
        return float("inf")
    if t in ("-inf", "-infinity"):
        return float("-inf")
    return parse_float(token, path, line, "a limit value")


def asf_path_for(amc_path: str | os.PathLike[str]) -> Path | None:
    """The one ``.asf`` file beside an AMC file, or None if there are none or several.

    A file ``16.asf`` is preferred for ``16_15.amc`` (the CMU naming).
    """
    amc = Path(amc_path)
    candidates = sorted(amc.parent.glob("*.asf")) + sorted(amc.parent.glob("*.ASF"))
    candidates = sorted(set(candidates))
    if len(candidates) == 1:
        return candidates[0]
    prefix = amc.stem.split("_")[0]
    named = [c for c in candidates if c.stem == prefix]
    return named[0] if len(named) == 1 else None
