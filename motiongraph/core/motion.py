"""Motion: a skeleton plus per-frame root positions and local joint rotations.

Motion is stored as arrays (a struct of arrays), never as per-frame objects.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from motiongraph.core.skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class RawChannels:
    """The channel values exactly as a file gave them, for lossless rewriting.

    Attributes
    ----------
    format : {"amc", "bvh"}
    values : (F, C) float array
        Values in file units (degrees or radians, file lengths).
    layout : tuple of (joint index, channel name), (C,)
    """

    format: str
    values: np.ndarray
    layout: tuple[tuple[int, str], ...]


@dataclass(frozen=True, eq=False)
class Motion:
    """A clip of motion.

    Attributes
    ----------
    skeleton : Skeleton
    root_positions : (F, 3) float64 array, metres
        World position of the root joint in each frame.
    rotations : (F, J, 4) float64 array
        Local joint rotations (unit quaternions, w first) in the parent's frame; for the
        root, in the world.
    fps : float
        Frames per second. Frame f is at t = f / fps.
    translations : (F, J, 3) float64 array or None
        Per-frame local offsets, for skeletons with translation channels on non-root
        joints (they replace the rest offset). None when offsets are constant.
    name : str
        A label for messages (usually the file name).
    raw : RawChannels or None
        The file's own numbers, kept while the frames are unchanged.
    """

    skeleton: Skeleton
    root_positions: np.ndarray
    rotations: np.ndarray
    fps: float
    translations: np.ndarray | None = None
    name: str = ""
    raw: RawChannels | None = None

    def __post_init__(self) -> None:
        f = self.root_positions.shape[0]
        j = self.skeleton.num_joints
        if self.root_positions.shape != (f, 3):
            raise ValueError(f"root_positions must be (F, 3), got {self.root_positions.shape}")
        if self.rotations.shape != (f, j, 4):
            raise ValueError(f"rotations must be ({f}, {j}, 4), got {self.rotations.shape}")
        if self.translations is not None and self.translations.shape != (f, j, 3):
            raise ValueError(
                f"translations must be ({f}, {j}, 3), got {self.translations.shape}"
            )
        if not self.fps > 0:
            raise ValueError(f"fps must be positive, got {self.fps}")

    @property
    def num_frames(self) -> int:
        """F, the number of frames."""
        return int(self.root_positions.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame: (F - 1) / fps."""
        return max(self.num_frames - 1, 0) / self.fps

    def slice(self, start: int, stop: int) -> Motion:
        """Frames ``start`` … ``stop - 1`` (Python slice semantics)."""
        s = slice(start, stop)
        raw = self.raw
        if raw is not None:
            raw = RawChannels(raw.format, raw.values[s], raw.layout)
        return replace(
            self,
            root_positions=self.root_positions[s],
            rotations=self.rotations[s],
            translations=None if self.translations is None else self.translations[s],
            raw=raw,
        )

    def positions(self) -> np.ndarray:
        """World joint positions (F, J, 3), metres (see :mod:`motiongraph.core.fk`)."""
        from motiongraph.core.fk import forward_kinematics

        return forward_kinematics(self)[0]
