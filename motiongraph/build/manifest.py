"""Clip manifests: which files make a graph, with a label and optional trim for each.

A manifest is a TOML file::

    skeleton = "cmu16/16.asf"   # for AMC clips; relative to the manifest
    fps = 120                   # rate of AMC clips (the format stores none)

    [[clip]]
    file = "cmu16/16_15.amc"
    label = "walk"
    first = 8                   # optional: 1-based first and last frame kept, inclusive
    last = 461

    [[clip]]
    file = "cmu16/16_08.amc"    # no label, or label = "auto": labelled from its motion
                                # (motiongraph.build.autolabel), segment by segment

A label names the whole clip: every frame of it gets that label, except the frames of its
``segments``, which get their own; a clip may also name its own skeleton (clips of several
actors in one manifest; they are retargeted onto the first clip's skeleton)::

    [[clip]]
    file = "cmu127/127_29.amc"
    skeleton = "cmu127/127.asf"
    label = "run"
    segments = [{ first = 95, last = 140, label = "duck" }]   # 1-based source frames
"""

from __future__ import annotations

import itertools
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from motiongraph.build.autolabel import AUTO
from motiongraph.core.errors import FormatError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


#: Range of a manifest's ``fps`` (the rate of its AMC clips), Hz.
FPS_RANGE_HZ = (1.0, 1000.0)


@dataclass(frozen=True)
class Segment:
    """Frames ``first`` … ``last`` (1-based source frame numbers, inclusive) of a clip, and
    their label."""

    first: int
    last: int
    label: str


@dataclass(frozen=True)
class ClipSpec:
    """One clip to load.

    Attributes
    ----------
    path : Path
        The AMC or BVH file.
    label : str
        Behaviour label of every frame (walk, run, jump, stop, …), or ``"auto"``
        (:data:`motiongraph.build.autolabel.AUTO`): each frame labelled from the motion.
    segments : tuple of Segment
        Frame ranges with a label of their own (they win over ``label``).
    first, last : int or None
        1-based inclusive frame range to keep (None: from the start / to the end).
    asf : Path or None
        Skeleton for AMC clips.
    fps : float or None
        Rate of AMC clips.
    """

    path: Path
    label: str = AUTO
    segments: tuple[Segment, ...] = ()
    first: int | None = None
    last: int | None = None
    asf: Path | None = None
    fps: float | None = None


def read_manifest(
    path: str | os.PathLike[str], allow_outside: bool = False
) -> list[ClipSpec]:
    """Read a clip manifest.

    Parameters
    ----------
    path : str or PathLike
        The ``.toml`` manifest.
    allow_outside : bool
        Let clip and skeleton paths leave the manifest's folder (absolute paths, ``..``,
        symbolic links that point elsewhere). By default they must resolve inside it, so
        that a manifest from elsewhere cannot make the build read arbitrary files.

    Raises
    ------
    FormatError
        Malformed TOML, missing keys, wrong types, files that do not exist, paths outside
        the manifest's folder, or files that are not ``.amc``/``.bvh`` clips or an ``.asf``
        skeleton. The message quotes the path as written, never the file's content.
    """
    p = Path(path)
    try:
        with open(p, "rb") as handle:
            data = tomllib.load(handle)
    except FileNotFoundError:
        raise FormatError(p, None, "a clip manifest", "no such file") from None
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None)
        msg = str(exc).split(" (at line")[0]
        raise FormatError(p, line, "valid TOML", msg) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(p, None, "a readable clip manifest", str(exc)) from None
    base = p.parent
    skeleton = data.get("skeleton")
    if skeleton is not None and not isinstance(skeleton, str):
        raise FormatError(p, None, "skeleton = \"FILE.asf\"", repr(skeleton))
    asf = None
    if skeleton:
        asf = _member(p, base, skeleton, (".asf",), "the skeleton", allow_outside)
    fps = data.get("fps")
    if fps is not None and (
        isinstance(fps, bool)
        or not isinstance(fps, (int, float))
        or not FPS_RANGE_HZ[0] <= fps <= FPS_RANGE_HZ[1]  # also refuses TOML's nan and inf
    ):
        raise FormatError(
            p, None, f"fps = a number from {FPS_RANGE_HZ[0]:g} to {FPS_RANGE_HZ[1]:g} Hz",
            repr(fps),
        )
    clips = data.get("clip")
    if not isinstance(clips, list) or not clips:
        raise FormatError(p, None, "one or more [[clip]] tables", "none")
    out = []
    for k, entry in enumerate(clips, start=1):
        where = f"clip {k}"
        if not isinstance(entry, dict) or not isinstance(entry.get("file"), str):
            raise FormatError(p, None, f"file = \"...\" in {where}", repr(entry)[:60])
        file = _member(p, base, entry["file"], (".amc", ".bvh"), where, allow_outside)
        label = entry.get("label", AUTO)
        if not isinstance(label, str) or not label:
            raise FormatError(p, None, f"label = \"NAME\" in {where}", repr(label))
        first, last = entry.get("first"), entry.get("last")
        for name, value in (("first", first), ("last", last)):
            if value is not None and (
                isinstance(value, bool) or not isinstance(value, int) or value < 1
            ):
                raise FormatError(p, None, f"{name} = a frame number ≥ 1 in {where}", repr(value))
        if first is not None and last is not None and last < first:
            raise FormatError(p, None, f"last ≥ first in {where}", f"{first}..{last}")
        clip_asf = asf
        if entry.get("skeleton") is not None:
            if not isinstance(entry["skeleton"], str) or not entry["skeleton"]:
                raise FormatError(p, None, f"skeleton = \"FILE.asf\" in {where}",
                                  repr(entry["skeleton"])[:60])
            clip_asf = _member(p, base, entry["skeleton"], (".asf",), f"the skeleton of {where}",
                               allow_outside)
        out.append(
            ClipSpec(
                path=file,
                label=label,
                segments=_segments(p, entry.get("segments"), where),
                first=first,
                last=last,
                asf=clip_asf,
                fps=float(fps) if fps else None,
            )
        )
    return out


