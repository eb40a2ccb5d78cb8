"""Which joint of a clip drives which joint of the target: joint maps and name matching.

Three sources of correspondence, in this order:

1. a user's joint map (:func:`read_joint_map`), a TOML file whose ``[joints]`` table names,
   for target joints, the clip's joint that drives it::

       [joints]
       root = "Hips"          # target joint = the clip's joint
       lfemur = "LeftUpLeg"

   Joints the map does not mention are matched by identical names;
2. without a map, the shipped humanoid map (``maps/humanoid.toml``): each skeleton's names
   are read as CMU's canonical bone names through the rig family that matches the most of
   them (Mixamo and LAFAN1, the CMU BVH conversions, CMU's own ASF names), and joints with
   the same canonical name correspond; joints with identical names correspond too;
3. in both cases a paired joint's single end site (``head_end``) pairs with the other
   side's single end site.

A humanoid target (one the shipped map recognises) needs a partner for each of its required
joints (the hips, both legs to the foot, the head, both arms to the hand); any other target
needs one for every joint with rotation channels. What is missing is named in the error.
"""

from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from motiongraph.core.errors import FormatError
from motiongraph.core.skeleton import Skeleton

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: The advice every "cannot match" error ends with.
MAP_HINT = "give a joint map: --joint-map MAP.toml"


@dataclass(frozen=True)
class JointMap:
    """A user's joint map.

    Attributes
    ----------
    pairs : tuple of (target joint name, clip joint name)
        In the file's order; each clip joint and each target joint at most once.
    path : str
        The file it was read from, for messages.
    """

    pairs: tuple[tuple[str, str], ...]
    path: str = "joint map"


@dataclass(frozen=True)
class HumanoidMap:
    """The shipped map of common humanoid joint names onto CMU's bone names.

    Attributes
    ----------
    required : tuple of str
        Canonical joints a humanoid retarget must match.
    rigs : tuple of (rig family, {canonical name: names tried in order})
        In the file's order, CMU's own names first.
    """

    required: tuple[str, ...]
    rigs: tuple[tuple[str, dict[str, tuple[str, ...]]], ...]


@dataclass(frozen=True, eq=False)
class Correspondence:
    """The pairing of a clip's joints with the target's.

    Attributes
    ----------
    source_of : (J_target,) int64 array
        The clip joint driving each target joint, -1 for none.
    canonical : dict of str to int
        Target joint index of each canonical (CMU) name the humanoid map recognises in the
        target; empty for a target it does not recognise.
    """

    source_of: np.ndarray
    canonical: dict[str, int]

    def target_joint(self, canonical: str) -> int | None:
        """The target joint of a canonical name (``"lfemur"``), or None."""
        return self.canonical.get(canonical)


