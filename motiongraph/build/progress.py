"""Progress bars on stderr for a graph build, one tqdm bar per stage.

:class:`ProgressBars` is a ``ProgressFactory`` for :func:`motiongraph.build.pipeline.build`:
``bars(stage, total)`` returns the ``step(done, total)`` callback that stage reports to.
Bars are drawn only when stderr is a terminal, so logs and pipes stay clean. A bar starts
at the first count it is given, so work a resumed build reused shows as done without
making the rate (and the time left that tqdm shows) look faster than the work is.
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

        unit = "tile" if stage == "distance" else "step"

        def step(done: int, total_now: int) -> None:
            if self.bar is None or self.bar.desc != stage:
                self.close()
                # initial: the rate counts from here, not the tiles a resume reused
                self.bar = tqdm(total=total_now, initial=done, desc=stage, unit=unit,
                                leave=False)
            self.bar.total = total_now
            self.bar.n = done
            self.bar.refresh()
            if done >= total_now:
                self.close()

        return step

    def write(self, text: str) -> None:
        """Print one line on stderr, above the bar when one is drawn (also when bars are
        off: messages are not progress)."""
        if self.bar is not None:
            from tqdm import tqdm

            tqdm.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr)

    def close(self) -> None:
        """Remove the current bar, if any."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