def _segments(manifest: Path, raw: object, where: str) -> tuple[Segment, ...]:
    """A clip's ``segments`` list, checked: tables of first, last (1-based, last ≥ first)
    and label, not overlapping."""
    if raw is None:
        return ()
    expected = "segments = [{ first = N, last = M, label = \"NAME\" }, ...]"
    if not isinstance(raw, list):
        raise FormatError(manifest, None, f"{expected} in {where}", repr(raw)[:60])
    out = []
    for entry in raw:
        if not isinstance(entry, dict) or set(entry) != {"first", "last", "label"}:
            raise FormatError(manifest, None, f"{expected} in {where}", repr(entry)[:60])
        first, last, label = entry["first"], entry["last"], entry["label"]
        if any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in (first, last)):
            raise FormatError(manifest, None, f"segment frames ≥ 1 in {where}",
                              f"{first!r}..{last!r}")
        if last < first:
            raise FormatError(manifest, None, f"segment last ≥ first in {where}",
                              f"{first}..{last}")
        if not isinstance(label, str) or not label or label == AUTO:
            raise FormatError(manifest, None, f"a segment label (a name, not '{AUTO}') in "
                              f"{where}", repr(label)[:60])
        out.append(Segment(first, last, label))
    out.sort(key=lambda g: g.first)
    for a, b in itertools.pairwise(out):
        if b.first <= a.last:
            raise FormatError(manifest, None, f"segments that do not overlap in {where}",
                              f"{a.first}..{a.last} and {b.first}..{b.last}")
    return tuple(out)


def _member(
    manifest: Path,
    base: Path,
    name: str,
    suffixes: tuple[str, ...],
    what: str,
    allow_outside: bool,
) -> Path:
    """The file ``name`` of the manifest (relative to ``base``), checked before any read.

    Raises
    ------
    FormatError
        Not one of ``suffixes``, outside ``base`` (unless ``allow_outside``), or missing.
    """
    file = base / name
    if file.suffix.lower() not in suffixes:
        raise FormatError(
            manifest, None, f"a {' or '.join(suffixes)} file for {what}", repr(name)
        )
    if not allow_outside:
        try:
            inside = file.resolve().is_relative_to(base.resolve())
        except (OSError, RuntimeError):  # a symlink loop, an unreadable folder
            inside = False
        if not inside:
            raise FormatError(
                manifest, None,
                f"a path inside the manifest's folder for {what} "
                "(mgbuild --allow-outside-paths lifts this)",
                repr(name),
            )
    if not file.is_file():
        raise FormatError(manifest, None, f"an existing file for {what}", str(file))
    return file
