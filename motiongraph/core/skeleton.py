"""The skeleton: joint names, parents, rest offsets and per-joint rotation conventions.

One model serves ASF/AMC and BVH (see :mod:`motiongraph.core.conventions`). Joints sit at bone
starts; end sites are joints with no degrees of freedom. Every joint's local rotation is a
quaternion in its parent's frame, so forward kinematics is the same for both formats.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from motiongraph.core import quat

#: Channel names used in :attr:`Skeleton.channels`: translations, rotations, and the
#: Acclaim bone-length channel ``l``.
CHANNEL_NAMES = ("tx", "ty", "tz", "rx", "ry", "rz", "l")


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint hierarchy.

    Attributes
    ----------
    names : tuple of str, (J,)
        Unique joint names. Joint 0 is the root.
    parents : (J,) int array
        Parent index of each joint, -1 for the root; ``parents[j] < j``.
    offsets : (J, 3) float array, metres
        Rest position of each joint relative to its parent, in the parent's frame.
        The root's offset is its rest position in the world.
    channels : tuple of tuple of str, (J,)
        The animated channels of each joint in the order the source file lists them
        (names from :data:`CHANNEL_NAMES`). End sites and dof-less bones have ``()``.
    rot_orders : tuple of str, (J,)
        The joint's rotation axes in the order they are *applied* (``"xyz"`` is
        Rz @ Ry @ Rx); ``""`` for a joint without rotation channels.
    axes : (J, 4) float array
        Each joint's fixed pre-rotation C (the Acclaim ``axis``): the local rotation is
        C · M · C⁻¹ where M is made from the channel angles. Identity for BVH.
    end_sites : (J,) bool array
        True for end-site joints (tips of leaf bones).
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    rot_orders: tuple[str, ...]
    axes: np.ndarray
    end_sites: np.ndarray
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        parents = np.asarray(self.parents, dtype=np.int64)
        offsets = np.asarray(self.offsets, dtype=np.float64)
        axes = np.asarray(self.axes, dtype=np.float64)
        end_sites = np.asarray(self.end_sites, dtype=bool)
        n = len(self.names)
        if parents.shape != (n,) or offsets.shape != (n, 3) or axes.shape != (n, 4):
            raise ValueError(
                f"skeleton arrays disagree: {n} names, parents {parents.shape}, "
                f"offsets {offsets.shape}, axes {axes.shape}"
            )
        if len(self.channels) != n or len(self.rot_orders) != n or end_sites.shape != (n,):
            raise ValueError("skeleton channels, rot_orders and end_sites need one entry a joint")
        if n == 0 or parents[0] != -1:
            raise ValueError("joint 0 must be the root (parent -1)")
        if np.any(parents[1:] < 0) or np.any(parents[1:] >= np.arange(1, n)):
            raise ValueError("every parent must come before its child")
        if len(set(self.names)) != n:
            raise ValueError("joint names must be unique")
        for arr in (parents, offsets, axes, end_sites):
            arr.setflags(write=False)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "end_sites", end_sites)
        object.__setattr__(self, "_index", {name: i for i, name in enumerate(self.names)})

    @property
    def num_joints(self) -> int:
        """J, the number of joints including end sites."""
        return len(self.names)

    @cached_property
    def ancestor_tables(self) -> tuple[np.ndarray, ...]:
        """Ancestor tables for forward kinematics by pointer jumping.

        Table ``s`` maps each joint to its ancestor ``2**s`` levels up, as a ``(J + 1,)``
        int64 array whose index ``J`` is a sentinel meaning "no ancestor" (it maps to
        itself). Multiplying every joint's transform by that of its table-``s`` entry, for
        ``s = 0, 1, …`` in turn, leaves each joint holding its full chain to the root after
        ``⌈log2(depth + 1)⌉`` steps. Computed once per skeleton (``parents`` is read-only).
        """
        parents = self.parents
        j = len(parents)
        depth = np.zeros(j, dtype=np.int64)
        for k in range(1, j):
            depth[k] = depth[parents[k]] + 1
        anc = np.append(np.where(parents < 0, j, parents), j)
        tables = []
        reach = 1
        while True:
            tables.append(anc)
            # the tables so far cover the 2·reach − 1 nearest ancestors
            if 2 * reach - 1 >= int(depth.max()):
                break
            anc = anc[anc]
            reach *= 2
        for table in tables:
            table.setflags(write=False)
        return tuple(tables)

    def index(self, name: str) -> int:
        """Index of the joint called ``name`` (KeyError if there is none)."""
        return self._index[name]

    def is_leaf_end_site(self, j: int) -> bool:
        """Whether joint ``j`` is an end site without children (an end site that has
        children is a joint like any other to the writers)."""
        return bool(self.end_sites[j]) and not self.children(j)

    @cached_property
    def _children_table(self) -> tuple[tuple[int, ...], ...]:
        """Each joint's direct children in index order, built in one pass over ``parents``
        so that walking a skeleton of any width costs time linear in its joints."""
        table: list[list[int]] = [[] for _ in self.names]
        for c, parent in enumerate(self.parents.tolist()):
            if parent >= 0:
                table[parent].append(c)
        return tuple(tuple(kids) for kids in table)

    def children(self, j: int) -> list[int]:
        """Indices of the direct children of joint ``j``, ascending."""
        return list(self._children_table[j])

    def has_translation(self) -> bool:
        """Whether any non-root joint has translation or length channels."""
        return any(
            c in ("tx", "ty", "tz", "l") for chans in self.channels[1:] for c in chans
        )

    def same_structure(self, other: Skeleton, atol: float = 1e-6) -> bool:
        """Whether ``other`` has the same joints, parents and rest offsets (within ``atol`` m)."""
        return (
            self.names == other.names
            and np.array_equal(self.parents, other.parents)
            and np.allclose(self.offsets, other.offsets, atol=atol)
            and np.allclose(np.abs(np.sum(self.axes * other.axes, axis=-1)), 1.0, atol=1e-9)
        )

    def scaled(self, factor: float) -> Skeleton:
        """The same skeleton with all lengths multiplied by ``factor``."""
        return Skeleton(
            self.names,
            self.parents,
            self.offsets * factor,
            self.channels,
            self.rot_orders,
            self.axes,
            self.end_sites,
        )


def make_skeleton(
    names: Sequence[str],
    parents: Sequence[int],
    offsets: np.ndarray,
    channels: Sequence[Sequence[str]] | None = None,
    rot_orders: Sequence[str] | None = None,
    axes: np.ndarray | None = None,
    end_sites: Sequence[bool] | None = None,
) -> Skeleton:
    """Build a :class:`Skeleton` with defaults (3 rotation channels "xyz", no axes).

    Parameters
    ----------
    names : J names
    parents : J parent indices (-1 for the root), parents first
    offsets : (J, 3) metres
    channels, rot_orders, axes, end_sites : optional, see :class:`Skeleton`
    """
    n = len(names)
    ends = [False] * n if end_sites is None else list(end_sites)
    if channels is None:
        channels = [
            () if ends[j] else (("tx", "ty", "tz") if j == 0 else ()) + ("rx", "ry", "rz")
            for j in range(n)
        ]
    if rot_orders is None:
        rot_orders = [
            "".join(c[1] for c in chans if c.startswith("r")) for chans in channels
        ]
    return Skeleton(
        tuple(names),
        np.asarray(parents),
        np.asarray(offsets, dtype=float),
        tuple(tuple(c) for c in channels),
        tuple(rot_orders),
        quat.identity((n,)) if axes is None else np.asarray(axes, dtype=float),
        np.asarray(ends, dtype=bool),
    )
