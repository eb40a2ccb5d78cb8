"""What every command-line tool shares: one-line errors, exit codes, logging set-up."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence

from motiongraph.core.errors import MotionGraphError

#: Exit code for bad input (a malformed file, a bad option value).
EXIT_BAD_INPUT = 2
#: Exit code when the user interrupts.
EXIT_INTERRUPTED = 130


def run_cli(
    prog: str,
    body: Callable[[Sequence[str] | None], int | None],
    argv: Sequence[str] | None,
) -> int:
    """Run ``body(argv)``; report library errors as one line on stderr, never a traceback.

    Parameters
    ----------
    prog : str
        Program name for messages (``mgconvert``).
    body : callable
        The tool's real main; returns an exit code or None for 0.
    argv : sequence of str or None
        Arguments (None: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 on bad input, 130 on Ctrl-C, 1 on an unexpected internal error
        (with a one-line message; set ``MOTIONGRAPH_DEBUG=1`` for the traceback).
    """
    logging.basicConfig(level=logging.WARNING, format=f"{prog}: %(message)s")
    try:
        code = body(argv)
    except MotionGraphError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return 0
    except OSError as exc:
        name = exc.filename if exc.filename is not None else ""
        where = f"{name}: " if name else ""
        print(f"{prog}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # one line for users; the traceback only on request
        import os

        if os.environ.get("MOTIONGRAPH_DEBUG"):
            raise
        print(
            f"{prog}: internal error: {type(exc).__name__}: {exc} "
            "(set MOTIONGRAPH_DEBUG=1 for details)",
            file=sys.stderr,
        )
        return 1
    return 0 if code is None else int(code)


def check_turn_assist(deg_s: float) -> float:
    """The ``--turn-assist`` rate (degrees per second) of mgplay and mgsynth, checked.

    Raises
    ------
    MotionGraphError
        Outside 0 to 720.
    """
    if not 0.0 <= deg_s <= 720.0:
        raise MotionGraphError(
            f"--turn-assist expects 0 to 720 degrees per second, found {deg_s:g}"
        )
    return deg_s


def positive_number(text: str) -> float:
    """An argparse type: a finite number above 0.

    Raises
    ------
    argparse.ArgumentTypeError
        Not a number, not above 0, or not finite.
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, found {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, found {text!r}")
    return value


def window_size(text: str) -> tuple[int, int]:
    """``--size WIDTHxHEIGHT`` of the windowed tools, in pixels (64 to 16384 each).

    Raises
    ------
    MotionGraphError
        Not of that form, or out of range.
    """
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise MotionGraphError(
            f"--size expects WIDTHxHEIGHT such as 1280x720, found '{text}'"
        ) from None
    if not (64 <= w <= 16384 and 64 <= h <= 16384):
        raise MotionGraphError(f"--size {text}: width and height must be 64 to 16384 pixels")
    return w, h
