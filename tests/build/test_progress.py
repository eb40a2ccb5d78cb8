"""Build progress bars stay silent off a terminal and when turned off."""

from __future__ import annotations

from motiongraph.build.progress import ProgressBars


def test_bars_are_silent_when_stderr_is_not_a_terminal(capsys):
    bars = ProgressBars(True)  # pytest captures stderr: not a terminal
    assert bars.enabled is False
    assert bars("distance", 10) is None
    bars.close()
    assert capsys.readouterr().err == ""


def test_disabled_bars_give_no_step_callback():
    bars = ProgressBars(False)
    assert bars("load clips", 3) is None
    assert bars.bar is None
