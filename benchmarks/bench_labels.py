"""Benchmark of the automatic labels (motiongraph.build.autolabel) against the bundled
manifest's labels, and the labels they find on the other shared subjects.

1. Subject 16 (``assets/mocap/cmu16.toml``'s clips, with its trims): every clip is loaded
   twice at the graph rate, once with the manifest's label and once labelled from its
   motion, and the two are compared frame by frame: agreement, a confusion table (seconds)
   and a summary per clip.
2. Every other subject under ``SHARED/mocap/cmu/`` (03, 05, 14, 17, 29, 49, 127, 135):
   seconds of each automatic label.

The manifest labels whole clips (walk, run, jump, stop) and the automatic labels do not
have its 'stop', so agreement is reported two ways:

- **identity**: the automatic label is the manifest's label;
- **correspondence**, fixed before any per-clip result was looked at (a 'jump' clip of
  CMU subject 16 is standing, a wind-up, a flight, a landing and standing again; a 'stop'
  clip is a walk or run that slows to a stand):

  =========  ==========================
  manifest   automatic labels that agree
  =========  ==========================
  walk       walk
  run        run
  jump       jump, stand
  stop       walk, run, stand
  =========  ==========================

  so standing before and after a jump, and the gait and the standing of a stop, count; a
  jump labelled as anything else (walk, turn, other, crouch) does not. Because 'stand'
  agrees inside jump clips, the report also checks what the correspondence alone cannot:
  that each jump clip holds a jump segment and each stop clip ends standing after a
  gait.

The bands of :class:`motiongraph.build.autolabel.LabelParams` were set by looking at
subject 16's features (speeds, heights, flight lengths), so its agreement is in-sample;
the other subjects have no manifest to compare with.

Run as ``python benchmarks/bench_labels.py [--shared DIR] [--fps HZ]``; ``--shared``
defaults to ``../shared`` beside the repository. Prints markdown.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from motiongraph.build.autolabel import AUTO, LABELS  # noqa: E402
from motiongraph.build.clipset import ClipSet, load_clipset  # noqa: E402
from motiongraph.build.manifest import ClipSpec, read_manifest  # noqa: E402

#: The correspondence (see the module docstring): manifest label -> automatic labels.
CORRESPONDENCE = {
    "walk": {"walk"},
    "run": {"run"},
    "jump": {"jump", "stand"},
    "stop": {"walk", "run", "stand"},
}
GAITS = {"walk", "run"}


def build_parser() -> argparse.ArgumentParser:
    """The benchmark's options."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shared", type=Path, default=ROOT.parent / "shared",
                   help="the shared folder holding mocap/cmu (default ../shared)")
    p.add_argument("--fps", type=float, default=30.0, help="graph rate, Hz (default 30)")
    p.add_argument("--manifest", type=Path, default=ROOT / "assets" / "mocap" / "cmu16.toml")
    return p


def auto_specs(specs: list[ClipSpec]) -> list[ClipSpec]:
    """The same clips, each labelled from its motion."""
    return [dataclasses.replace(s, label=AUTO) for s in specs]


def segments_text(names: np.ndarray, fps: float) -> str:
    """'stand 0.5 s, jump 1.3 s, …' of one clip's frame labels."""
    cut = np.flatnonzero(names[1:] != names[:-1]) + 1
    lo = np.concatenate([[0], cut])
    hi = np.concatenate([cut, [len(names)]])
    return ", ".join(f"{names[a]} {(b - a) / fps:.1f}" for a, b in zip(lo, hi, strict=True))


def runs(names: np.ndarray) -> list[str]:
    """The labels of one clip's segments, in order."""
    keep = np.concatenate([[True], names[1:] != names[:-1]])
    return [str(x) for x in names[keep]]


