"""What mgplay's screen says: badges, messages, the transition tint and the search time
(game.play.status, no window)."""

from __future__ import annotations

import math

from game.play.status import (
    MESSAGE_S,
    Messages,
    SearchTimes,
    TransitionTint,
    badges,
    status_lines,
    time_scale_text,
)


def test_normal_play_shows_no_badge():
    assert badges(paused=False, help_open=False, time_scale=1.0, follow=True) == []


def test_pause_slow_time_and_a_free_camera_each_have_a_badge():
    shown = badges(paused=True, help_open=False, time_scale=0.125, follow=False)
    assert [b.split()[0] for b in shown] == ["PAUSED", "SLOW", "FREE"]
    assert "x1/8" in shown[1]
    assert "FAST TIME x4" in badges(False, False, 4.0, True)[0]


def test_the_open_help_says_the_game_waits_and_how_to_close_it():
    (badge,) = badges(paused=False, help_open=True, time_scale=1.0, follow=True)
    assert "help" in badge and "Esc" in badge


def test_time_scales_read_as_fractions():
    assert [time_scale_text(s) for s in (0.125, 0.25, 0.5, 1.0, 2.0, 4.0)] == [
        "x1/8", "x1/4", "x1/2", "x1", "x2", "x4"]


def test_a_message_stays_for_its_seconds_and_a_repeat_is_shown_once():
    m = Messages()
    m.add("this graph has no jump motion: Space is ignored", now=10.0)
    m.add("free camera", now=11.0)
    m.add("this graph has no jump motion: Space is ignored", now=12.0)  # restarts its time
    assert m.current(12.5) == ["free camera", "this graph has no jump motion: Space is ignored"]
    assert m.current(11.0 + MESSAGE_S + 0.01) == [
        "this graph has no jump motion: Space is ignored"]
    assert m.current(12.0 + MESSAGE_S + 0.01) == []


def test_only_the_newest_messages_are_shown():
    m = Messages(limit=2)
    for i in range(4):
        m.add(f"note {i}", now=float(i) / 10)
    assert m.current(0.5) == ["note 2", "note 3"]


def test_a_standing_character_is_never_tinted_whatever_its_idle_loop_plays():
    tint = TransitionTint()
    values = [tint.update(1 / 60, in_transition=(i // 15) % 2 == 0, standing=True)
              for i in range(20 * 60)]
    assert max(values) == 0.0


def test_a_transition_of_two_ticks_is_a_soft_pulse_and_a_long_one_reaches_full_tint():
    tint = TransitionTint()
    short = [tint.update(1 / 60, in_transition=i < 2, standing=False) for i in range(60)]
    assert 0.0 < max(short) < 0.25  # 1 - exp(-2/60 / 0.15) = 0.20
    assert short[-1] < 0.01
    long = [tint.update(1 / 60, in_transition=True, standing=False) for _ in range(60)]
    assert long[-1] > 0.99
    assert math.isclose(long[8], 1 - math.exp(-9 / 60 / 0.15), rel_tol=0.05, abs_tol=0.02)


def test_the_search_line_keeps_the_last_search_time_on_ticks_that_search_nothing():
    s = SearchTimes()
    assert s.line(0.0) == "search: none yet"
    s.update(1.0, 2.345)
    s.update(1.5, 0.0)
    assert s.line(1.5) == "last search 2.35 ms (0.5 s ago)"


def test_status_lines_say_the_camera_mode_and_the_target_distance():
    rec = {"gait": "walk", "speed": 1.234, "clip": "16_15", "frame": 12.0,
           "in_transition": False}
    lines = status_lines("60 fps", rec, "search: none yet", follow=False, target_m=2.5,
                         actions=["walk", "jump"])
    assert "camera free (F follows)" in lines
    assert "target 2.50 m away" in lines
    assert lines[-1].startswith("actions: walk, jump")
