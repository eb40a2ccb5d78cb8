"""The loaded motion graph: a graph file's arrays, as the runtime reads them.

:class:`MotionGraph` reads a file written by :mod:`motiongraph.build.bake`, checks it against
:mod:`motiongraph.core.graphschema`, offers the small accessors that playback and search use,
and keeps the tables that search, planning and standing derive from it
(:meth:`MotionGraph.derived`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from motiongraph.core.errors import GraphFileError
from motiongraph.core.graphfile import read_graph_file
from motiongraph.core.graphschema import GraphDims, check_graph, upgrade_arrays
from motiongraph.core.skeleton import Skeleton

T = TypeVar("T")


@dataclass(frozen=True, eq=False)
class MotionGraph:
    """A baked graph, as the runtime uses it: checked against the schema when made, its
    arrays read-only.

    Attributes
    ----------
    arrays : dict of str to ndarray
        The arrays of :data:`motiongraph.core.graphschema.ARRAYS`, with those dtypes and
        shapes (F frames, N nodes, E edges, T transitions, J joints, S samples, C clips).
    meta : dict
        The metadata of :data:`motiongraph.core.graphschema.META`, plus ``format_version``
        when loaded from a file.
    skeleton : Skeleton
    dims : GraphDims
        The sizes F, N, E, T, J, S, C.
    path : str
        The file it was loaded from ("" if made from arrays).
    """

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]
    skeleton: Skeleton
    dims: GraphDims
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
        """Read and check a graph file (see :mod:`motiongraph.core.graphfile`).

        Raises
        ------
        GraphFileError
            Not a graph file, newer version, truncated or corrupt, or content that is not a
            valid graph (see :func:`motiongraph.core.graphschema.check_graph`).
        """
        gf = read_graph_file(path)
        meta = dict(gf.meta)
        meta["format_version"] = gf.version
        return cls.from_arrays(gf.arrays, meta, str(path))

    @classmethod
    def from_arrays(
        cls, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], path: str = ""
    ) -> MotionGraph:
        """Check arrays and metadata (as :func:`motiongraph.build.bake.bake` returns them)
        and wrap them; the arrays are made read-only. Arrays that older graphs lack are
        derived first (:func:`motiongraph.core.graphschema.upgrade_arrays`).

        Raises
        ------
        GraphFileError
            The first defect :func:`motiongraph.core.graphschema.check_graph` finds, or a
            skeleton the arrays and metadata do not make.
        """
        arrays = upgrade_arrays(arrays)
        dims = check_graph(arrays, meta, path)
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
        frozen = {}
        for name, arr in arrays.items():
            # views, so that the caller's arrays stay writeable and a graph's cannot change
            view = np.asarray(arr).view()
            view.flags.writeable = False
            frozen[name] = view
        return cls(frozen, dict(meta), skeleton, dims, path)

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
        """N, nodes."""
        return self.dims.N

    @property
    def num_edges(self) -> int:
        """E, edges."""
        return self.dims.E

    @property
    def num_frames(self) -> int:
        """F, frames stored."""
        return self.dims.F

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