def compare(manual: ClipSet, auto: ClipSet) -> dict:
    """Agreement, confusion and per-clip rows of two labellings of the same frames."""
    want = manual.frame_label_names()
    got = auto.frame_label_names()
    fps = manual.fps
    same = want == got
    corr = np.array([g in CORRESPONDENCE.get(w, {w}) for w, g in zip(want, got, strict=True)])
    rows = []
    checks = {"jump clips with a jump segment": [0, 0],
              "stop clips ending in stand after a gait": [0, 0]}
    for c, name in enumerate(manual.clip_names):
        a, b = int(manual.starts[c]), int(manual.stops[c])
        lab = manual.clip_labels[c]
        seq = runs(got[a:b])
        if lab == "jump":
            checks["jump clips with a jump segment"][1] += 1
            checks["jump clips with a jump segment"][0] += "jump" in seq
        if lab == "stop":
            ok = len(seq) >= 2 and seq[-1] == "stand" and seq[-2] in GAITS
            checks["stop clips ending in stand after a gait"][1] += 1
            checks["stop clips ending in stand after a gait"][0] += ok
        rows.append((name, lab, segments_text(got[a:b], fps), same[a:b].mean(),
                     corr[a:b].mean()))
    confusion = {
        w: {g: float(np.sum((want == w) & (got == g)) / fps) for g in LABELS}
        for w in manual.labels
    }
    return {"identity": float(same.mean()), "correspondence": float(corr.mean()),
            "rows": rows, "confusion": confusion, "checks": checks,
            "frames": len(want), "seconds": len(want) / fps}


def subject_specs(folder: Path) -> list[ClipSpec]:
    """Every AMC clip of one shared subject folder, labelled from its motion."""
    asf = next(folder.glob("*.asf"))
    return [ClipSpec(path=f, label=AUTO, asf=asf, fps=120.0) for f in sorted(folder.glob("*.amc"))]


def label_seconds(clips: ClipSet) -> dict[str, float]:
    """Seconds of each automatic label."""
    counts = np.bincount(clips.frame_labels, minlength=len(clips.labels))
    by_name = dict(zip(clips.labels, counts / clips.fps, strict=True))
    return {lab: float(by_name.get(lab, 0.0)) for lab in LABELS}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print markdown."""
    args = build_parser().parse_args(argv)
    t0 = time.perf_counter()
    specs = read_manifest(args.manifest)
    manual = load_clipset(specs, args.fps)
    t1 = time.perf_counter()
    auto = load_clipset(auto_specs(specs), args.fps)
    label_s = time.perf_counter() - t1
    result = compare(manual, auto)
    print(f"## Automatic labels against {args.manifest.name} "
          f"({len(specs)} clips, {result['seconds']:.1f} s at {args.fps:g} Hz)\n")
    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}; "
          f"loading and labelling took {label_s:.2f} s (manifest load {t1 - t0:.2f} s)\n")
    print("| measure | frames agreeing |")
    print("| --- | --- |")
    print(f"| identity (automatic = manifest) | {result['identity'] * 100:.1f} % |")
    print(f"| correspondence (module docstring) | {result['correspondence'] * 100:.1f} % |")
    for what, (ok, n) in result["checks"].items():
        print(f"| {what} | {ok}/{n} |")
    print("\nConfusion, seconds (rows: manifest; columns: automatic):\n")
    print("| manifest | " + " | ".join(LABELS) + " |")
    print("| --- | " + " | ".join("---" for _ in LABELS) + " |")
    for w, row in result["confusion"].items():
        print(f"| {w} | " + " | ".join(f"{row[g]:.1f}" for g in LABELS) + " |")
    print("\nPer clip (segments in seconds; agreement by identity / correspondence):\n")
    print("| clip | manifest | automatic segments | identity | corresp. |")
    print("| --- | --- | --- | --- | --- |")
    for name, lab, segs, same, corr in result["rows"]:
        print(f"| {name} | {lab} | {segs} | {same * 100:.0f} % | {corr * 100:.0f} % |")
    cmu = args.shared / "mocap" / "cmu"
    if not cmu.is_dir():
        print(f"\n(no shared subjects: {cmu} is not a folder; give --shared)")
        return 0
    print("\n## Automatic label seconds on the other shared subjects\n")
    print("| subject | clips | seconds | " + " | ".join(LABELS) + " | jumps | load+label s |")
    print("| --- | --- | --- | " + " | ".join("---" for _ in LABELS) + " | --- | --- |")
    for folder in sorted(p for p in cmu.iterdir() if p.is_dir() and p.name != "16"):
        t = time.perf_counter()
        sub = subject_specs(folder)
        clips = load_clipset(sub, args.fps)
        sec = label_seconds(clips)
        names = clips.frame_label_names()
        jumps = sum(runs(names[a:b]).count("jump")
                    for a, b in zip(clips.starts, clips.stops, strict=True))
        total = clips.num_frames / clips.fps
        print(f"| {folder.name} | {len(sub)} | {total:.0f} | "
              + " | ".join(f"{sec[g]:.0f}" for g in LABELS)
              + f" | {jumps} | {time.perf_counter() - t:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
