"""Saving motion by file extension: ``.bvh``, or ``.amc`` (with the ``.asf`` beside it)."""

from __future__ import annotations

import os
from pathlib import Path

from motiongraph.core.errors import MotionGraphError
from motiongraph.core.motion import Motion


def save_motion(path: str | os.PathLike[str], motion: Motion) -> list[Path]:
    """Write ``motion`` to ``path`` (atomically); return the files written.

    ``.bvh`` writes centimetres; ``.amc`` also writes the skeleton as ``<name>.asf``.

    Raises
    ------
    MotionGraphError
        An unsupported extension or a missing folder.
    """
    p = Path(path)
    if not p.parent.exists():
        raise MotionGraphError(f"{p}: the folder {p.parent} does not exist")
    ext = p.suffix.lower()
    if ext == ".bvh":
        from motiongraph.mocap.bvh_writer import write_bvh

        write_bvh(p, motion)
        return [p]
    if ext == ".amc":
        from motiongraph.mocap.amc_writer import write_amc

        asf = p.with_suffix(".asf")
        write_amc(p, motion, asf_path=asf)
        return [p, asf]
    raise MotionGraphError(f"{p}: expected a .bvh or .amc output file, found '{p.suffix}'")
