"""Loading any supported mocap file by its extension (.amc with its .asf, or .bvh), and a
skeleton alone (an .asf, or the hierarchy of a .bvh)."""

from __future__ import annotations

import os
from pathlib import Path

from motiongraph.core import conventions
from motiongraph.core.errors import FormatError
from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import Skeleton
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.asf import AsfFile, asf_path_for, read_asf
from motiongraph.mocap.bvh import read_bvh

SUPPORTED = (".amc", ".bvh")


def load_motion(
    path: str | os.PathLike[str],
    asf: AsfFile | str | os.PathLike[str] | None = None,
    fps: float | None = None,
    bvh_unit_m: float = conventions.BVH_DEFAULT_UNIT_M,
    asf_unit_m: float | None = None,
) -> Motion:
    """Read an AMC (with its ASF) or a BVH file.

    Parameters
    ----------
    path : path-like
        ``.amc`` or ``.bvh``.
    asf : AsfFile or path-like, optional
        The skeleton for an AMC file. Default: the one ``.asf`` file beside it.
    fps : float, optional
        Frame rate of an AMC file, overriding the rate its ``# motiongraph: fps`` header
        comment records (default: that comment's rate, else 120 Hz, CMU's). Ignored for
        BVH, which states its own.
    bvh_unit_m : float
        Metres per BVH length unit.
    asf_unit_m : float, optional
        Metres per ASF length unit (default from the ASF ``:units``).

    Raises
    ------
    FormatError
        Unsupported extension, a missing skeleton, or malformed content.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".bvh":
        return read_bvh(p, unit_m=bvh_unit_m)
    if ext == ".amc":
        if asf is None:
            found = asf_path_for(p)
            if found is None:
                raise FormatError(
                    p, None, "a skeleton for this AMC file (give it with --asf SKELETON.asf)",
                    "no single .asf file beside it",
                )
            asf = found
        if not isinstance(asf, AsfFile):
            asf = read_asf(asf, length_unit_m=asf_unit_m)
        return read_amc(p, asf, fps=fps)
    raise FormatError(p, None, "a .amc or .bvh motion file", f"'{p.suffix or 'no extension'}'")


#: What a skeleton file may be, for messages.
SKELETON_FILES = "a skeleton file: an .asf, or a .bvh whose hierarchy is used"


def read_skeleton(
    path: str | os.PathLike[str],
    bvh_unit_m: float = conventions.BVH_DEFAULT_UNIT_M,
) -> Skeleton:
    """The skeleton of an ``.asf`` file, or the hierarchy of a ``.bvh`` (its motion unused).

    Parameters
    ----------
    path : path-like
    bvh_unit_m : float
        Metres per BVH length unit.

    Raises
    ------
    FormatError
        Naming the file: another extension (an AMC clip is named as one), or an ASF or BVH
        that does not read.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".asf":
        return read_asf(p).skeleton
    if ext == ".bvh":
        return read_bvh(p, unit_m=bvh_unit_m).skeleton
    found = ("an AMC motion (its skeleton is the .asf beside it)" if ext == ".amc"
             else f"'{p.suffix or 'no extension'}'")
    raise FormatError(p, None, SKELETON_FILES, found)
