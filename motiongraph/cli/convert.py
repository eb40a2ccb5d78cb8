"""mgconvert: convert motion capture between ASF/AMC and BVH, resample, rescale.

Examples
--------
::

    mgconvert 16.asf 16_15.amc -o 16_15.bvh       # AMC + its skeleton to BVH (cm)
    mgconvert 16_15.amc -o 16_15.bvh              # the one .asf beside it is used
    mgconvert walk.bvh -o walk.amc                # writes walk.amc and walk.asf
    mgconvert walk.bvh -o walk30.bvh --fps 30     # resample (slerp) to 30 Hz
    mgconvert walk.bvh -o walk_m.bvh --scale 0.01 # lengths × 0.01 (cm numbers to m numbers)
    mgconvert 127_03.amc -o 127_03_on16.amc --skeleton 16.asf   # retarget onto subject 16
    mgconvert rig.bvh -o rig_on16.bvh --skeleton 16.asf --joint-map rig.toml

The output format follows the output's extension; an ``.amc`` output gets its ``.asf``
beside it (unless that is the input skeleton itself, or the ``--skeleton`` file, which is
kept). ``--skeleton FILE`` retargets the clip onto that skeleton first (an ``.asf``, or a
``.bvh`` whose hierarchy is used; see :mod:`motiongraph.retarget`), ``--joint-map`` says
which clip joint drives which target joint. Outputs are written
atomically: on any error no output file is left. An ``.amc`` and its ``.asf`` are written
as a pair (:func:`motiongraph.core.atomic.atomic_open_group`): both go to temporary files
first, then the ``.asf`` is renamed into place and the ``.amc`` after it, so even a killed
run never leaves a new ``.amc`` beside an old or missing ``.asf``. Malformed input exits
with status 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from motiongraph.build.target import claim_targets
from motiongraph.cli.common import ToolParser, bounded_float, bounded_int, run_cli
from motiongraph.core import conventions
from motiongraph.core.errors import FormatError, MotionGraphError
from motiongraph.core.motion import Motion, RawChannels
from motiongraph.core.resample import resample
from motiongraph.core.skeleton import Skeleton
from motiongraph.mocap.amc import CMU_FPS, read_amc
from motiongraph.mocap.amc_writer import write_amc
from motiongraph.mocap.asf import AsfFile, asf_path_for, read_asf
from motiongraph.mocap.bvh import read_bvh
from motiongraph.mocap.bvh_writer import write_bvh
from motiongraph.mocap.load import read_skeleton
from motiongraph.retarget import read_joint_map, retarget
from motiongraph.retarget.choose import keeps_local_rotations

PROG = "mgconvert"


class UsageError(MotionGraphError):
    """A command line that names files that cannot be used together."""


#: Ranges of the numeric options. Lengths stay within a factor 1000 of the input's, so
#: every number written is finite and reads back.
FPS_RANGE_HZ = (1.0, 1000.0)
SCALE_RANGE = (1e-3, 1e3)
BVH_UNIT_RANGE_M = (1e-4, 10.0)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mgconvert."""
    p = ToolParser(
        prog=PROG,
        description="Convert motion capture between ASF/AMC and BVH (the output's "
        "extension picks the format); optionally resample and rescale.",
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="MOTION.bvh, MOTION.amc, or SKELETON.asf MOTION.amc")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output .bvh, or .amc (the .asf is written beside it)")
    p.add_argument("--asf", metavar="SKELETON.asf",
                   help="skeleton of an AMC input (default: the one .asf beside it)")
    fps = bounded_float(*FPS_RANGE_HZ, "Hz")
    p.add_argument("--fps", type=fps, help="resample to this frame rate (Hz)")
    p.add_argument("--scale", type=bounded_float(*SCALE_RANGE), default=1.0,
                   help="multiply all lengths and positions by this factor (default 1)")
    p.add_argument("--amc-fps", type=fps, default=None,
                   help="frame rate of an AMC input (default: the rate its '# motiongraph: "
                   f"fps' header comment records, else {CMU_FPS:g}, CMU's)")
    p.add_argument("--bvh-unit-m", type=bounded_float(*BVH_UNIT_RANGE_M, "metres"),
                   default=conventions.BVH_DEFAULT_UNIT_M,
                   help="metres per BVH length unit, for BVH input and output "
                   "(default 0.01: centimetres)")
    p.add_argument("--skeleton", metavar="FILE",
                   help="retarget the clip onto this skeleton: an .asf, or a .bvh whose "
                   "hierarchy is used")
    p.add_argument("--joint-map", metavar="MAP.toml",
                   help="with --skeleton: which clip joint drives which target joint "
                   "([joints] table, target = \"clip joint\"; default: same names and the "
                   "shipped humanoid map)")
    p.add_argument("--precision", type=bounded_int(0, 15), default=6,
                   help="digits after the decimal point in the output (default 6)")
    return p


