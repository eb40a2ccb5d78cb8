"""mgview's state and behaviour with no window: content, playhead, slider, status text."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from game.view.browser import CONTEXT_S, GraphBrowser, transition_play
from game.view.playhead import Playhead
from game.view.show import Track, clips_show
from game.view.slider import Slider
from game.view.sources import UsageError
from motiongraph.core.motion import Motion
from motiongraph.runtime.graph import MotionGraph


class Viewer:
    """What mgview shows and how keys and the slider change it, with no window.

    Parameters
    ----------
    source : list of Motion, or MotionGraph
    overlay : bool
        Overlay clips (later ones as ghosts) instead of a row side by side.
    context : float
        Seconds of source and destination shown around a transition's blend.
    paused : bool
        Start paused.
    clip : str, optional
        Graph clip to start on (name, or 1-based number).
    edge : int, optional
        Graph transition edge to start on.
    """

    def __init__(self, source: list[Motion] | MotionGraph, overlay: bool = False,
                 context: float = CONTEXT_S, paused: bool = False, clip: str | None = None,
                 edge: int | None = None) -> None:
        self.overlay = overlay
        self.context = context
        self.message = ""
        self.size = (1280, 720)
        self.playhead = Playhead(1, 1.0, playing=not paused)
        self._was_playing = False
        self.set_source(source, clip=clip, edge=edge)

    # ----------------------------------------------------------------- content
    def set_source(self, source: list[Motion] | MotionGraph, clip: str | None = None,
                   edge: int | None = None) -> None:
        """Show new content (e.g. a dropped file), from its first frame.

        Raises
        ------
        UsageError
            ``clip`` or ``edge`` given without a graph, or naming nothing in it.
        """
        self.graph = source if isinstance(source, MotionGraph) else None
        self.motions = None if self.graph is not None else list(source)
        self.browser = GraphBrowser(self.graph) if self.graph is not None else None
        if self.browser is None and (clip is not None or edge is not None):
            raise UsageError("--clip and --transition need a graph file")
        self.clip_index = 0
        self.edge: int | None = None
        self.selected: int | None = None  # last transition played, marked on the slider
        if self.browser is not None:
            if edge is not None:
                transition_play(self.graph, edge, 0, 0)  # raises for a non-transition
                self.clip_index = self.browser.clip_of_edge(edge)
                self.edge = int(edge)
            elif clip is not None:
                self.clip_index = self.browser.index_of(clip)
        self._rebuild(0)

    def _rebuild(self, frame: int) -> None:
        if self.browser is None:
            self.show = clips_show(self.motions, self.overlay)
        elif self.edge is not None:
            self.show = self.browser.transition_show(self.edge, self.overlay, self.context)
        else:
            self.show = self.browser.clip_show(self.clip_index)
        old = self.playhead
        self.playhead = Playhead(self.show.num_frames, self.show.fps, playing=old.playing,
                                 loop=old.loop, speed_index=old.speed_index)
        self.playhead.seek(frame)
        highlight = None
        if self.show.kind == "clip" and self.selected is not None:
            highlight = self._clip_position(self.selected)
        self.slider = Slider(self.show.num_frames, ticks=self.show.ticks, marks=self.show.marks,
                             highlight=highlight, spans=self.show.spans, size=self.size)

    def _clip_position(self, edge: int) -> int:
        """Frame of the current graph clip where ``edge`` leaves it."""
        idx = self.browser.clips[self.clip_index][1]
        return int(np.searchsorted(idx, self.graph.arrays["edge_frame"][edge]))

    def resize(self, width: int, height: int) -> None:
        """The window is now ``width`` x ``height`` pixels."""
        self.size = (int(width), int(height))
        self.slider.resize(width, height)

    # ----------------------------------------------------------------- actions
    def act(self, action: str) -> None:
        """Do a viewer action (see :data:`game.view.keys.KEY_ACTIONS`).

        Window-only actions (follow, shot, hud, help, quit) are ignored here.
        """
        ph = self.playhead
        self.message = ""
        if action == "play":
            ph.toggle()
        elif action == "rewind":
            ph.rewind()
        elif action == "end":
            ph.playing = False
            ph.seek(ph.num_frames - 1)
        elif action == "back":
            ph.step(-1)
        elif action == "forward":
            ph.step(1)
        elif action == "slower":
            ph.faster(-1)
        elif action == "faster":
            ph.faster(1)
        elif action == "loop":
            ph.loop = not ph.loop
        elif action == "overlay":
            self.overlay = not self.overlay
            self._rebuild(ph.frame)
        elif action in ("next_clip", "prev_clip"):
            self._step_clip(1 if action == "next_clip" else -1)
        elif action in ("next_transition", "prev_transition"):
            self._step_transition(1 if action == "next_transition" else -1)
        elif action == "clip_view":
            if self.edge is not None:
                self.selected, self.edge = self.edge, None
                self._rebuild(0)
                self.playhead.seek(self._clip_position(self.selected))

    def _step_clip(self, step: int) -> None:
        if self.browser is None:
            self.message = "N / B step through the clips of a graph file"
            return
        self.edge = self.selected = None
        self.clip_index = (self.clip_index + step) % len(self.browser.clips)
        self._rebuild(0)

    def _step_transition(self, step: int) -> None:
        if self.browser is None:
            self.message = "T plays the transitions of a graph file"
            return
        edges = self.browser.transitions_from(self.clip_index)
        if edges.size == 0:
            self.message = f"no transition leaves {self.browser.name(self.clip_index)}"
            return
        if self.edge is None:
            # the transition leaving nearest to the playhead; the cheapest at a tie (sorted)
            idx = self.browser.clips[self.clip_index][1]
            where = np.searchsorted(idx, self.graph.arrays["edge_frame"][edges])
            k = int(np.argmin(np.abs(where - self.playhead.frame)))
            if self.selected is not None and self.selected in edges:
                # back on the clip at the transition just played: T moves on to the next one
                s = int(np.flatnonzero(edges == self.selected)[0])
                if where[s] == self.playhead.frame:
                    k = (s + step) % edges.size
        else:
            k = (int(np.flatnonzero(edges == self.edge)[0]) + step) % edges.size
        self.edge = self.selected = int(edges[k])
        self._rebuild(0)

    # ----------------------------------------------------------------- slider
    def scrub_start(self, frame: int) -> None:
        """A press on the slider: hold playback and jump to ``frame``."""
        self._was_playing = self.playhead.playing
        self.playhead.playing = False
        self.playhead.seek(frame)

    def scrub(self, frame: int) -> None:
        """The slider was dragged to ``frame``."""
        self.playhead.seek(frame)

    def scrub_end(self, frame: int) -> None:
        """The slider was let go at ``frame``: playback resumes if it ran before."""
        self.playhead.seek(frame)
        self.playhead.playing = self._was_playing

    # ----------------------------------------------------------------- output
    def track_frames(self) -> list[int]:
        """Frame of each track at the playhead."""
        f = self.playhead.frame
        return [self.show.track_frame(i, f) for i in range(len(self.show.tracks))]

    def figures(self) -> list[tuple[Track, np.ndarray, bool]]:
        """(track, (J, 3) world positions, tinted as blending) of each figure to draw."""
        out = []
        for tr, f in zip(self.show.tracks, self.track_frames(), strict=True):
            tint = bool(tr.blend[f]) if tr.blend is not None else False
            out.append((tr, tr.positions[f], tint))
        return out

    def focus(self) -> np.ndarray:
        """(3,) the point the camera follows: the mean of the figures' roots."""
        return np.mean([p[0] for _, p, _ in self.figures()], axis=0)

    def extent(self) -> float:
        """Half the width of the row of figures at frame 0, metres (for framing)."""
        roots = np.array([tr.positions[0, 0] for tr in self.show.tracks])
        return float(np.max(np.abs(roots[:, [0, 2]] - roots[:, [0, 2]].mean(axis=0))))

    def _speed_text(self) -> str:
        s = self.playhead.speed
        return f"{s:g}x" if s >= 1 else f"1/{round(1 / s)}x"

    def hud_lines(self, export: bool = False) -> list[str]:
        """The status panel: frame, time, speed, what is shown.

        Frames are counted from 1 (frame 1 / 471 to 471 / 471 for a 471-frame clip).
        ``export``: the lines drawn into exported images, without the interactive state
        (playing or paused, speed, loop) that an exported frame does not have.
        """
        ph = self.playhead
        head = f"frame {ph.frame + 1} / {ph.num_frames}   t {ph.time:.3f} s"
        if not export:
            head += (f"   speed {self._speed_text()}   "
                     f"{'playing' if ph.playing else 'paused'}   "
                     f"loop {'on' if ph.loop else 'off'}")
        lines = [head]
        show = self.show
        frames = self.track_frames()
        if show.kind == "clips":
            for i, (tr, f) in enumerate(zip(show.tracks, frames, strict=True)):
                lines.append(f"{i + 1}. {tr.name}  {tr.fps:g} Hz  frame {f + 1} / "
                             f"{tr.num_frames}")
        elif show.kind == "clip":
            b = self.browser
            tr = show.tracks[0]
            n_trans = len(b.transitions_from(self.clip_index))
            lines += [
                f"graph {Path(self.graph.path).name}: clip {self.clip_index + 1} / "
                f"{len(b.clips)}  {tr.name} ({b.label(self.clip_index)})  at {tr.fps:g} Hz",
                f"source frame {tr.source_frames[frames[0]]:g}   {show.ticks.size} nodes, "
                f"{n_trans} transitions leave (T plays the nearest)",
                "slider: blue ticks below = nodes, pink marks above = transitions leave",
            ]
        else:
            lines += self._transition_lines(frames)
        if self.message:
            lines.append(self.message)
        lines.append("H: help")
        return lines

    def _transition_lines(self, frames: list[int]) -> list[str]:
        a = self.graph.arrays
        e = self.edge
        edges = self.browser.transitions_from(self.clip_index)
        k = int(np.flatnonzero(edges == e)[0])
        src_name, src_frame = self.graph.clip_of_frame(int(a["edge_frame"][e]))
        t = int(a["edge_transition"][e])
        dst_name, dst_frame = self.graph.clip_of_frame(int(a["trans_dst"][t]))
        blend = self.show.tracks[0].blend
        first, last = self.show.spans[0]
        f = self.playhead.frame
        if blend[frames[0]]:
            phase = f"blending {f - first + 1} / {last - first + 1}"
        else:
            phase = "before the blend (source)" if f < first else "after the blend (destination)"
        where = ("solid: the blend played   ghosts: source blue, destination green"
                 if self.overlay else
                 "left: source as captured   middle: the blend played   "
                 "right: destination, aligned   slider: pink = the blend")
        n = int(a["edge_length"][e])
        return [
            f"transition {k + 1} / {len(edges)} (edge {e}): {src_name} frame {src_frame:g} -> "
            f"{dst_name} frame {dst_frame:g}",
            f"cost {float(a['edge_cost'][e]):.4f} m RMS   blend {n} frames "
            f"({n / self.graph.fps:.2f} s)   {phase}",
            where,
        ]

    def list_lines(self, rows: int = 11) -> list[str]:
        """A window of the graph's clip list around the current clip (empty for files)."""
        if self.browser is None:
            return []
        n = len(self.browser.clips)
        lo = min(max(self.clip_index - rows // 2, 0), max(n - rows, 0))
        out = [f"clips ({n})"]
        for i in range(lo, min(lo + rows, n)):
            mark = ">" if i == self.clip_index else " "
            out.append(f"{mark} {i + 1:2d}. {self.browser.name(i)}  {self.browser.label(i)}  "
                       f"{self.browser.clips[i][1].size} frames")
        return out

    def state(self) -> dict[str, Any]:
        """What is shown, as JSON-ready values (for ``--state`` and export sidecars)."""
        ph = self.playhead
        x0, x1, y = self.slider.track
        out: dict[str, Any] = {
            "frame": ph.frame, "time": round(ph.time, 6), "num_frames": ph.num_frames,
            "fps": ph.fps, "playing": ph.playing, "loop": ph.loop, "speed": ph.speed,
            "mode": self.show.kind, "overlay": self.overlay,
            "tracks": [tr.name for tr in self.show.tracks], "track_frames": self.track_frames(),
            "slider": {"x0": x0, "x1": x1, "y": y},
        }
        if self.browser is not None:
            out.update(clip=self.browser.name(self.clip_index), clip_index=self.clip_index,
                       edge=self.edge)
        return out