def read_joint_map(path: str | os.PathLike[str]) -> JointMap:
    """Read a user's joint map (a TOML ``[joints]`` table, target name = clip name).

    Raises
    ------
    FormatError
        A missing or unreadable file, invalid TOML, no ``[joints]`` table, a value that is
        not a joint name, or a clip joint named for two target joints.
    """
    p = Path(path)
    try:
        with open(p, "rb") as handle:
            data = tomllib.load(handle)
    except FileNotFoundError:
        raise FormatError(p, None, "a joint map (.toml)", "no such file") from None
    except tomllib.TOMLDecodeError as exc:
        # the line is an attribute from Python 3.14, and in the message before
        at = re.search(r"\(at line (\d+)", str(exc))
        line = getattr(exc, "lineno", None) or (int(at.group(1)) if at else None)
        raise FormatError(p, line, "valid TOML", str(exc).split(" (at line")[0]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(p, None, "a readable joint map", str(exc)) from None
    joints = data.get("joints")
    if not isinstance(joints, dict) or not joints:
        raise FormatError(p, None, 'a [joints] table (target = "clip joint")',
                          "none" if joints is None else repr(joints))
    pairs: list[tuple[str, str]] = []
    used: dict[str, str] = {}
    for target, source in joints.items():
        if not isinstance(source, str) or not source:
            raise FormatError(p, None, f'{target} = "a joint name of the clip"', repr(source))
        if source in used:
            raise FormatError(p, None, f"clip joint '{source}' for one target joint",
                              f"it for both {used[source]} and {target}")
        used[source] = target
        pairs.append((target, source))
    return JointMap(tuple(pairs), str(p))


def humanoid_map() -> HumanoidMap:
    """The shipped humanoid map (package data ``motiongraph/retarget/maps/humanoid.toml``)."""
    text = resources.files("motiongraph.retarget").joinpath("maps/humanoid.toml").read_text(
        encoding="utf-8")
    data = tomllib.loads(text)
    rigs: list[tuple[str, dict[str, tuple[str, ...]]]] = []
    canonical: dict[str, None] = {}
    for family, table in data["rigs"].items():
        names = {c: (v,) if isinstance(v, str) else tuple(v) for c, v in table.items()}
        canonical.update(dict.fromkeys(names))
        rigs.append((family, names))
    cmu = {c: (c,) for c in canonical}
    return HumanoidMap(tuple(data["required"]), (("cmu", cmu), *rigs))


def normalize_name(name: str) -> str:
    """A joint name without a namespace prefix, case-folded: ``mixamorig:Hips`` → ``hips``."""
    return name.rsplit(":", 1)[-1].casefold()


def canonical_names(skeleton: Skeleton, humanoid: HumanoidMap) -> dict[str, int]:
    """Joint index of each canonical name, through the rig family matching the most joints.

    A name matches exactly, else ignoring case and a namespace prefix. Families tie in the
    file's order (CMU's own names first). Returns ``{}`` when no family matches a joint.
    """
    exact = {n: j for j, n in enumerate(skeleton.names)}
    loose: dict[str, int] = {}
    for j, n in enumerate(skeleton.names):
        loose.setdefault(normalize_name(n), j)
    best: dict[str, int] = {}
    for _, table in humanoid.rigs:
        found: dict[str, int] = {}
        taken: set[int] = set()
        for canon, names in table.items():
            for n in names:
                j = exact.get(n, loose.get(normalize_name(n)))
                if j is not None and j not in taken:
                    found[canon] = j
                    taken.add(j)
                    break
        if len(found) > len(best):
            best = found
    return best


def correspond(
    source: Skeleton,
    target: Skeleton,
    joint_map: JointMap | None = None,
    *,
    source_label: str = "the clip",
    target_label: str = "the target skeleton",
    humanoid: HumanoidMap | None = None,
) -> Correspondence:
    """Pair the clip's joints with the target's (see the module docstring for the rules).

    Parameters
    ----------
    source, target : Skeleton
        The clip's skeleton and the one it goes onto.
    joint_map : JointMap, optional
        A user's map; without one the shipped humanoid map is used.
    source_label, target_label : str
        How messages name the two (file names).
    humanoid : HumanoidMap, optional
        The shipped map, if already read.

    Returns
    -------
    Correspondence

    Raises
    ------
    FormatError
        A map naming joints either skeleton lacks (each one named), or required target
        joints left without a partner (each one named).
    """
    humanoid = humanoid_map() if humanoid is None else humanoid
    canon_t = canonical_names(target, humanoid)
    source_of = np.full(target.num_joints, -1, dtype=np.int64)
    paired_sources: set[int] = set()

    def pair(t: int, s: int) -> None:
        if source_of[t] < 0 and s not in paired_sources:
            source_of[t] = s
            paired_sources.add(s)

    if joint_map is not None:
        _check_map_names(joint_map, source, source_label, target, target_label)
        for t_name, s_name in joint_map.pairs:
            pair(target.index(t_name), source.index(s_name))
    else:
        canon_s = canonical_names(source, humanoid)
        for canon, t in canon_t.items():
            if canon in canon_s:
                pair(t, canon_s[canon])
    s_index = {n: j for j, n in enumerate(source.names)}
    for t, name in enumerate(target.names):
        if name in s_index:
            pair(t, s_index[name])
    _pair_end_sites(source, target, source_of, pair)
    recognised = all(c in canon_t for c in humanoid.required)
    if recognised:
        needed = [(c, canon_t[c]) for c in humanoid.required]
    else:
        needed = [(target.names[t], t) for t in range(target.num_joints)
                  if any(ch[0] == "r" for ch in target.channels[t])]
    missing = [label for label, t in needed if source_of[t] < 0]
    if missing:
        what = "humanoid" if recognised else "rotating"
        # the names go in "expected": FormatError shortens what it found
        raise FormatError(
            source_label, None,
            f"a joint for each {what} joint of {target_label} ({MAP_HINT}); none matches "
            f"{', '.join(missing)}",
            f"{len(missing)} unmatched",
        ) from None
    canonical = canon_t if recognised else {}
    return Correspondence(source_of, canonical)


def _check_map_names(
    joint_map: JointMap, source: Skeleton, source_label: str, target: Skeleton,
    target_label: str,
) -> None:
    """FormatError naming every joint of the map that either skeleton lacks."""
    for names, sk, label in (
        ([s for _, s in joint_map.pairs], source, source_label),
        ([t for t, _ in joint_map.pairs], target, target_label),
    ):
        have = set(sk.names)
        lacking = [n for n in names if n not in have]
        if lacking:
            listed = ", ".join(f"'{n}'" for n in lacking)
            raise FormatError(
                joint_map.path, None,
                f"only joints that {label} has (it has no {listed})",
                f"{len(lacking)} such name{'s' if len(lacking) > 1 else ''} in the map",
            )


def _pair_end_sites(source: Skeleton, target: Skeleton, source_of: np.ndarray, pair) -> None:
    """Pair the single end site of each paired joint with its partner's single end site."""
    for t in range(target.num_joints):
        s = int(source_of[t])
        if s < 0:
            continue
        t_kids, s_kids = target.children(t), source.children(s)
        if (len(t_kids) == 1 and len(s_kids) == 1 and target.is_leaf_end_site(t_kids[0])
                and source.is_leaf_end_site(s_kids[0])):
            pair(t_kids[0], s_kids[0])
