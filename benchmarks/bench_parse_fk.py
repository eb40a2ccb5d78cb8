"""Benchmark: parse all bundled AMC clips and run forward kinematics on every frame.

Compares the library (token-array AMC parsing, FK looping over joints and vectorised over
frames) with a plain per-frame Python reference: each frame read line by line into a dict,
then posed joint by joint with 4×4 matrices. The reference runs on a subset of frames and is
extrapolated to the whole set. Prints a markdown table.

Usage::

    python benchmarks/bench_parse_fk.py [--repeat 3] [--subset 300]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from motiongraph.core.fk import forward_kinematics
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.asf import AsfFile, read_asf

CMU = Path(__file__).parent.parent / "assets" / "mocap" / "cmu16"


def euler_matrix(angles_deg: dict[str, float], order: str) -> np.ndarray:
    """3×3 matrix of Euler angles applied in ``order`` (``"xyz"``: Rz @ Ry @ Rx)."""
    m = np.eye(3)
    for axis in order:
        a = math.radians(angles_deg.get(axis, 0.0))
        c, s = math.cos(a), math.sin(a)
        if axis == "x":
            r = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        elif axis == "y":
            r = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        else:
            r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        m = r @ m
    return m


def reference_parse(path: Path) -> list[dict[str, list[float]]]:
    """Frames as dicts of bone name → values, read line by line (no arrays)."""
    frames: list[dict[str, list[float]]] = []
    for line in path.read_text().split("\n"):
        tok = line.split()
        if not tok or tok[0].startswith((":", "#")):
            continue
        if len(tok) == 1 and tok[0].isdigit():
            frames.append({})
        else:
            frames[-1][tok[0]] = [float(t) for t in tok[1:]]
    return frames


def reference_fk(asf: AsfFile, frame: dict[str, list[float]]) -> np.ndarray:
    """World joint positions (J, 3) of one frame with 4×4 matrices, joint by joint."""
    sk = asf.skeleton
    unit = asf.length_unit_m
    axes = [euler_matrix(dict(zip("xyz", asf.bones[b].axis, strict=True)),
                         asf.bones[b].axis_order) if b not in (None, "root") else np.eye(3)
            for b in asf.joint_bones]
    world = [np.eye(4)] * sk.num_joints
    out = np.zeros((sk.num_joints, 3))
    for j in range(sk.num_joints):
        bone = asf.joint_bones[j]
        local = np.eye(4)
        if j == 0:
            vals = dict(zip(asf.root_order, frame["root"], strict=True))
            local[:3, :3] = euler_matrix({k[1]: v for k, v in vals.items() if k[0] == "r"},
                                         sk.rot_orders[0])
            local[:3, 3] = [vals.get(t, 0.0) * unit for t in ("tx", "ty", "tz")]
            world[0] = local
        else:
            if bone is not None and bone in frame:
                dofs = asf.bones[bone].dof
                angles = {d[1]: v for d, v in zip(dofs, frame[bone], strict=True) if d[0] == "r"}
                c = axes[j]
                local[:3, :3] = c @ euler_matrix(angles, sk.rot_orders[j]) @ c.T
            local[:3, 3] = sk.offsets[j]
            world[j] = world[sk.parents[j]] @ local
        out[j] = world[j][:3, 3]
    return out


def best_of(repeat: int, fn) -> tuple[float, object]:
    best = math.inf
    result = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of the library path (best)")
    ap.add_argument("--subset", type=int, default=300,
                    help="frames posed by the per-frame reference (extrapolated)")
    args = ap.parse_args()

    asf = read_asf(CMU / "16.asf")
    paths = sorted(CMU.glob("*.amc"))

    def parse_all():
        return [read_amc(p, asf) for p in paths]

    t_parse, clips = best_of(args.repeat, parse_all)
    frames = sum(c.num_frames for c in clips)
    t_fk, poses = best_of(args.repeat, lambda: [forward_kinematics(c)[0] for c in clips])
    t_both, _ = best_of(args.repeat, lambda: [forward_kinematics(c) for c in parse_all()])

    # the reference: one clip parsed per frame in Python, a subset of its frames posed
    ref_path = CMU / "16_15.amc"
    t0 = time.perf_counter()
    ref_frames = reference_parse(ref_path)
    t_ref_parse = (time.perf_counter() - t0) / len(ref_frames)
    subset = ref_frames[: args.subset]
    t0 = time.perf_counter()
    ref_pos = np.array([reference_fk(asf, f) for f in subset])
    t_ref_fk = (time.perf_counter() - t0) / len(subset)
    ours = poses[paths.index(ref_path)][: len(subset)]
    agree = float(np.max(np.abs(ref_pos - ours)))
    t_ref_total = (t_ref_parse + t_ref_fk) * frames

    rows = [
        ("parse 58 AMC (library)", frames, t_parse),
        ("FK (library)", frames, t_fk),
        ("parse + FK (library, one pass)", frames, t_both),
        (f"reference parse, per line (16_15, {len(ref_frames)} frames, extrapolated)",
         frames, t_ref_parse * frames),
        (f"reference FK, 4×4 per joint ({len(subset)} frames, extrapolated)",
         frames, t_ref_fk * frames),
        ("reference parse + FK (extrapolated)", frames, t_ref_total),
    ]
    print(f"{len(paths)} clips, {frames} frames, {clips[0].skeleton.num_joints} joints\n")
    print("| stage | frames | seconds | frames/s |")
    print("| --- | ---: | ---: | ---: |")
    for name, n, t in rows:
        print(f"| {name} | {n} | {t:.3f} | {n / t:,.0f} |")
    print(f"\nspeed-up of the library over the reference (parse + FK): "
          f"{t_ref_total / t_both:.0f}×; target: all frames in under 1 s "
          f"({'met' if t_both < 1.0 else 'NOT met'}: {t_both:.3f} s).")
    print(f"reference and library positions agree to {agree:.2e} m on the subset.")


if __name__ == "__main__":
    main()
