"""Retargeting benchmark: every shared CMU subject onto subject 16's skeleton.

For the first ``--clips`` clips of each subject folder in ``MOCAP/cmu`` (all of them with
``--clips 0``), retarget onto ``assets/mocap/cmu16/16.asf`` and report per subject:

- the largest bone-length error of the output against the target's rest lengths (mm);
- foot skate (``motiongraph.sim.quality.foot_skate``, cm/s, toes, the source's own 120 Hz):
  the source's, the output's with contacts detected on the output, the output's on the
  source's contact frames, and that divided by the leg ratio s (the root path is scaled by
  s, so a slide of the source becomes s times as fast: skate / s is the like-for-like
  figure);
- the floor height (lowest foot joint over the clip, cm) of the source and the output (the
  default floor rule keeps it in proportion: output = s × source);
- time to load and time to retarget each clip (ms), and frames retargeted per second.

Foot locking is not applied: the build bakes clips as they are and the runtime's
``FootLocker`` plants the feet at playback, so the skate here is what the build sees.

Usage: ``python benchmarks/bench_retarget.py [MOCAP] [--clips N]`` (MOCAP defaults to
``../shared/mocap`` beside the repository).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from motiongraph.core.contacts import foot_contacts
from motiongraph.mocap.asf import read_asf
from motiongraph.mocap.load import load_motion
from motiongraph.retarget import retarget
from motiongraph.retarget.ground import FEET, floor_height, foot_joints, leg_ratio
from motiongraph.retarget.jointmap import correspond
from motiongraph.sim.quality import foot_skate

ROOT = Path(__file__).resolve().parent.parent


def toes(skeleton) -> np.ndarray:
    return np.array([skeleton.index("ltoes"), skeleton.index("rtoes")])


def bone_error_mm(motion) -> float:
    """Largest |bone length − rest length| over all frames and bones, millimetres."""
    sk = motion.skeleton
    pos = motion.positions()
    lengths = np.linalg.norm(pos[:, 1:] - pos[:, sk.parents[1:]], axis=-1)
    return float(np.max(np.abs(lengths - np.linalg.norm(sk.offsets[1:], axis=1)))) * 1000


def contacts_of(motion, pos) -> np.ndarray:
    f = motion.num_frames
    return foot_contacts(pos, np.array([0]), np.array([f]), motion.fps, toes(motion.skeleton))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mocap", nargs="?", default=str(ROOT.parent / "shared" / "mocap"),
                    help="the shared mocap folder (with cmu/SS/*.amc)")
    ap.add_argument("--clips", type=int, default=3, help="clips per subject (0: all)")
    args = ap.parse_args(argv)
    cmu = Path(args.mocap) / "cmu"
    if not cmu.is_dir():
        print(f"bench_retarget: no folder {cmu}", file=sys.stderr)
        return 2
    target = read_asf(ROOT / "assets" / "mocap" / "cmu16" / "16.asf").skeleton
    t_feet = foot_joints(target, [target.index(n) for n in FEET])
    print(f"target 16.asf; {args.clips or 'all'} clips per subject from {cmu}")
    head = (f"{'subj':>4} {'clips':>5} {'frames':>7} {'s':>6} {'bone mm':>8} "
            f"{'skate src':>9} {'out':>6} {'out@src':>7} {'/s':>6} {'floor src':>9} "
            f"{'out':>6} {'load ms':>8} {'ret ms':>7} {'kfr/s':>6}")
    print(head)
    totals = {"frames": 0, "ret": 0.0, "load": 0.0, "clips": 0}
    worst_bone = 0.0
    for folder in sorted(p for p in cmu.iterdir() if p.is_dir()):
        asfs = sorted(folder.glob("*.asf"))
        clips = sorted(folder.glob("*.amc"))
        if len(asfs) != 1 or not clips:
            continue
        if args.clips:
            clips = clips[: args.clips]
        asf = read_asf(asfs[0])
        rows = []
        for clip in clips:
            t0 = time.perf_counter()
            src = load_motion(clip, asf)
            t1 = time.perf_counter()
            out = retarget(src, target, target_label="16.asf")
            t2 = time.perf_counter()
            ps, po = src.positions(), out.positions()
            c_src = contacts_of(src, ps)
            s = leg_ratio(src.skeleton, target, correspond(src.skeleton, target))
            s_feet = foot_joints(src.skeleton, [src.skeleton.index(n) for n in FEET])
            rows.append((
                src.num_frames, s, bone_error_mm(out),
                foot_skate(ps, src.fps, toes(src.skeleton)),
                foot_skate(po, out.fps, toes(target)),
                foot_skate(po, out.fps, toes(target), contacts=c_src),
                floor_height(ps, s_feet) * 100, floor_height(po, t_feet) * 100,
                (t1 - t0) * 1000, (t2 - t1) * 1000,
            ))
        a = np.array(rows, dtype=float)
        frames = int(a[:, 0].sum())
        s = float(np.nanmedian(a[:, 1]))
        worst_bone = max(worst_bone, float(a[:, 2].max()))
        skate = np.nanmean(a[:, 3:6], axis=0)
        ret_ms = float(a[:, 9].sum())
        totals["frames"] += frames
        totals["ret"] += ret_ms
        totals["load"] += float(a[:, 8].sum())
        totals["clips"] += len(rows)
        print(f"{folder.name:>4} {len(rows):>5} {frames:>7} {s:>6.3f} {a[:, 2].max():>8.1e} "
              f"{skate[0]:>9.2f} {skate[1]:>6.2f} {skate[2]:>7.2f} {skate[2] / s:>6.2f} "
              f"{a[:, 6].min():>9.2f} {a[:, 7].min():>6.2f} {a[:, 8].mean():>8.1f} "
              f"{a[:, 9].mean():>7.1f} {frames / ret_ms:>6.1f}")
    print(f"all: {totals['clips']} clips, {totals['frames']} frames; retarget "
          f"{totals['ret'] / 1000:.2f} s ({totals['frames'] / totals['ret']:.1f} kframes/s, "
          f"{totals['ret'] / totals['clips']:.1f} ms a clip), load {totals['load'] / 1000:.2f} s; "
          f"worst bone-length error {worst_bone:.1e} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