def scale_motion(motion: Motion, factor: float) -> Motion:
    """The clip with every length and position multiplied by ``factor``.

    Raw file numbers are kept, with their length columns (``tx ty tz l``) scaled the same
    way, so writers can still reuse the file's angles.
    """
    if factor == 1.0:
        return motion
    raw = motion.raw
    if raw is not None:
        values = raw.values.copy()
        for col, (_, name) in enumerate(raw.layout):
            if name[0] == "t" or name == "l":
                values[:, col] *= factor
        raw = RawChannels(raw.format, values, raw.layout)
    return replace(
        motion,
        skeleton=motion.skeleton.scaled(factor),
        root_positions=motion.root_positions * factor,
        translations=None if motion.translations is None else motion.translations * factor,
        raw=raw,
    )


def _load(args: argparse.Namespace) -> tuple[Motion, AsfFile | None, list[Path]]:
    """The input clip, its ASF (for AMC input) and the files read."""
    paths = [Path(p) for p in args.inputs]
    if len(paths) > 2:
        raise UsageError(f"expected one motion file (or SKELETON.asf MOTION.amc), "
                         f"found {len(paths)} inputs")
    asfs = [p for p in paths if p.suffix.lower() == ".asf"]
    motions = [p for p in paths if p.suffix.lower() != ".asf"]
    if len(motions) != 1 or (len(paths) == 2 and len(asfs) != 1):
        raise UsageError("expected one motion file (.amc or .bvh), optionally after its "
                         ".asf skeleton, found " + " ".join(str(p) for p in paths))
    motion_path = motions[0]
    ext = motion_path.suffix.lower()
    if args.asf is not None:
        asfs.append(Path(args.asf))
    if ext == ".bvh":
        if asfs:
            raise UsageError(f"{asfs[0]}: a BVH input needs no ASF skeleton")
        return read_bvh(motion_path, unit_m=args.bvh_unit_m), None, [motion_path]
    if ext != ".amc":
        raise FormatError(motion_path, None, "a .amc or .bvh motion file",
                          f"'{motion_path.suffix or 'no extension'}'")
    if len(asfs) > 1:
        raise UsageError("expected one ASF skeleton, found " + " ".join(map(str, asfs)))
    asf_path = asfs[0] if asfs else asf_path_for(motion_path)
    if asf_path is None:
        raise FormatError(motion_path, None,
                          "a skeleton for this AMC file (give it: mgconvert SKEL.asf MOTION.amc)",
                          "no single .asf file beside it")
    asf = read_asf(asf_path)
    return read_amc(motion_path, asf, fps=args.amc_fps), asf, [asf_path, motion_path]


