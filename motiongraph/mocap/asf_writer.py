"""Writing Acclaim ASF skeletons.

Mapping a skeleton to ASF bones
-------------------------------
In the model a joint sits where its bone *starts*; in ASF every bone has one
``direction · length`` vector and all its children start at its end. Each non-root joint
``j`` that is not an end site becomes the bone ``names[j]``, and its vector is the rest
offset of its children. Where that cannot hold, dof-less *connector* bones (like CMU's
``lhipjoint``) are inserted so that every joint keeps its world position:

* a child of the root with a non-zero offset hangs from a connector ``root → child``
  (ASF root children start at the root);
* when a joint's children have different offsets (BVH hips and chests), the children
  sharing the most common offset hang from the bone's end; each other group hangs from a
  connector starting there and ending at their start;
* an end-site joint gives its parent bone's vector; a leaf joint without one gets a short
  bone (1 cm along its incoming bone), which a reader turns into an extra end site.

Connectors are named ``"{child}_link"`` (made unique).

Degrees of freedom
------------------
A joint whose rotation channels are listed in their application order (every ASF joint,
and BVH joints with one rotation channel) keeps its channels as the ASF ``dof``. Other
joints (BVH ``Zrotation Xrotation Yrotation``) get ``dof rx ry rz`` (application order
``"xyz"``, the Acclaim reading), after any ``tx ty tz`` they have. Angles are written in
degrees (``:units angle deg``).

Units
-----
``:units length L`` means one ASF unit is ``0.0254 / L`` metres (the reader's rule). A
skeleton read from ASF keeps its scale (CMU's 0.45). A skeleton from elsewhere (BVH) is
written with ``length 1.0``: one ASF unit is one inch, 0.0254 m.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from motiongraph.core import conventions, quat
from motiongraph.core.atomic import atomic_write_text
from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import Skeleton
from motiongraph.mocap.asf import AsfBone, AsfFile
from motiongraph.mocap.channel_values import format_number, rotation_distance

#: Length of the bone given to a leaf joint that has no end site, metres.
SHORT_BONE_M = 0.01
#: ``:units length`` for skeletons that do not come from an ASF file (one unit = 1 inch).
DEFAULT_LENGTH_SCALE = 1.0


# -- the ASF plan --------------------------------------------------------------------------
@dataclass
class AsfBoneSpec:
    """One bone to write. Vectors are metres in world axes at rest; angles in degrees."""

    name: str
    parent: str
    joint: int | None
    vector: np.ndarray
    axis_deg: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axis_order: str = "xyz"
    axis_q: np.ndarray = field(default_factory=quat.identity)
    dof: tuple[str, ...] = ()
    rot_order: str = ""
    id: int = 0
    limits: list[tuple[float, float]] | None = None
    bodymass: float | None = None
    cofmass: float | None = None


@dataclass
class AsfPlan:
    """How a skeleton is written as ASF (and so which AMC lines a motion needs).

    Attributes
    ----------
    bones : list of AsfBoneSpec
        In writing order (parents first); ``joint`` is None for connector bones.
    root_dof : tuple of str
        The root's AMC channels (``order`` line), e.g. ``("tx", "ty", "tz", "rx", "ry", "rz")``.
    root_rot_order : str
        Application order of the root's rotation channels.
    root_position_m : (3,) metres
    length_unit_m : float
        Metres per ASF length unit.
    """

    bones: list[AsfBoneSpec]
    root_dof: tuple[str, ...]
    root_rot_order: str
    root_axis_deg: np.ndarray
    root_axis_order: str
    root_position_m: np.ndarray
    length_unit_m: float
    mass_scale: float = 1.0
    version: str = "1.10"
    name: str = "motiongraph"
    documentation: str = ""

    @property
    def length_scale(self) -> float:
        """The ``:units length`` value, ``0.0254 / length_unit_m``."""
        return conventions.INCH_M / self.length_unit_m


def _rotation_dofs(channels: tuple[str, ...]) -> str:
    return "".join(c[1] for c in channels if c[0] == "r")


def _keeps_channels(skeleton: Skeleton, j: int) -> bool:
    """Whether joint j's channels read as ASF dofs give its rotation convention."""
    return skeleton.rot_orders[j] == _rotation_dofs(skeleton.channels[j])


def _moving_rotation(motion: Motion | None, j: int) -> bool:
    if motion is None or motion.num_frames == 0:
        return False
    return bool(np.any(rotation_distance(motion.rotations[:, j], quat.identity()) > 1e-12))


