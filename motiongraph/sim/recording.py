"""A run's recording (``mgplay --record``) kept on disk, not in memory.

Every tick adds one frame: the root position and the joint rotations. Frames gather in a
small in-memory chunk; a full chunk is appended to an anonymous temporary file (unlinked at
once, so nothing is left behind even when the process is killed). :meth:`Recording.motion`
maps that file read-only, so a run of hours keeps only one chunk of frames in RAM while it
plays; the pages of the map are the operating system's to evict.
"""

from __future__ import annotations

import mmap
import tempfile
from typing import IO

import numpy as np

from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import Skeleton

#: Frames held in memory before they are appended to the spill file (about 4 s at 60 Hz).
CHUNK_FRAMES = 256


class Recording:
    """Root positions and joint rotations, one frame per tick, spilled to a temporary file.

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton of every frame (J joints).
    fps : float
        Frame rate of :meth:`motion`, Hz.
    chunk_frames : int
        Frames buffered in memory between writes to the spill file (>= 1).

    Notes
    -----
    A frame is one float64 row ``[root (3), rotations (J × 4)]`` in the spill file.
    """

    def __init__(self, skeleton: Skeleton, fps: float, chunk_frames: int = CHUNK_FRAMES) -> None:
        if chunk_frames < 1:
            raise ValueError(f"chunk_frames must be >= 1, got {chunk_frames}")
        self.skeleton = skeleton
        self.fps = fps
        self.width = 3 + 4 * skeleton.num_joints
        self._chunk = np.empty((chunk_frames, self.width), dtype=np.float64)
        self._in_chunk = 0
        self._spilled = 0
        self._file: IO[bytes] | None = None

    def __len__(self) -> int:
        """Frames recorded so far."""
        return self._spilled + self._in_chunk

    def append(self, root: np.ndarray, rotations: np.ndarray) -> None:
        """Add one frame.

        Parameters
        ----------
        root : (3,) float array, metres
        rotations : (J, 4) float array, unit quaternions
        """
        row = self._chunk[self._in_chunk]
        row[:3] = root
        row[3:] = np.asarray(rotations, dtype=np.float64).reshape(-1)
        self._in_chunk += 1
        if self._in_chunk == len(self._chunk):
            self._spill()

    def _spill(self) -> None:
        """Append the in-memory chunk to the spill file."""
        if self._in_chunk == 0:
            return
        if self._file is None:
            # anonymous (already unlinked): no file outlives the process, however it ends
            self._file = tempfile.TemporaryFile(prefix="motiongraph-recording-")
        self._file.write(self._chunk[: self._in_chunk].tobytes())
        self._spilled += self._in_chunk
        self._in_chunk = 0

    def motion(self, name: str) -> Motion:
        """The frames recorded so far as a clip at :attr:`fps`.

        The arrays of the clip are read-only views of a map of the spill file; they stay
        valid after :meth:`close`. Recording may go on afterwards (the clip keeps the frames
        it was made with).
        """
        self._spill()
        j = self.skeleton.num_joints
        n = self._spilled
        if n == 0:
            rows = np.zeros((0, self.width))
        else:
            assert self._file is not None
            self._file.flush()
            view = mmap.mmap(self._file.fileno(), n * self.width * 8, access=mmap.ACCESS_READ)
            rows = np.frombuffer(view, dtype=np.float64).reshape(n, self.width)
        return Motion(self.skeleton, rows[:, :3], rows[:, 3:].reshape(n, j, 4), self.fps,
                      name=name)

    def close(self) -> None:
        """Drop the spill file (clips made by :meth:`motion` keep their map); idempotent."""
        if self._file is not None:
            self._file.close()
            self._file = None
        self._spilled = 0
        self._in_chunk = 0
