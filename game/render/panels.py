"""The HUD's panels as pygame surfaces: status lines, badges, messages, held keys and help.

Pure ``pygame.font``/``Surface`` drawing with no GL: :class:`game.render.hud.Hud` uploads
each surface to a texture only when its content changes. Every function returns an RGBA
surface whose width steps in 24 px, so a panel does not twitch (nor its texture reallocate)
each time a digit in it changes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: A help entry's key: a key name drawn as text, or an sRGB colour in [0, 1] drawn as a
#: swatch (the legend of what the scene shows).
HelpKey = str | tuple[float, float, float]
#: A help section: its title and its (key, description) entries.
HelpSection = tuple[str, Sequence[tuple[HelpKey, str]]]

TEXT = (240, 244, 250)
SHADOW = (0, 0, 0)
PANEL = (18, 24, 34, 165)
#: Badge fill: amber, the one colour the HUD uses for "the game is not in its normal state".
BADGE = (255, 190, 60, 235)
BADGE_TEXT = (30, 22, 6)
KEY_TEXT = (255, 205, 120)


def _step(width: int) -> int:
    return -(-width // 24) * 24


def status_surface(pg: Any, font: Any, lines: Sequence[str]) -> Any:
    """The status lines in a translucent rounded panel."""
    lines = list(lines) or [""]
    rendered = [font.render(s, True, TEXT) for s in lines]
    shadows = [font.render(s, True, SHADOW) for s in lines]
    pad = 10
    line_h = font.get_linesize()
    w = _step(max(r.get_width() for r in rendered) + 2 * pad)
    h = line_h * len(lines) + 2 * pad
    surf = pg.Surface((w, h), pg.SRCALPHA)
    pg.draw.rect(surf, PANEL, surf.get_rect(), border_radius=8)
    for i, (text, shadow) in enumerate(zip(rendered, shadows, strict=True)):
        surf.blit(shadow, (pad + 1, pad + i * line_h + 1))
        surf.blit(text, (pad, pad + i * line_h))
    return surf


def badges_surface(pg: Any, font: Any, badges: Sequence[str]) -> Any:
    """Amber pills side by side (e.g. "PAUSED", "TIME x1/8"), centred in the surface."""
    pad_x, pad_y, gap = 12, 5, 10
    rendered = [font.render(b, True, BADGE_TEXT) for b in badges]
    h = max(r.get_height() for r in rendered) + 2 * pad_y
    total = sum(r.get_width() + 2 * pad_x for r in rendered) + gap * (len(rendered) - 1)
    w = _step(total)
    surf = pg.Surface((w, h), pg.SRCALPHA)
    x = (w - total) // 2
    for r in rendered:
        bw = r.get_width() + 2 * pad_x
        pg.draw.rect(surf, BADGE, (x, 0, bw, h), border_radius=h // 2)
        surf.blit(r, (x + pad_x, pad_y))
        x += bw + gap
    return surf


def wrap(font: Any, text: str, max_width: int) -> list[str]:
    """``text`` broken at spaces into lines no wider than ``max_width`` pixels (a word
    wider than that stays whole on its own line)."""
    lines: list[str] = []
    line = ""
    for word in text.split():
        trial = f"{line} {word}" if line else word
        if line and font.size(trial)[0] > max_width:
            lines.append(line)
            line = word
        else:
            line = trial
    return [*lines, line] if line else lines or [""]


def messages_surface(pg: Any, font: Any, messages: Sequence[str],
                     max_width: int = 100_000) -> Any:
    """Messages for the player, centred, in a dark panel with an amber edge; each message
    is wrapped to fit ``max_width`` pixels."""
    pad, line_h = 12, font.get_linesize() + 2
    texts = [line for m in messages for line in wrap(font, m, max(max_width - 2 * pad, 40))]
    rendered = [font.render(m, True, TEXT) for m in texts]
    w = _step(max(r.get_width() for r in rendered) + 2 * pad)
    h = line_h * len(rendered) + 2 * pad - 2
    surf = pg.Surface((w, h), pg.SRCALPHA)
    pg.draw.rect(surf, (14, 18, 28, 220), surf.get_rect(), border_radius=10)
    pg.draw.rect(surf, BADGE, surf.get_rect(), width=2, border_radius=10)
    for i, r in enumerate(rendered):
        surf.blit(r, ((w - r.get_width()) // 2, pad + i * line_h))
    return surf


def keys_surface(pg: Any, font: Any, names: Sequence[str]) -> Any:
    """Held keys as key caps in a row (the held-key indicator)."""
    pad_x, pad_y, gap = 9, 4, 6
    rendered = [font.render(n, True, (20, 24, 32)) for n in names]
    h = max(r.get_height() for r in rendered) + 2 * pad_y + 3
    total = sum(r.get_width() + 2 * pad_x for r in rendered) + gap * (len(rendered) - 1)
    surf = pg.Surface((_step(total), h), pg.SRCALPHA)
    x = 0
    for r in rendered:
        bw = r.get_width() + 2 * pad_x
        pg.draw.rect(surf, (120, 126, 138, 240), (x, 3, bw, h - 3), border_radius=6)
        pg.draw.rect(surf, (236, 239, 244, 245), (x, 0, bw, h - 4), border_radius=6)
        surf.blit(r, (x + pad_x, pad_y))
        x += bw + gap
    return surf


def fit(pg: Any, surface: Any, max_width: int, max_height: int) -> Any:
    """``surface`` scaled down (smoothly, keeping its aspect) to fit the given pixels."""
    w, h = surface.get_size()
    scale = min(1.0, max_width / max(w, 1), max_height / max(h, 1))
    if scale >= 1.0:
        return surface
    return pg.transform.smoothscale(surface, (max(1, int(w * scale)), max(1, int(h * scale))))


def help_surface(pg: Any, title_font: Any, font: Any, columns: Sequence[Sequence[HelpSection]],
                 footer: str = "") -> Any:
    """The help overlay: a title, then columns of titled sections of (key, description)
    rows; a key that is a colour is drawn as a swatch, so a section can be a legend."""
    pad, gap, col_gap = 22, 24, 40
    line_h = font.get_linesize() + 4
    title = title_font.render("Controls", True, (255, 255, 255))
    blocks = []  # per column: list of (surface or None, y, x offset kind)
    col_sizes = []
    for column in columns:
        rows = []
        key_w = 0
        for head, entries in column:
            rows.append(("head", font.render(head, True, (255, 255, 255)), None))
            for key, desc in entries:
                d = font.render(desc, True, (235, 240, 248))
                if isinstance(key, str):
                    k = font.render(key, True, KEY_TEXT)
                    key_w = max(key_w, k.get_width())
                    rows.append(("row", k, d))
                else:
                    key_w = max(key_w, 34)
                    rows.append(("swatch", tuple(round(255 * c) for c in key), d))
            rows.append(("gap", None, None))
        width = max((key_w + gap + r[2].get_width() if r[0] != "head" and r[2] is not None
                     else (r[1].get_width() if r[0] == "head" else 0)) for r in rows)
        blocks.append((rows, key_w))
        col_sizes.append((width, line_h * len(rows)))
    foot = font.render(footer, True, (190, 196, 206)) if footer else None
    body_w = sum(w for w, _ in col_sizes) + col_gap * (len(col_sizes) - 1)
    body_h = max(h for _, h in col_sizes)
    w = max(title.get_width(), body_w, foot.get_width() if foot else 0) + 2 * pad
    h = 2 * pad + title.get_height() + 14 + body_h + (line_h if foot else 0)
    surf = pg.Surface((w, h), pg.SRCALPHA)
    pg.draw.rect(surf, (14, 18, 28, 215), surf.get_rect(), border_radius=12)
    pg.draw.rect(surf, (255, 205, 120, 140), surf.get_rect(), width=2, border_radius=12)
    surf.blit(title, ((w - title.get_width()) // 2, pad))
    y0 = pad + title.get_height() + 14
    x0 = pad + (w - 2 * pad - body_w) // 2
    for (rows, key_w), (col_w, _) in zip(blocks, col_sizes, strict=True):
        for i, (kind, a, b) in enumerate(rows):
            y = y0 + i * line_h
            if kind == "head":
                surf.blit(a, (x0, y))
                pg.draw.line(surf, (255, 205, 120, 120), (x0, y + line_h - 4),
                             (x0 + col_w, y + line_h - 4))
            elif kind == "row":
                surf.blit(a, (x0 + key_w - a.get_width(), y))  # keys right-aligned
                surf.blit(b, (x0 + key_w + gap, y))
            elif kind == "swatch":
                sh = line_h - 10
                pg.draw.rect(surf, (*a, 255), (x0 + key_w - 34, y + 3, 34, sh), border_radius=4)
                surf.blit(b, (x0 + key_w + gap, y))
        x0 += col_w + col_gap
    if foot:
        surf.blit(foot, ((w - foot.get_width()) // 2, h - pad - line_h + 4))
    return surf