def convert(args: argparse.Namespace) -> str:
    """Do the conversion described by parsed arguments; return the one-line summary."""
    out = Path(args.output)
    kind = out.suffix.lower()
    if kind not in (".bvh", ".amc"):
        raise UsageError(f"{out}: expected an output ending in .bvh or .amc, "
                         f"found '{out.suffix or 'no extension'}'")
    if not out.parent.is_dir():
        raise UsageError(f"{out}: expected an existing folder for the output, "
                         f"found no folder '{out.parent}'")
    if args.joint_map is not None and args.skeleton is None:
        raise UsageError(f"{args.joint_map}: a joint map needs --skeleton (the target)")
    motion, asf, _ = _load(args)
    onto = ""
    if args.skeleton is not None:
        source = motion.skeleton
        motion, asf = _retarget(motion, args)
        onto = f", retargeted onto {Path(args.skeleton).name}"
        if kind == ".amc" and not keeps_local_rotations(source, motion.skeleton,
                                                        _joint_map(args)):
            motion = replace(motion, skeleton=full_rotation_dofs(motion.skeleton))
    motion = scale_motion(motion, args.scale)
    if args.fps is not None:
        motion = resample(motion, args.fps)
    outputs = [out] if kind == ".bvh" else [out, out.with_suffix(".asf")]
    try:
        with claim_targets(outputs, PROG) as removed:
            for tmp in removed:
                print(f"{PROG}: removed {tmp.name}, left by a run that was killed",
                      file=sys.stderr)
            written = _write(out, kind, motion, asf, args)
    except OSError as exc:
        if exc.filename is not None:  # run_cli names its target (the temp file's, mapped)
            raise
        # A failed write (disk full) carries no file name: name the output.
        raise UsageError(f"{out}: cannot write: {exc.strerror or exc}") from None
    return (
        f"{PROG}: wrote {' and '.join(str(p) for p in written)}: {motion.num_frames} frames "
        f"at {motion.fps:g} fps ({motion.duration:.3f} s), {motion.skeleton.num_joints} joints"
        f"{onto}"
    )


def _retarget(motion: Motion, args: argparse.Namespace) -> tuple[Motion, AsfFile | None]:
    """The clip on the ``--skeleton`` file's skeleton, and that file's ASF (None for a BVH)."""
    path = Path(args.skeleton)
    target_asf = read_asf(path) if path.suffix.lower() == ".asf" else None
    target = (target_asf.skeleton if target_asf is not None
              else read_skeleton(path, bvh_unit_m=args.bvh_unit_m))
    return retarget(motion, target, _joint_map(args), target_label=path.name), target_asf


def _joint_map(args: argparse.Namespace):
    return None if args.joint_map is None else read_joint_map(args.joint_map)


def full_rotation_dofs(skeleton: Skeleton) -> Skeleton:
    """The skeleton with ``rx ry rz`` on every joint that rotates about fewer axes.

    A clip retargeted across rest poses turns its joints about any axis; an AMC written with
    the target's own dofs (CMU's knee has ``rx`` only) would drop the other turns, so its
    ASF gets all three.
    """
    channels, orders = [], []
    for chans, order in zip(skeleton.channels, skeleton.rot_orders, strict=True):
        rots = [c for c in chans if c[0] == "r"]
        if rots and len(rots) < 3:
            chans = (*(c for c in chans if c[0] != "r"), "rx", "ry", "rz")
            order = "xyz"
        channels.append(tuple(chans))
        orders.append(order)
    return Skeleton(skeleton.names, skeleton.parents, skeleton.offsets, tuple(channels),
                    tuple(orders), skeleton.axes, skeleton.end_sites)


def _write(
    out: Path, kind: str, motion: Motion, asf: AsfFile | None, args: argparse.Namespace
) -> list[Path]:
    """Write ``motion`` to ``out`` (and its .asf beside an .amc); return the files written."""
    written = [out]
    if kind == ".bvh":
        write_bvh(out, motion, unit_m=args.bvh_unit_m, precision=args.precision)
    else:
        asf_out: Path | None = out.with_suffix(".asf")
        if asf is not None and asf_out.exists() and asf_out.samefile(asf.path):
            # the input skeleton itself: keep it (the AMC keeps its bones and dofs)
            if args.scale != 1.0:
                raise UsageError(f"{asf_out}: the scaled skeleton would overwrite the input "
                                 "skeleton; choose another output name")
            if motion.skeleton.channels != asf.skeleton.channels:
                raise UsageError(f"{asf_out}: the retargeted clip turns bones about axes this "
                                 "skeleton has no dof for; choose another output name")
            asf_out = None
        write_amc(out, motion, asf_out, precision=args.precision, source_asf=asf)
        if asf_out is not None:
            written.append(asf_out)
    return written


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    print(convert(args))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mgconvert``; returns the exit status (0, 2 on bad input)."""
    return run_cli(PROG, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
