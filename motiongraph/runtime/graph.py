"""The loaded motion graph: a graph file's arrays, as the runtime reads them.

:class:`MotionGraph` reads a file written by :mod:`motiongraph.build.bake` (memory-mapped)
and offers the small accessors that playback and search use.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from motiongraph.core.errors import GraphFileError
from motiongraph.core.graphfile import read_graph_file
from motiongraph.core.graphschema import KIND
from motiongraph.core.skeleton import Skeleton

T = TypeVar("T")


@dataclass(frozen=True, eq=False)
class MotionGraph:
    """A baked graph, as the runtime uses it (arrays are read-only, often memory-mapped).

    Attributes
    ----------
    arrays : dict of str to ndarray
        See :func:`bake` for the names. Shapes: F frames, N nodes, E edges, T transitions.
    meta : dict
    skeleton : Skeleton
    path : str
    """

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]
    skeleton: Skeleton
    path: str = ""
    _derived: dict[Hashable, Any] = field(default_factory=dict, init=False, repr=False)

    def derived(self, key: Hashable, compute: Callable[[MotionGraph], T]) -> T:
        """A table derived from this graph's arrays, computed on first use and kept with
        the graph (search tables, route tables, per-weight costs).

        Parameters
        ----------
        key : hashable
            Names the table and whatever else it depends on (e.g. weight values).
        compute : callable(MotionGraph) -> table
            Called once per key.
        """
        try:
            return self._derived[key]
        except KeyError:
            out = self._derived[key] = compute(self)
            return out

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> MotionGraph:
        """Read a graph file (see :mod:`motiongraph.core.graphfile`).

        Raises
        ------
        GraphFileError
            Not a graph file, newer version, truncated or corrupt, or missing arrays.
        """
        gf = read_graph_file(path)
        meta = dict(gf.meta)
        meta["format_version"] = gf.version
        return cls.from_arrays(gf.arrays, meta, str(path))

    @classmethod
    def from_arrays(
        cls, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], path: str = ""
    ) -> MotionGraph:
        """Wrap arrays and metadata (as :func:`bake` returns them)."""
        if meta.get("kind") != KIND:
            raise GraphFileError(f"{path}: not a motion graph (kind {meta.get('kind')!r})")
        needed = ("frame_root", "frame_rot", "node_edge_ptr", "edge_delta", "trans_align")
        missing = [n for n in needed if n not in arrays]
        if missing:
            raise GraphFileError(f"{path}: incomplete graph file: no array '{missing[0]}'")
        sk_meta = meta["skeleton"]
        try:
            skeleton = Skeleton(
                tuple(sk_meta["names"]),
                np.array(arrays["skel_parents"], dtype=np.int64),
                np.array(arrays["skel_offsets"]),
                tuple(tuple(c) for c in sk_meta["channels"]),
                tuple(sk_meta["rot_orders"]),
                np.array(arrays["skel_axes"]),
                np.array(arrays["skel_end_sites"]),
            )
        except (ValueError, KeyError, TypeError) as exc:
            raise GraphFileError(f"{path}: inconsistent skeleton in graph file: {exc}") from None
        return cls(dict(arrays), dict(meta), skeleton, path)

    # -- sizes and metadata ----------------------------------------------------------------
    @property
    def fps(self) -> float:
        """Frame rate of the graph, Hz."""
        return float(self.meta["fps"])

    @property
    def window(self) -> int:
        """Blend length k in frames."""
        return int(self.meta["window"])

    @property
    def labels(self) -> list[str]:
        """Label names; ``edge_label`` values index this list."""
        return list(self.meta["labels"])

    @property
    def num_nodes(self) -> int:
        """N."""
        return int(self.arrays["node_frame"].shape[0])

    @property
    def num_edges(self) -> int:
        """E."""
        return int(self.arrays["edge_src"].shape[0])

    @property
    def num_frames(self) -> int:
        """Frames stored."""
        return int(self.arrays["frame_root"].shape[0])

    def out_edges(self, node: int) -> np.ndarray:
        """Indices of the edges leaving ``node`` (edges are sorted by source node)."""
        ptr = self.arrays["node_edge_ptr"]
        return np.arange(ptr[node], ptr[node + 1])

    def label_index(self, name: str) -> int | None:
        """Index of label ``name``, or None if the graph has none of it."""
        labels = self.labels
        return labels.index(name) if name in labels else None

    def clip_of_frame(self, frame: int) -> tuple[str, float]:
        """(clip name, 1-based source frame number) of a stored frame, for logs."""
        c = int(self.arrays["frame_clip"][frame])
        return self.meta["clips"][c]["name"], float(self.arrays["frame_source"][frame])
