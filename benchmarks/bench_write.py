"""Benchmark: peak memory and time of writing a long clip as BVH and as AMC + ASF.

A bundled take is tiled to ``--minutes`` of frames at its own rate (120 Hz: 10 minutes are
72,000 frames) and written by :func:`motiongraph.mocap.bvh_writer.write_bvh` or
:func:`motiongraph.mocap.amc_writer.write_amc`. Each case runs in a fresh process, which
reports its resident memory once the clip is built, the peak resident memory during the
write (Linux ``VmHWM``, reset before the write through ``/proc/self/clear_refs``), the
write's wall time and the file size. Prints a markdown table.

The ``recording`` cases write what ``mgplay --record`` and ``bench_soak.py`` write: the
tiled take's frames appended one by one to a :class:`motiongraph.sim.recording.Recording`
(spilled to a temporary file) and its :meth:`~motiongraph.sim.recording.Recording.motion`,
whose arrays map that file. The pages of the map that the write reads count in the
resident memory as file-backed pages (reclaimable, not the process's own), so the table
also gives the file-backed resident memory after the write (``RssFile``).

``--code FOLDER`` runs the cases against another checkout of the package (for example
the commit before a change, from ``git worktree add`` or ``git archive``), so before and
after are measured by the same script.

Usage::

    python benchmarks/bench_write.py [--minutes 10] [--code FOLDER]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CMU = ROOT / "assets" / "mocap" / "cmu16"
BVH = ROOT / "assets" / "mocap" / "bvh" / "16_15.bvh"
#: (name, source, output format) of the cases.
CASES = (
    ("AMC take -> BVH", "amc", "bvh"),
    ("AMC take -> AMC + ASF", "amc", "amc"),
    ("BVH take -> BVH", "bvh", "bvh"),
    ("recording -> BVH", "recording", "bvh"),
    ("recording -> AMC + ASF", "recording", "amc"),
)


def _status_kib(field: str) -> int:
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"no {field} in /proc/self/status")


def tiled(motion, frames: int):
    """The clip repeated end to end (raw file numbers too) to ``frames`` frames."""
    from dataclasses import replace

    import numpy as np

    from motiongraph.core.motion import RawChannels

    reps = -(-frames // motion.num_frames)

    def tile(a):
        return None if a is None else np.concatenate([a] * reps)[:frames]

    raw = motion.raw
    if raw is not None:
        raw = RawChannels(raw.format, tile(raw.values), raw.layout)
    return replace(motion, root_positions=tile(motion.root_positions),
                   rotations=tile(motion.rotations), translations=tile(motion.translations),
                   raw=raw)


def recorded(motion):
    """The clip as a run's recording gives it: its frames appended one by one to a
    :class:`~motiongraph.sim.recording.Recording`, then the recording's clip (arrays that
    map its spill file)."""
    from motiongraph.sim.recording import Recording

    recording = Recording(motion.skeleton, motion.fps)
    for root, rotations in zip(motion.root_positions, motion.rotations, strict=True):
        recording.append(root, rotations)
    return recording.motion(motion.name)


def child(source: str, fmt: str, minutes: float, out: Path) -> dict:
    """One case in this process: build the clip, write it, measure."""
    from motiongraph.mocap.amc import read_amc
    from motiongraph.mocap.amc_writer import write_amc
    from motiongraph.mocap.asf import read_asf
    from motiongraph.mocap.bvh import read_bvh
    from motiongraph.mocap.bvh_writer import write_bvh

    asf = read_asf(CMU / "16.asf")
    clip = read_bvh(BVH) if source == "bvh" else read_amc(CMU / "16_15.amc", asf)
    motion = tiled(clip, round(minutes * 60 * clip.fps))
    del clip
    if source == "recording":
        motion = recorded(motion)
    rss_before = _status_kib("VmRSS")
    with open("/proc/self/clear_refs", "w", encoding="ascii") as f:
        f.write("5")  # reset the peak (VmHWM) to the current RSS
    start = time.perf_counter()
    if fmt == "bvh":
        write_bvh(out, motion)
        size = out.stat().st_size
    else:
        write_amc(out, motion, out.with_suffix(".asf"),
                  source_asf=None if source == "bvh" else asf)
        size = out.stat().st_size + out.with_suffix(".asf").stat().st_size
    seconds = time.perf_counter() - start
    return {"frames": motion.num_frames, "rss_mib": rss_before / 1024,
            "peak_mib": _status_kib("VmHWM") / 1024, "seconds": seconds,
            "size_mib": size / 2**20, "file_rss_mib": _status_kib("RssFile") / 1024}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--minutes", type=float, default=10.0, help="length of the tiled clip")
    p.add_argument("--code", type=Path, default=None,
                   help="folder holding the motiongraph package to measure (default: this "
                   "checkout)")
    p.add_argument("--child", nargs=3, metavar=("SOURCE", "FORMAT", "OUT"),
                   help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        source, fmt, out = args.child
        print(json.dumps(child(source, fmt, args.minutes, Path(out))))
        return
    code = (args.code or ROOT).resolve()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        filter(None, [str(code), os.environ.get("PYTHONPATH")])), OPENBLAS_NUM_THREADS="1")
    print(f"code: {code}; {args.minutes:g} minutes of frames at the take's rate (120 Hz)\n")
    print("| case | frames | RSS with the clip (MiB) | peak while writing (MiB) | "
          "peak - RSS (MiB) | file-backed RSS after (MiB) | write (s) | output (MiB) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="mgbench_write_") as tmp:
        for name, source, fmt in CASES:
            out = Path(tmp) / f"long.{fmt}"
            done = subprocess.run([sys.executable, __file__, "--minutes", str(args.minutes),
                                   "--child", source, fmt, str(out)], env=env,
                                  capture_output=True, text=True, check=True)
            r = json.loads(done.stdout.strip().split("\n")[-1])
            print(f"| {name} | {r['frames']} | {r['rss_mib']:.0f} | {r['peak_mib']:.0f} | "
                  f"{r['peak_mib'] - r['rss_mib']:.0f} | {r['file_rss_mib']:.0f} | "
                  f"{r['seconds']:.1f} | "
                  f"{r['size_mib']:.0f} |", flush=True)
            for f in Path(tmp).iterdir():
                f.unlink()


if __name__ == "__main__":
    main()
