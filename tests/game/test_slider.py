"""The time slider's geometry: pixel ↔ frame mapping, clamping, hit testing, ticks (no GL)."""

from __future__ import annotations

import numpy as np
import pytest

from game.view.slider import Slider, SliderStyle, tick_runs


def _slider(num_frames: int, x0: float = 100.0, x1: float = 200.0, **kw) -> Slider:
    """A slider whose track runs from x0 to x1 in a window 100 px tall (track at y = 80)."""
    style = SliderStyle(margin=x0, bottom=20.0)
    return Slider(num_frames, size=(int(x0 + x1), 100), style=style, **kw)


def test_the_first_and_last_frames_sit_at_the_track_ends_and_others_in_proportion():
    s = _slider(11)
    assert s.track == (100.0, 200.0, 80.0)
    assert s.x_of(0) == 100.0
    assert s.x_of(10) == 200.0
    assert s.x_of(3) == pytest.approx(130.0)
    assert np.allclose(s.x_of(np.array([0, 5, 10])), [100.0, 150.0, 200.0])


def test_a_point_picks_the_nearest_frame_as_in_the_module_example():
    s = _slider(11)
    assert s.frame_at(134.5) == 3   # 3.45 frames in
    assert s.frame_at(135.5) == 4
    # the press at mouse pixel 134 is read at its centre
    assert s.press((134, 80)) == 3


def test_points_off_the_ends_clamp_to_the_first_and_last_frames():
    s = _slider(11)
    assert s.frame_at(-50.0) == 0
    assert s.frame_at(99.0) == 0
    assert s.frame_at(1e6) == 10
    assert s.x_of(-3) == 100.0 and s.x_of(99) == 200.0


def test_pixel_of_round_trips_every_frame_when_the_track_has_a_pixel_per_frame():
    s = Slider(471, size=(960, 540))
    x0, x1, _ = s.track
    assert (x1 - x0) / 470 >= 1.0
    assert all(s.frame_at(s.pixel_of(f) + 0.5) == f for f in range(471))


def test_a_one_frame_slider_sits_mid_track_and_always_picks_frame_0():
    s = _slider(1)
    assert s.x_of(0) == 150.0
    assert s.frame_at(0.0) == s.frame_at(1e4) == 0


def test_a_slider_needs_a_frame():
    with pytest.raises(ValueError, match="at least 1 frame"):
        Slider(0)


def test_presses_on_the_band_start_a_captured_drag_and_others_are_ignored():
    s = _slider(11)
    top = s.hit_rect[1]
    assert s.press((50, 80)) is None           # left of the band
    assert s.press((150, int(top) - 2)) is None  # above it
    assert not s.dragging
    assert s.drag((150, 80)) is None           # moving without a press does nothing
    assert s.press((150, 80)) == 5
    assert s.dragging
    # once captured, the drag follows the mouse anywhere, clamped to the ends
    assert s.drag((170, 10)) == 7
    assert s.drag((5000, 10)) == 10
    assert s.drag((-5000, 90)) == 0
    assert s.release((121, 300)) == 2
    assert not s.dragging
    assert s.release((121, 80)) is None


def test_the_band_is_taller_than_the_track_and_reaches_half_a_handle_past_the_ends():
    s = _slider(11)
    a, b, c, d = s.hit_rect
    st = s.style
    assert (a, c) == (100 - st.handle_width / 2, 200 + st.handle_width / 2)
    assert d - b == st.hit_height > st.track_height
    assert s.hit(a, 80.0) and not s.hit(c, 80.0)   # half-open, like pixels


def test_the_slider_follows_window_resizes():
    s = Slider(100, size=(800, 600))
    s.resize(400, 300)
    x0, x1, y = s.track
    assert (x0, x1, y) == (s.style.margin, 400 - s.style.margin, 300 - s.style.bottom)


def test_a_tiny_window_keeps_the_track_ends_apart():
    s = Slider(10, size=(10, 50))
    x0, x1, _ = s.track
    assert x1 - x0 >= 1.0
    assert s.frame_at(x0) == 0 and s.frame_at(x1) == 9


def test_tick_runs_merge_touching_ticks_and_keep_distant_ones_apart():
    assert tick_runs(np.array([10.2, 11.0, 30.0]), 2.0).tolist() == [[9.0, 12.0], [29.0, 31.0]]
    assert tick_runs(np.array([30.0, 10.0, 10.0]), 2.0).tolist() == [[9.0, 11.0], [29.0, 31.0]]
    assert tick_runs(np.array([]), 2.0).shape == (0, 2)
    with pytest.raises(ValueError, match="width"):
        tick_runs(np.array([1.0]), 0.0)


def test_dense_ticks_cost_one_rectangle():
    s = Slider(2000, ticks=np.arange(2000), size=(1280, 720))
    tick_colour = s.style.tick
    ticks = [r for r, c in s.rects(0) if c == tick_colour]
    assert len(ticks) == 1
    x0, x1, _ = s.track
    assert ticks[0][0] == pytest.approx(x0 - 1, abs=1) and ticks[0][2] == pytest.approx(x1 + 1,
                                                                                         abs=1)


def test_rects_draw_ticks_below_the_track_marks_above_and_the_handle_at_the_frame():
    s = _slider(11, ticks=np.array([2, 8]), marks=np.array([5]), highlight=5, spans=((3, 6),))
    rects = s.rects(4)
    st = s.style
    by_colour: dict = {}
    for r, c in rects:
        by_colour.setdefault(c, []).append(r)
    _, _, y = s.track
    ticks = by_colour[st.tick]
    assert [round((r[0] + r[2]) / 2) for r in ticks] == [120, 180]
    assert all(r[1] > y for r in ticks)                 # below the centre line
    (mark,) = by_colour[st.mark]
    assert (mark[0] + mark[2]) / 2 == 150 and mark[3] < y  # above it
    (played,) = by_colour[st.played]
    assert played[0] == 100 and played[2] == pytest.approx(140.0)
    (span,) = by_colour[st.span]
    assert (span[0], span[2]) == pytest.approx((130.0, 160.0))
    assert len(by_colour[st.highlight]) == 1
    handle = rects[-1]
    assert handle[1] == st.handle
    assert (handle[0][0] + handle[0][2]) / 2 == 140
    assert rects[0][1] == st.background                 # the panel is drawn first
