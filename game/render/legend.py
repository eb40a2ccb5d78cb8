"""The legend of the game scene: what each colour drawn means, for the help overlay."""

from __future__ import annotations

from game.render.renderer import RenderParams

#: Seconds of trail drawn (game.play.app.TRAIL_TICKS at 60 Hz), for the legend's wording.
TRAIL_SECONDS = 4


def scene_legend(params: RenderParams | None = None) -> list[tuple[tuple[float, float, float],
                                                                   str]]:
    """(sRGB colour, meaning) of each thing the game draws, in :class:`RenderParams` colours.

    Parameters
    ----------
    params : RenderParams, optional
        The look the renderer uses (default: ``RenderParams()``).

    Returns
    -------
    list of ((r, g, b), str)
        Colours in [0, 1] with one line of text each, for :meth:`game.render.hud.Hud.set_help`.
    """
    p = params if params is not None else RenderParams()
    return [
        (p.character, "character playing a motion clip"),
        (p.transition, "pink tint: blending into another clip"),
        (p.trail, f"trail: where the character went (last {TRAIL_SECONDS} s)"),
        (p.path, "dashes: the path planned to the target"),
        (p.target, "ring and flag: the clicked target"),
    ]
