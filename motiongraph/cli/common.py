"""What every command-line tool shares: one-line errors, exit codes, logging set-up."""

from __future__ import annotations

import argparse
import logging
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from motiongraph.core.atomic import failed_write
from motiongraph.core.errors import MotionGraphError

#: Exit code for bad input (a malformed file, a bad option value).
EXIT_BAD_INPUT = 2
#: Exit code when the user interrupts.
EXIT_INTERRUPTED = 130


def run_cli(
    prog: str,
    body: Callable[[Sequence[str] | None], int | None],
    argv: Sequence[str] | None,
    interrupted_hint: str = "",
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
    interrupted_hint : str
        Appended to the message after Ctrl-C (what the user can do next).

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
        print(f"{prog}: interrupted{interrupted_hint}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return 0
    except OSError as exc:
        print(f"{prog}: error: {os_error_text(exc)}", file=sys.stderr)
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


#: Range of the ``--turn-assist`` rate of mgplay and mgsynth, degrees per second.
TURN_ASSIST_RANGE_DEG_S = (0.0, 720.0)


# The name of a temporary file of motiongraph.core.atomic.atomic_open: ".NAME.XXXXXXXX.tmp".
_TEMP_NAME = re.compile(r"\.(?P<target>.+)\.[a-z0-9_]{8}\.tmp")


def os_error_text(exc: OSError) -> str:
    """One line for an OSError that names the file the user gave, never a temp file.

    An error on the temporary file of an atomic write (``.out.bvh.k2j4x9qz.tmp``) is
    reported on its target (``out.bvh: cannot write: ...``).

    Examples
    --------
    >>> os_error_text(FileNotFoundError(2, "No such file or directory", "/x/.g.bin.ab12cd34.tmp"))
    '/x/g.bin: cannot write: No such file or directory'
    """
    reason = exc.strerror or str(exc)
    if exc.filename is None:
        return reason
    name = os.fsdecode(exc.filename)
    head, tail = os.path.split(name)
    temp = _TEMP_NAME.fullmatch(tail)
    if temp:
        return f"{os.path.join(head, temp['target'])}: cannot write: {reason}"
    if failed_write(exc):
        return f"{name}: cannot write: {reason}"
    return f"{name}: {reason}"


def check_turn_assist(deg_s: float) -> float:
    """The ``--turn-assist`` rate (degrees per second) of mgplay, checked.

    Raises
    ------
    MotionGraphError
        Outside :data:`TURN_ASSIST_RANGE_DEG_S`, or NaN.
    """
    lo, hi = TURN_ASSIST_RANGE_DEG_S
    if not lo <= deg_s <= hi:
        raise MotionGraphError(
            f"--turn-assist expects 0 to 720 degrees per second, found {deg_s:g}"
        )
    return deg_s


class ToolParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr and exit status 2.

    ``prog: error: argument --fps: expected ..., found 'inf' (see --help)``: the usage
    summary that argparse prints first is left out, so the error is the whole message.
    """

    def error(self, message: str) -> NoReturn:
        """Print ``message`` as one line and exit with :data:`EXIT_BAD_INPUT`."""
        one_line = " ".join(message.split())
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {one_line} (see --help)\n")


# Longest option text quoted back in a message: a pasted megabyte stays one short line.
_QUOTE_MAX = 40


def _quoted(text: str) -> str:
    return repr(text if len(text) <= _QUOTE_MAX else text[:_QUOTE_MAX] + "…")


def _num(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _range_text(lo: float, hi: float, lo_open: bool, hi_open: bool, unit: str) -> str:
    lo_s, hi_s = _num(lo), _num(hi)
    if math.isinf(hi):
        span = f"above {lo_s}" if lo_open else f"of at least {lo_s}"
    elif lo_open or hi_open:
        start = f"above {lo_s}" if lo_open else f"of at least {lo_s}"
        end = f"below {hi_s}" if hi_open else f"at most {hi_s}"
        span = f"{start} and {end}"
    else:
        span = f"from {lo_s} to {hi_s}"
    return f"{span}{' ' + unit if unit else ''}"


def bounded_float(
    lo: float,
    hi: float,
    unit: str = "",
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[lo, hi]`` (ends excluded when ``*_open``).

    Parameters
    ----------
    lo, hi : float
        The range; ``hi`` may be ``math.inf`` (then any finite number above ``lo``).
    unit : str
        Unit named in the message (``"Hz"``, ``"seconds"``, ``"metres"``).
    lo_open, hi_open : bool
        Exclude that end.

    Returns
    -------
    callable(str) -> float
        Raises ``argparse.ArgumentTypeError`` (one line, naming the range) on NaN, an
        infinity, a value outside the range or text that is not a number.

    Examples
    --------
    >>> fps = bounded_float(1.0, 1000.0, "Hz")
    >>> fps("30")
    30.0
    """
    expected = f"expected a number {_range_text(lo, hi, lo_open, hi_open, unit)}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{expected}, found {_quoted(text)}") from None
        ok = (
            math.isfinite(value)
            and (value > lo if lo_open else value >= lo)
            and (value < hi if hi_open else value <= hi)
        )
        if not ok:
            raise argparse.ArgumentTypeError(f"{expected}, found {_quoted(text)}")
        return value

    parse.__name__ = "number"
    return parse


def bounded_int(lo: int, hi: int, unit: str = "") -> Callable[[str], int]:
    """An argparse type: a whole number from ``lo`` to ``hi`` inclusive.

    Returns
    -------
    callable(str) -> int
        Raises ``argparse.ArgumentTypeError`` (one line) on text that is not a whole
        number (also one of thousands of digits) or is outside the range.
    """
    expected = f"expected a whole number {_range_text(lo, hi, False, False, unit)}"
    # More digits than the bounds have cannot be in range: refused before int() parses them.
    max_digits = max(len(str(lo)), len(str(hi))) + 1

    def parse(text: str) -> int:
        stripped = text.strip()
        if len(stripped) > max_digits:
            raise argparse.ArgumentTypeError(f"{expected}, found {_quoted(text)}")
        try:
            value = int(stripped)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{expected}, found {_quoted(text)}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{expected}, found {_quoted(text)}")
        return value

    parse.__name__ = "whole number"
    return parse


#: An argparse type: a finite number above 0.
positive_number = bounded_float(0.0, math.inf, lo_open=True)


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