def _joint_dofs(skeleton: Skeleton, j: int, motion: Motion | None) -> tuple[tuple[str, ...], str]:
    """(ASF dof tuple, rotation application order) for joint j."""
    chans = skeleton.channels[j]
    has_rot = any(c[0] == "r" for c in chans)
    if _keeps_channels(skeleton, j) and (has_rot or not _moving_rotation(motion, j)):
        return chans, skeleton.rot_orders[j]
    trans = tuple(c for c in ("tx", "ty", "tz") if c in chans)
    return (*trans, "rx", "ry", "rz"), "xyz"


def _axis_from_source(
    axis_q: np.ndarray, bone: AsfBone | None, deg: bool
) -> tuple[np.ndarray, str] | None:
    """The source bone's own axis numbers, when they give this axis."""
    if bone is None:
        return None
    angles = np.asarray(bone.axis, dtype=float)
    order = bone.axis_order
    q = quat.from_euler(angles, order, degrees=deg)
    if rotation_distance(q, axis_q) > 1e-9:
        return None
    return (angles if deg else np.rad2deg(angles)), order


def _axis_degrees(axis_q: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return quat.to_euler(axis_q, "xyz", degrees=True)


def plan_asf(
    skeleton: Skeleton,
    length_unit_m: float,
    source: AsfFile | None = None,
    motion: Motion | None = None,
) -> AsfPlan:
    """Decide the ASF bones, connectors and dofs for a skeleton (see the module notes).

    Parameters
    ----------
    skeleton : Skeleton
    length_unit_m : float
        Metres per ASF length unit.
    source : AsfFile, optional
        The ASF the skeleton was read from: its ids, limits, masses, documentation and
        axis numbers are kept for bones of the same name.
    motion : Motion, optional
        A clip to be written with it: joints without rotation channels that rotate in it
        get ``rx ry rz``, and a root without translation channels that moves gets
        ``tx ty tz``.
    """
    deg_src = source is not None and source.angle_unit == "deg"
    src_bones = source.bones if source is not None else {}
    names = skeleton.names
    taken = set(names) | {f"{n}_end" for n in names} | {"root"}

    def unique(base: str) -> str:
        name = base
        while name in taken:
            name += "_"
        taken.add(name)
        return name

    # Each bone's vector, and for every joint the step from its ASF parent's end to it.
    vectors: dict[int, np.ndarray] = {}
    extra: dict[int, np.ndarray] = {c: skeleton.offsets[c].copy() for c in skeleton.children(0)}
    for j in range(1, skeleton.num_joints):
        if skeleton.is_leaf_end_site(j):
            continue
        # children with equal offsets, first-seen order (a dict: linear in the children)
        by_offset: dict[tuple[float, ...], list[int]] = {}
        for c in skeleton.children(j):
            by_offset.setdefault(tuple(skeleton.offsets[c].tolist()), []).append(c)
        groups = list(by_offset.values())
        if groups:
            # the most common offset among real joints (end sites only if there are none)
            pool = [g for g in groups if any(not skeleton.is_leaf_end_site(c) for c in g)] or groups
            vectors[j] = skeleton.offsets[max(pool, key=len)[0]].copy()
        else:
            incoming = skeleton.offsets[j]
            norm = float(np.linalg.norm(incoming))
            direction = incoming / norm if norm > 1e-12 else np.array([0.0, 1.0, 0.0])
            vectors[j] = direction * SHORT_BONE_M
        for c in skeleton.children(j):
            extra[c] = skeleton.offsets[c] - vectors[j]

    used_ids: set[int] = set()
    next_id = [1]

    def new_id(src_id: int | None) -> int:
        if src_id is not None and src_id not in used_ids:
            used_ids.add(src_id)
            return src_id
        while next_id[0] in used_ids or next_id[0] in src_ids:
            next_id[0] += 1
        used_ids.add(next_id[0])
        return next_id[0]

    src_ids = {b.id for b in src_bones.values() if b.id is not None}
    bones: list[AsfBoneSpec] = []
    bone_of_joint: dict[int, str] = {0: "root"}
    links: dict[tuple[str, tuple[float, ...]], str] = {}

    def link(parent_bone: str, step: np.ndarray, base: str) -> str:
        key = (parent_bone, tuple(step.tolist()))
        if key not in links:
            links[key] = unique(f"{_asf_name(base)}_link")
            bones.append(AsfBoneSpec(name=links[key], parent=parent_bone, joint=None,
                                     vector=step.copy(), id=new_id(None)))
        return links[key]

    for j in range(1, skeleton.num_joints):
        parent_bone = bone_of_joint[int(skeleton.parents[j])]
        step = extra[j]
        if skeleton.is_leaf_end_site(j):
            if np.any(step):
                # a dof-less bone ending at the end site; the reader adds its tip joint
                link(parent_bone, step, names[j])
            continue
        if np.any(step):
            parent_bone = link(parent_bone, step, names[j])
        name = _asf_name(names[j])
        if name != names[j] or name == "root":
            name = unique(name + "_" if name == "root" else name)
        bone_of_joint[j] = name
        src = src_bones.get(name)
        dof, rot_order = _joint_dofs(skeleton, j, motion)
        axis_q = skeleton.axes[j]
        kept = _axis_from_source(axis_q, src, deg_src)
        axis_deg, axis_order = kept if kept is not None else (_axis_degrees(axis_q), "xyz")
        limits = None
        if src is not None and src.dof == dof and src.limits:
            limits = [
                (lo, hi) if deg_src or d[0] != "r" else (math.degrees(lo), math.degrees(hi))
                for d, (lo, hi) in zip(dof, src.limits, strict=True)
            ]
        bones.append(
            AsfBoneSpec(
                name=name, parent=parent_bone, joint=j, vector=vectors[j],
                axis_deg=np.asarray(axis_deg, dtype=float), axis_order=axis_order,
                axis_q=axis_q, dof=dof, rot_order=rot_order,
                id=new_id(src.id if src is not None else None),
                limits=limits,
                bodymass=src.bodymass if src is not None else None,
                cofmass=src.cofmass if src is not None else None,
            )
        )

    # the root
    root_chans = skeleton.channels[0]
    if _keeps_channels(skeleton, 0) and (
        any(c[0] == "r" for c in root_chans) or not _moving_rotation(motion, 0)
    ):
        root_dof, root_rot = root_chans, skeleton.rot_orders[0]
    else:
        trans = tuple(c for c in ("tx", "ty", "tz") if c in root_chans)
        root_dof, root_rot = (*trans, "rx", "ry", "rz"), "xyz"
    if motion is not None and motion.num_frames:
        fixed = [a for a, t in enumerate(("tx", "ty", "tz")) if t not in root_dof]
        moved = motion.root_positions[:, fixed] - skeleton.offsets[0, fixed]
        if fixed and np.any(np.abs(moved) > 1e-12):
            root_dof = ("tx", "ty", "tz", *(c for c in root_dof if c[0] != "t"))
    kept = None
    if source is not None:
        q = quat.from_euler(source.root_orientation, source.root_axis_order, degrees=deg_src)
        if rotation_distance(q, skeleton.axes[0]) <= 1e-9:
            angles = source.root_orientation
            kept = (angles if deg_src else np.rad2deg(angles)), source.root_axis_order
    root_axis_deg, root_axis_order = (
        kept if kept is not None else (_axis_degrees(skeleton.axes[0]), "xyz")
    )
    return AsfPlan(
        bones=bones,
        root_dof=tuple(root_dof),
        root_rot_order=root_rot,
        root_axis_deg=np.asarray(root_axis_deg, dtype=float),
        root_axis_order=root_axis_order,
        root_position_m=skeleton.offsets[0].copy(),
        length_unit_m=float(length_unit_m),
        mass_scale=source.mass_scale if source is not None else 1.0,
        version=(source.version or "1.10") if source is not None else "1.10",
        name=(source.name or "motiongraph") if source is not None else "motiongraph",
        documentation=source.documentation if source is not None else
        "written by motiongraph; one length unit is 0.0254 / length metres",
    )


def _asf_name(name: str) -> str:
    """A name the ASF and AMC readers take as one token (no spaces, no '#' comments)."""
    out = re.sub(r"[\s#]", "_", name) or "bone"
    return "_" + out if out.startswith(":") else out


def asf_text(plan: AsfPlan, precision: int = 6) -> str:
    """The ASF file text for a plan (:func:`plan_asf`)."""
    fmt = lambda v: format_number(float(v), precision)  # noqa: E731
    unit = plan.length_unit_m
    lines = [
        "# ASF skeleton written by motiongraph",
        f":version {plan.version}",
        f":name {plan.name}",
        ":units",
        f"  mass {fmt(plan.mass_scale)}",
        f"  length {format_number(plan.length_scale, max(precision, 9))}",
        "  angle deg",
    ]
    doc = [d for d in plan.documentation.split("\n") if d.strip()]
    if doc:
        lines.append(":documentation")
        lines.extend(f"  {d}" for d in doc)
    lines += [
        ":root",
        "  order " + " ".join(d.upper() for d in plan.root_dof),
        f"  axis {plan.root_axis_order.upper()}",
        "  position " + " ".join(fmt(v / unit) for v in plan.root_position_m),
        "  orientation " + " ".join(fmt(v) for v in plan.root_axis_deg),
        ":bonedata",
    ]
    for b in plan.bones:
        length_m = float(np.linalg.norm(b.vector))
        direction = b.vector / length_m if length_m > 0 else np.array([0.0, 0.0, 1.0])
        lines += [
            "  begin",
            f"    id {b.id}",
            f"    name {b.name}",
            "    direction " + " ".join(fmt(v) for v in direction),
            f"    length {fmt(length_m / unit)}",
            "    axis " + " ".join(fmt(v) for v in b.axis_deg) + f" {b.axis_order.upper()}",
        ]
        if b.dof:
            lines.append("    dof " + " ".join(b.dof))
            if b.limits:
                pairs = [f"({_limit(lo, precision)} {_limit(hi, precision)})"
                         for lo, hi in b.limits]
                lines.append("    limits " + pairs[0])
                lines.extend(f"           {p}" for p in pairs[1:])
        if b.bodymass is not None:
            lines.append(f"    bodymass {fmt(b.bodymass)}")
        if b.cofmass is not None:
            lines.append(f"    cofmass {fmt(b.cofmass)}")
        lines.append("  end")
    children: dict[str, list[str]] = {}
    for b in plan.bones:
        children.setdefault(b.parent, []).append(b.name)
    lines += [":hierarchy", "  begin"]
    for parent in ["root", *(b.name for b in plan.bones)]:
        if parent in children:
            lines.append(f"    {parent} " + " ".join(children[parent]))
    lines += ["  end", ""]
    return "\n".join(lines)


def _limit(v: float, precision: int) -> str:
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return format_number(v, precision)


def length_unit_for(
    motion: Motion | None = None,
    source: AsfFile | None = None,
    length_scale: float | None = None,
) -> float:
    """Metres per ASF unit for writing: explicit scale, else the source's, else from raw AMC.

    Parameters
    ----------
    motion : Motion, optional
        If it holds raw AMC numbers, the unit they were read with is recovered from the
        root translation (raw value × unit = metres).
    source : AsfFile, optional
    length_scale : float, optional
        An ``:units length`` value to use.

    Returns
    -------
    float
        ``0.0254 / length_scale``; ``0.0254`` (one inch, scale 1.0) when nothing says
        otherwise.
    """
    if length_scale is not None:
        if not length_scale > 0:
            raise ValueError(f"length_scale must be positive, got {length_scale}")
        return conventions.INCH_M / length_scale
    if source is not None:
        return float(source.length_unit_m)
    if motion is not None:
        unit = _raw_amc_unit(motion)
        if unit is not None:
            return unit
    return conventions.INCH_M / DEFAULT_LENGTH_SCALE


def _raw_amc_unit(motion: Motion) -> float | None:
    raw = motion.raw
    if raw is None or raw.format != "amc" or raw.values.shape[0] != motion.num_frames:
        return None
    ratios = []
    for axis, name in enumerate(("tx", "ty", "tz")):
        if (0, name) not in raw.layout:
            continue
        col = raw.values[:, raw.layout.index((0, name))]
        ok = np.abs(col) > 1e-6
        ratios.append(motion.root_positions[ok, axis] / col[ok])
    if not ratios:
        return None
    r = np.concatenate(ratios)
    if r.size == 0 or not np.all(r > 0):
        return None
    unit = float(np.median(r))
    if np.all(np.abs(r - unit) <= 1e-9 * unit):
        return unit
    return None


def skeleton_to_asf_text(
    skeleton: Skeleton,
    length_scale: float | None = None,
    source: AsfFile | None = None,
    precision: int = 6,
) -> str:
    """ASF text for a skeleton.

    Parameters
    ----------
    skeleton : Skeleton
    length_scale : float, optional
        ``:units length`` (metres per unit = 0.0254 / length_scale). Default: the
        source's, else 1.0 (one unit = one inch).
    source : AsfFile, optional
        The ASF the skeleton came from, for its metadata (see :func:`plan_asf`).
    precision : int
        Digits after the decimal point.
    """
    unit = length_unit_for(None, source, length_scale)
    return asf_text(plan_asf(skeleton, unit, source), precision)


def write_skeleton_asf(
    path: str | os.PathLike[str],
    skeleton: Skeleton | AsfFile,
    length_scale: float | None = None,
    precision: int = 6,
) -> None:
    """Write a skeleton (or a parsed ASF file, keeping its metadata) as ASF, atomically.

    Re-reading the file gives the same skeleton: joint names, parents, offsets (to the
    printed precision), channels, rotation orders and axes. Skeletons that need connector
    bones gain those as dof-less joints.

    Examples
    --------
    >>> from motiongraph.mocap.asf import read_asf  # doctest: +SKIP
    >>> write_skeleton_asf("copy.asf", read_asf("16.asf"))  # doctest: +SKIP
    """
    if isinstance(skeleton, AsfFile):
        text = skeleton_to_asf_text(skeleton.skeleton, length_scale, skeleton, precision)
    else:
        text = skeleton_to_asf_text(skeleton, length_scale, None, precision)
    atomic_write_text(path, text)
