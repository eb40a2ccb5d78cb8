"""Progress bars on stderr for a graph build, one tqdm bar per stage.

:class:`ProgressBars` is a ``ProgressFactory`` for :func:`motiongraph.build.pipeline.build`:
``bars(stage, total)`` returns the ``step(done, total)`` callback that stage reports to.
Bars are drawn only when stderr is a terminal, so logs and pipes stay clean.
"""

from __future__ import annotations

import sys
from collections.abc import Callable


class ProgressBars:
    """One bar at a time, replaced when the stage changes.

    Parameters
    ----------
    enabled : bool
        Draw bars at all (still only on a terminal). ``False`` makes every stage silent.
    """

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.bar = None

    def __call__(self, stage: str, total: int) -> Callable[[int, int], None] | None:
        """The step callback of ``stage``, or None when bars are off."""
        if not self.enabled:
            return None
        # tqdm is imported only when a bar is drawn
        from tqdm import tqdm

        def step(done: int, total_now: int) -> None:
            if self.bar is None or self.bar.desc != stage:
                self.close()
                self.bar = tqdm(total=total_now, desc=stage, unit="step", leave=False)
            self.bar.total = total_now
            self.bar.n = done
            self.bar.refresh()
            if done >= total_now:
                self.close()

        return step

    def close(self) -> None:
        """Remove the current bar, if any."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
