"""Reading what mgview's command line names: clips from files, or one graph file."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from motiongraph.core.errors import FormatError, MotionGraphError
from motiongraph.core.motion import Motion
from motiongraph.runtime.graph import MotionGraph


class UsageError(MotionGraphError):
    """A command line that cannot be shown or exported as given."""


def load_sources(
    paths: Sequence[str | os.PathLike[str]], asf: str | os.PathLike[str] | None = None
) -> list[Motion] | MotionGraph:
    """Read what the command line names: clips, or one graph file.

    Parameters
    ----------
    paths : sequence of path-like
        ``.amc`` and ``.bvh`` clips, each ``.asf`` being the skeleton of the ``.amc`` files
        after it; or one graph ``.bin`` on its own.
    asf : path-like, optional
        Skeleton of the ``.amc`` files that no positional ``.asf`` precedes (default: the one
        ``.asf`` beside each, as :func:`motiongraph.mocap.load.load_motion` finds it).

    Returns
    -------
    list of Motion, or MotionGraph

    Raises
    ------
    MotionGraphError
        A missing or malformed file, an unknown extension, or files that do not go together.
    """
    from motiongraph.mocap.asf import read_asf
    from motiongraph.mocap.load import load_motion

    ps = [Path(p) for p in paths]
    if not ps:
        raise UsageError("nothing to show: give MOTION.amc, MOTION.bvh, SKELETON.asf "
                         "MOTION.amc ... or graph.bin")
    for p in [*ps, *([Path(asf)] if asf is not None else [])]:
        if not p.is_file():
            raise MotionGraphError(f"{p}: no such file")
    graphs = [p for p in ps if p.suffix.lower() == ".bin"]
    if graphs:
        if len(ps) > 1:
            raise UsageError(f"{graphs[0]}: a graph file is viewed on its own, "
                             f"found {len(ps)} inputs")
        if asf is not None:
            raise UsageError(f"{asf}: --asf is for .amc files, not for a graph file")
        return MotionGraph.load(graphs[0])
    skeleton = read_asf(asf) if asf is not None else None
    used_option = asf is None
    pending: Path | None = None
    motions: list[Motion] = []
    for p in ps:
        ext = p.suffix.lower()
        if ext == ".asf":
            skeleton, pending = read_asf(p), p
        elif ext == ".amc":
            motions.append(load_motion(p, asf=skeleton))
            pending = None
            used_option = True
        elif ext == ".bvh":
            motions.append(load_motion(p))
        else:
            raise FormatError(p, None, "a .amc, .bvh, .asf or graph .bin file",
                              f"'{p.suffix or 'no extension'}'")
    if not motions:
        raise UsageError("nothing to show: a skeleton alone has no motion")
    if pending is not None:
        raise UsageError(f"{pending}: a skeleton must come before the .amc files it is for")
    if not used_option:
        raise UsageError(f"{asf}: --asf is for .amc files and none was given")
    return motions
