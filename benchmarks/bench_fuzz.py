"""Fuzz benchmark: mutated real mocap files through the reader API and through mgconvert.

Every case is a bundled file (``assets/mocap``: the CMU ASF, heads or whole AMC takes, the
BVH take) changed by one to four mutators: byte flips, line drops and duplications,
numbers replaced by huge, tiny, NaN, infinite or thousand-digit ones, truncation, CRLF
endings, a byte-order mark, deep nesting, wide sibling lists and lying counts.

Reader API cases run in a worker subprocess limited to 2 GB of address space
(``RLIMIT_AS``); a case that takes over the time limit kills the worker (a *hang*), and a
MemoryError or a worker killed for memory is a *memory* failure, so neither stops the run.
CLI cases run ``mgconvert`` once each under the same limits: exit 0 is *accepted*, exit 2
with one stderr line a *clean* error, and anything else (a traceback, exit 1, a message of
several lines) an *internal* error.

Usage::

    python benchmarks/bench_fuzz.py [--seed 1] [--cases 30000] [--cli-cases 500] [--jobs 2]
        [--sections reader cli graph] [--keep DIR] [--list-failures]

``--keep DIR`` saves the input of every failed case, so it can be read again on its own
(``read_bvh(DIR/.../w0.bvh)``, ``mgconvert ...``) once the cause is fixed.

The graph section tampers with the content of a real graph file (the bundled set, built
once into the project's cache folder) and writes it back with a *valid* checksum, as a buggy
or hostile tool would: indices moved out of range, lengths zeroed or negated, rates and
windows set to 0, 1e300 or NaN, arrays shortened, metadata keys dropped or given other
types. Each case is loaded by ``MotionGraph.load`` in a worker; a graph it accepts is then
driven by a ``Controller`` for 2 simulated seconds (walking, then a click), so a graph that
loads but makes the runtime fail or loop counts as an *internal* error or a *hang*.

Further sections are added by appending a function to :data:`SECTIONS`: it receives the
parsed options and returns its :class:`Tally` rows.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MOCAP = ROOT / "assets" / "mocap"
ASF_PATH = MOCAP / "cmu16" / "16.asf"
AMC_PATHS = sorted((MOCAP / "cmu16").glob("*.amc"))
BVH_PATH = MOCAP / "bvh" / "16_15.bvh"
#: Address-space limit of every worker and CLI run (bytes).
MEMORY_LIMIT = 2 * 1024**3
OUTCOMES = ("accepted", "clean", "internal", "hang", "memory")
#: The real files, read once: every case starts from one of them.
FILES = {p: p.read_bytes() for p in [ASF_PATH, BVH_PATH, *AMC_PATHS]}

# -- sources --------------------------------------------------------------------------------


def amc_head(path: Path, frames: int) -> bytes:
    """The header and first ``frames`` frames of a CMU AMC take (30 lines a frame)."""
    data = FILES[path]
    end = -1
    for _ in range(3 + 30 * frames):  # the end of that many lines, without splitting all
        end = data.find(b"\n", end + 1)
        if end < 0:
            return data
    return data[: end + 1]


def bvh_head(frames: int) -> bytes:
    """The hierarchy and first ``frames`` frames of the BVH take."""
    head, body = FILES[BVH_PATH].split(b"MOTION", 1)
    rows = body.strip().split(b"\n", 2 + frames)[2 : 2 + frames]
    return head + b"MOTION\nFrames: %d\nFrame Time: 0.00833333\n" % len(rows) + b"\n".join(rows)


def source(rng: random.Random, reader: str) -> bytes:
    """A real file (mostly a short head of one, sometimes all of it) for ``reader``."""
    whole = rng.random() < 0.02
    if reader == "asf":
        return FILES[ASF_PATH]
    if reader == "amc":
        path = rng.choice(AMC_PATHS)
        return FILES[path] if whole else amc_head(path, rng.randint(1, 12))
    return FILES[BVH_PATH] if whole else bvh_head(rng.randint(1, 12))


# -- mutators: (rng, data, reader) -> data ----------------------------------------------------

NUMBERS = [b"1e300", b"-1e300", b"5e-324", b"1e-320", b"nan", b"NaN", b"inf", b"-inf",
           b"1e9", b"1000000001", b"4294967296", b"0", b"-0", b"1e-5", b"99999999999"]
_NUMBER = re.compile(rb"-?[0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?")


def long_digits(rng: random.Random) -> bytes:
    return rng.choice([b"", b"-"]) + b"9" * rng.choice([20, 400, 4299, 4301, 5000, 20000])


def flip_bytes(rng: random.Random, data: bytes, reader: str) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        if out:
            out[rng.randrange(len(out))] = rng.randrange(256)
    return bytes(out)


def drop_lines(rng: random.Random, data: bytes, reader: str) -> bytes:
    lines = data.split(b"\n")
    for _ in range(rng.randint(1, 5)):
        if len(lines) > 1:
            del lines[rng.randrange(len(lines))]
    return b"\n".join(lines)


def duplicate_lines(rng: random.Random, data: bytes, reader: str) -> bytes:
    lines = data.split(b"\n")
    k = rng.randrange(len(lines))
    lines[k:k + 1] = [lines[k]] * rng.choice([2, 3, 50, 1000])
    return b"\n".join(lines)


def replace_number(rng: random.Random, data: bytes, reader: str) -> bytes:
    spans = [m.span() for m in _NUMBER.finditer(data)]
    for _ in range(rng.randint(1, 3)):
        if spans:
            lo, hi = rng.choice(spans)
            new = long_digits(rng) if rng.random() < 0.3 else rng.choice(NUMBERS)
            data = data[:lo] + new + data[hi:]
            spans = [m.span() for m in _NUMBER.finditer(data)]
    return data


def truncate(rng: random.Random, data: bytes, reader: str) -> bytes:
    return data[: rng.randrange(len(data) + 1)]


def crlf(rng: random.Random, data: bytes, reader: str) -> bytes:
    return data.replace(b"\r\n", b"\n").replace(b"\n", rng.choice([b"\r\n", b"\r"]))


def bom(rng: random.Random, data: bytes, reader: str) -> bytes:
    return b"\xef\xbb\xbf" + data


def junk_tokens(rng: random.Random, data: bytes, reader: str) -> bytes:
    words = [b"{", b"}", b"(", b")", b"#", b":", b"root", b"begin", b"end", b"End", b"Site",
             b"JOINT", b"ROOT", b"OFFSET", b"CHANNELS", b"MOTION", b"Frames:", b":bonedata",
             b":hierarchy", b"dof", b"limits", b"\x00", b"\xff\xfe", b"\xc2\xb2", b"\t"]
    for _ in range(rng.randint(1, 4)):
        at = rng.randrange(len(data) + 1)
        data = data[:at] + b" " + rng.choice(words) + b" " + data[at:]
    return data


def count_lie(rng: random.Random, data: bytes, reader: str) -> bytes:
    """A declared count or number that does not match the data."""
    claim = rng.choice([b"0", b"1", b"7", b"10000000", b"1000000000", long_digits(rng)])
    if reader == "bvh":
        data = re.sub(rb"Frames:\s*\d+", b"Frames: " + claim, data, count=1)
        if rng.random() < 0.3:
            data = re.sub(rb"CHANNELS \d[^\n]*", b"CHANNELS 0", data)
        return data
    if reader == "amc":
        return re.sub(rb"\n\d+\n", b"\n" + claim + b"\n", data, count=rng.randint(1, 3))
    return re.sub(rb"\bid \d+", b"id " + claim, data, count=rng.randint(1, 3))


def deep_nesting(rng: random.Random, data: bytes, reader: str) -> bytes:
    """A chain of joints or bones of a depth around and far beyond the readers' limit."""
    depth = rng.choice([100, 498, 499, 500, 1000, 3000])
    if reader == "bvh":
        chans = b"CHANNELS 3 Zrotation Xrotation Yrotation\n"
        text = b"HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\n" + chans
        text += b"".join(b"JOINT j%d\n{\nOFFSET 0 1 0\n" % i + chans for i in range(1, depth))
        text += b"End Site\n{\nOFFSET 0 1 0\n}\n" + b"}\n" * depth
        return text + b"MOTION\nFrames: 1\nFrame Time: 0.01\n" + b"0 " * 3 * depth + b"\n"
    if reader == "asf":
        head, _, _ = data.partition(b":bonedata")
        bones = b"".join(b"begin\nid %d\nname d%d\ndirection 0 1 0\nlength 1\ndof rx\nend\n"
                         % (i, i) for i in range(depth))
        tree = b"root d0\n" + b"".join(b"d%d d%d\n" % (i, i + 1) for i in range(depth - 1))
        return head + b":bonedata\n" + bones + b":hierarchy\nbegin\n" + tree + b"end\n"
    return duplicate_lines(rng, data, reader)  # an AMC has no nesting: repeat lines instead


def wide_siblings(rng: random.Random, data: bytes, reader: str) -> bytes:
    """Thousands of sibling joints or bones under the root."""
    width = rng.choice([100, 100, 2000, 2000, 20000])
    if reader == "bvh":
        head, _, _ = data.partition(b"MOTION")
        kids = b"".join(b"JOINT w%d\n{\nOFFSET 0 1 0\nCHANNELS 0\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n"
                        % i for i in range(width))
        at = head.find(b"JOINT")
        if at < 0:
            return data
        return head[:at] + kids + head[at:] + b"MOTION" + data.partition(b"MOTION")[2]
    if reader == "asf":
        bones = b"".join(b"begin\nname w%d\ndirection 0 1 0\nlength 1\nend\n" % i
                         for i in range(width))
        data = data.replace(b":bonedata\n", b":bonedata\n" + bones, 1)
        kids = b" ".join(b"w%d" % i for i in range(width))
        return re.sub(rb"(:hierarchy\s*\n\s*begin\s*\n)", lambda m: m.group(1) + b"root "
                      + kids + b"\n", data, count=1)
    return duplicate_lines(rng, data, reader)


MUTATORS: list[Callable[[random.Random, bytes, str], bytes]] = [
    flip_bytes, drop_lines, duplicate_lines, replace_number, truncate, crlf, bom, junk_tokens,
    count_lie, deep_nesting, wide_siblings,
]
#: Relative weights: the cheap local mutators most often, the big structural ones rarely.
WEIGHTS = [6, 4, 3, 8, 3, 1, 1, 3, 3, 0.4, 0.4]


def mutated(rng: random.Random, reader: str) -> bytes:
    data = source(rng, reader)
    for mutator in rng.choices(MUTATORS, WEIGHTS, k=rng.randint(1, 4)):
        data = mutator(rng, data, reader)
    return data


# -- results ----------------------------------------------------------------------------------


@dataclass
class Tally:
    """Outcomes of one group of cases (one reader, or the CLI with one input kind)."""

    section: str
    group: str
    counts: Counter = field(default_factory=Counter)
    examples: dict[str, str] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)

    def add(self, outcome: str, detail: str = "", inputs: tuple[Path, ...] = ()) -> None:
        """Count an outcome; a failure's ``inputs`` are copied to :data:`KEEP` if set."""
        self.counts[outcome] += 1
        if outcome not in ("accepted", "clean"):
            self.examples.setdefault(outcome, detail[:300])
            self.failures.append(f"{outcome}: {detail[:300]}")
            if KEEP is not None:
                keep_case(self, outcome, detail, inputs)


#: Where the inputs of failed cases are copied (``--keep``), or None.
KEEP: Path | None = None


def keep_case(tally: Tally, outcome: str, detail: str, inputs: tuple[Path, ...]) -> None:
    """Copy a failed case's input files and its detail into a folder of :data:`KEEP`."""
    assert KEEP is not None
    n = len(tally.failures)
    folder = KEEP / re.sub(r"[^a-z0-9]+", "_", f"{tally.section} {tally.group}".lower()) / \
        f"{n:04d}_{outcome}"
    folder.mkdir(parents=True, exist_ok=True)
    for f in inputs:
        if f.is_file():
            shutil.copy(f, folder / f.name)
    (folder / "detail.txt").write_text(detail + "\n")


def limit_memory() -> None:
    """In a child process: cap the address space so a blow-up fails there, not here."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    # one BLAS thread: its per-thread buffers would otherwise eat into the address space
    env["OPENBLAS_NUM_THREADS"] = "1"
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return env


# -- reader API section -----------------------------------------------------------------------


def worker() -> None:
    """Read cases named on stdin (one JSON object a line); answer one JSON line each."""
    limit_memory()
    import numpy as np

    from motiongraph.core.errors import FormatError
    from motiongraph.mocap.amc import read_amc
    from motiongraph.mocap.asf import read_asf
    from motiongraph.mocap.bvh import read_bvh

    skeleton = read_asf(ASF_PATH)
    print("ready", flush=True)  # cases are timed from here, not from interpreter start-up
    for line in sys.stdin:
        case = json.loads(line)
        path = case["path"]
        started = time.perf_counter()
        try:
            if case["reader"] == "asf":
                result = read_asf(path).skeleton
                finite = bool(np.all(np.isfinite(result.offsets)))
            else:
                m = read_amc(path, skeleton) if case["reader"] == "amc" else read_bvh(path)
                finite = all(np.all(np.isfinite(a)) for a in (m.root_positions, m.rotations))
                finite = finite and (m.translations is None or bool(np.all(np.isfinite(
                    m.translations)))) and bool(np.isfinite(m.fps))
            answer = ("accepted", "") if finite else ("internal", "accepted non-finite values")
        except FormatError as exc:
            text = str(exc)
            one_line = "\n" not in text and len(text) < len(path) + 300
            answer = ("clean", "") if one_line else ("internal", f"long message: {text[:200]}")
        except MemoryError:
            answer = ("memory", "MemoryError")
        except Exception as exc:  # the point of the benchmark: count, do not stop
            answer = ("internal", f"{type(exc).__name__}: {exc}")
        # the worker times its own case: the parent may be busy writing the next one (a
        # mutated file of hundreds of megabytes) when this answer arrives
        print(json.dumps({"outcome": answer[0], "detail": answer[1][:300],
                          "seconds": time.perf_counter() - started}), flush=True)


class Worker:
    """A worker subprocess with at most one case in flight; restarted after a hang or crash."""

    def __init__(self, timeout: float, mode: str = "--worker") -> None:
        self.timeout = timeout
        self.mode = mode
        self.proc: subprocess.Popen | None = None
        self.case: tuple[int, str] | None = None  # (case number, reader) in flight
        self.path: Path | None = None  # its input file
        self.deadline = 0.0

    def send(self, k: int, reader: str, path: Path) -> None:
        if self.proc is None or self.proc.poll() is not None:
            self.proc = subprocess.Popen(
                [sys.executable, __file__, self.mode], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, text=True, env=child_env())
            assert self.proc.stdout is not None
            self.proc.stdout.readline()  # "ready" (or EOF, seen as a crash on the case)
        assert self.proc.stdin is not None
        self.proc.stdin.write(json.dumps({"reader": reader, "path": str(path)}) + "\n")
        self.proc.stdin.flush()
        self.case = (k, reader)
        self.path = path
        self.deadline = time.monotonic() + self.timeout

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self.proc = None

    def receive(self) -> tuple[str, str]:
        """The outcome of the case in flight (its output is ready, or its time is up)."""
        assert self.proc is not None and self.proc.stdout is not None
        self.case = None
        answered, _, _ = select.select([self.proc.stdout], [], [], 0)
        if not answered and time.monotonic() > self.deadline:
            self.stop()
            return "hang", f"over {self.timeout:g} s"
        line = self.proc.stdout.readline()
        if not line:
            code = self.proc.wait()
            self.proc = None
            # under RLIMIT_AS a failed allocation outside Python can kill the process
            if code in (-signal.SIGKILL, -signal.SIGSEGV, -signal.SIGABRT):
                return "memory", f"worker died with signal {-code}"
            return "internal", f"worker exited with {code}"
        answer = json.loads(line)
        seconds = answer.get("seconds", 0.0)
        if seconds > self.timeout:
            return "hang", f"answered in {seconds:.1f} s, over {self.timeout:g} s"
        return answer["outcome"], answer["detail"]


def reader_section(args: argparse.Namespace) -> list[Tally]:
    rng = random.Random(args.seed)
    tallies = {r: Tally("reader API", r) for r in ("asf", "amc", "bvh")}
    workers = [Worker(args.timeout) for _ in range(max(1, args.jobs))]
    done = 0

    def collect(block: bool) -> list[Worker]:
        """Record finished (or timed-out) cases; the workers that are free."""
        nonlocal done
        busy = [w for w in workers if w.case is not None]
        if busy:
            wait = max(0.0, min(w.deadline for w in busy) - time.monotonic()) if block else 0
            ready, _, _ = select.select([w.proc.stdout for w in busy], [], [], wait)
            for w in busy:
                if w.proc.stdout in ready or time.monotonic() > w.deadline:
                    k, reader = w.case
                    path = w.path
                    outcome, detail = w.receive()
                    tallies[reader].add(outcome, f"case {k}: {detail}", (path,))
                    done += 1
                    if args.progress and done % 1000 == 0:
                        print(f"  reader cases: {done}/{args.cases}", file=sys.stderr,
                              flush=True)
        return [w for w in workers if w.case is None]

    with tempfile.TemporaryDirectory(prefix="mgfuzz_") as tmp:
        try:
            for k in range(args.cases):
                free = collect(block=False) or collect(block=True)
                while not free:
                    free = collect(block=True)
                reader = rng.choice(("asf", "amc", "amc", "bvh", "bvh"))
                # one file per worker slot: a file is rewritten only once its case is done
                path = Path(tmp) / f"w{workers.index(free[0])}.{reader}"
                path.write_bytes(mutated(rng, reader))
                free[0].send(k, reader, path)
            while any(w.case is not None for w in workers):
                collect(block=True)
        finally:
            for w in workers:
                w.stop()
    return list(tallies.values())


# -- CLI section ------------------------------------------------------------------------------


def mgconvert_command() -> list[str]:
    found = shutil.which("mgconvert")
    if found:
        return [found]
    return [sys.executable, "-c", "import sys; from motiongraph.cli.convert import main; "
            "sys.exit(main())"]


def cli_case(rng: random.Random, tmp: Path, k: int) -> tuple[str, list[str]]:
    """A mutated input and an mgconvert command line for it."""
    kind = rng.choice(("amc", "asf", "bvh"))
    out = tmp / f"out{k % 2}.{rng.choice(('bvh', 'amc'))}"
    if kind == "bvh":
        path = tmp / "in.bvh"
        path.write_bytes(mutated(rng, "bvh"))
        return kind, [str(path), "-o", str(out)]
    if kind == "amc":
        path = tmp / "in.amc"
        path.write_bytes(mutated(rng, "amc"))
        return kind, ["--asf", str(ASF_PATH), str(path), "-o", str(out)]
    skel = tmp / "in.asf"
    skel.write_bytes(mutated(rng, "asf"))
    clip = tmp / "clip.amc"
    clip.write_bytes(amc_head(rng.choice(AMC_PATHS), rng.randint(1, 10)))
    return kind, ["--asf", str(skel), str(clip), "-o", str(out)]


def inputs(argv: list[str]) -> tuple[Path, ...]:
    """The mutated input files of an mgconvert command line (not the bundled ones)."""
    return tuple(Path(a) for a in argv if a.startswith(tempfile.gettempdir())
                 and Path(a).name.startswith(("in.", "clip.")))


def cli_section(args: argparse.Namespace) -> list[Tally]:
    rng = random.Random(args.seed + 1)
    tallies = {r: Tally("mgconvert CLI", r) for r in ("asf", "amc", "bvh")}
    command = mgconvert_command()
    with tempfile.TemporaryDirectory(prefix="mgfuzz_cli_") as tmp:
        for k in range(args.cli_cases):
            kind, argv = cli_case(rng, Path(tmp), k)
            start = time.perf_counter()
            try:
                done = subprocess.run(command + argv, capture_output=True, text=True,
                                      timeout=args.cli_timeout, env=child_env(),
                                      preexec_fn=limit_memory, errors="replace")
            except subprocess.TimeoutExpired:
                tallies[kind].add("hang", f"case {k}: over {args.cli_timeout:g} s",
                                  inputs(argv))
                continue
            seconds = time.perf_counter() - start
            err = done.stderr.strip().split("\n") if done.stderr.strip() else []
            if "MemoryError" in done.stderr or done.returncode in (-signal.SIGKILL,
                                                                   -signal.SIGSEGV):
                tallies[kind].add("memory", f"case {k}: {done.stderr[-300:]}", inputs(argv))
            elif "Traceback" in done.stderr or done.returncode not in (0, 2):
                tallies[kind].add("internal", f"case {k}: exit {done.returncode}: "
                                  f"{done.stderr[-300:]}", inputs(argv))
            elif done.returncode == 2 and len(err) != 1:
                tallies[kind].add("internal", f"case {k}: {len(err)} stderr lines: "
                                  f"{done.stderr[-300:]}", inputs(argv))
            elif seconds > args.timeout:
                tallies[kind].add("hang", f"case {k}: {seconds:.1f} s", inputs(argv))
            else:
                tallies[kind].add("accepted" if done.returncode == 0 else "clean")
            if args.progress and (k + 1) % 50 == 0:
                print(f"  CLI cases: {k + 1}/{args.cli_cases}", file=sys.stderr, flush=True)
    return list(tallies.values())


# -- graph tampering section ------------------------------------------------------------------


def graph_worker() -> None:
    """Load tampered graph files named on stdin and drive what loads; one JSON answer each."""
    limit_memory()
    import numpy as np

    from motiongraph.core.errors import GraphFileError
    from motiongraph.runtime.controller import Command, Controller
    from motiongraph.runtime.graph import MotionGraph

    print("ready", flush=True)
    for line in sys.stdin:
        path = json.loads(line)["path"]
        try:
            graph = MotionGraph.load(path)
            ctl = Controller(graph)  # the wall clock: search budgets hold as in the game
            for i in range(120):
                click = (1.0, 3.0) if i == 60 else None
                pose = ctl.step(1 / 60, Command(frozenset({"up"} if i < 60 else ()), click))
            finite = bool(np.all(np.isfinite(pose.positions)))
            answer = ("accepted", "") if finite else ("internal", "non-finite pose")
        except GraphFileError as exc:
            text = str(exc)
            one_line = "\n" not in text and len(text) < len(path) + 300
            answer = ("clean", "") if one_line else ("internal", f"long message: {text[:200]}")
        except MemoryError:
            answer = ("memory", "MemoryError")
        except Exception as exc:  # counted, not raised
            answer = ("internal", f"{type(exc).__name__}: {exc}")
        print(json.dumps({"outcome": answer[0], "detail": answer[1][:300]}), flush=True)


#: Values a tampered number may take.
_BAD_NUMBERS = (0, -1, 1, 2**31, -(2**40), 1e300, -1e300, float("nan"), float("inf"), 1e-300)


def tamper(rng: random.Random, arrays: dict, meta: dict) -> str:
    """Change ``arrays`` and ``meta`` (in place) the way a buggy writer would; the change, in
    words."""
    import numpy as np

    kind = rng.choice(("value", "value", "scale", "shorten", "shuffle", "meta", "meta-type",
                       "meta-drop", "zero"))
    name = rng.choice(sorted(arrays))
    arr = np.array(arrays[name])
    if kind in ("value", "zero") and arr.size:
        flat = arr.reshape(-1)
        count = 1 if kind == "value" else flat.size
        idx = [rng.randrange(flat.size) for _ in range(count)] if kind == "value" else \
            slice(None)
        v = rng.choice(_BAD_NUMBERS) if kind == "value" else 0
        if flat.dtype == bool:
            flat[idx] = bool(v == v and v)
        elif np.issubdtype(flat.dtype, np.integer):
            info = np.iinfo(flat.dtype)
            iv = int(v) if v == v and abs(v) < 2**62 else info.max
            flat[idx] = min(max(iv, info.min), info.max)
        else:
            with np.errstate(over="ignore"):
                flat[idx] = v
        arrays[name] = flat.reshape(arr.shape)
        return f"{kind} {name}"
    if kind == "scale" and arr.size and np.issubdtype(arr.dtype, np.number):
        factor = rng.choice((2, 10, -1, 1000))
        info = np.iinfo(arr.dtype) if np.issubdtype(arr.dtype, np.integer) else None
        scaled = arr.astype(np.float64) * factor
        if info is not None:
            scaled = np.clip(scaled, info.min, info.max)
        arrays[name] = scaled.astype(arr.dtype)
        return f"scale {name} by {factor}"
    if kind == "shorten" and arr.ndim and arr.shape[0] > 1:
        arrays[name] = arr[: rng.randrange(arr.shape[0])]
        return f"shorten {name}"
    if kind == "shuffle" and arr.ndim and arr.shape[0] > 1:
        arrays[name] = arr[np.random.default_rng(rng.randrange(2**32)).permutation(arr.shape[0])]
        return f"shuffle {name}"
    key = rng.choice(sorted(meta))
    if kind == "meta-drop":
        del meta[key]
        return f"drop meta {key}"
    if kind == "meta-type":
        meta[key] = rng.choice((None, "x", [], {}, True, 7))
        return f"meta {key} of another type"
    if isinstance(meta[key], (int, float)) and not isinstance(meta[key], bool):
        meta[key] = rng.choice(_BAD_NUMBERS)
    elif isinstance(meta[key], list) and meta[key]:
        meta[key] = meta[key][: rng.randrange(len(meta[key]))]
    elif isinstance(meta[key], dict) and meta[key]:
        sub = rng.choice(sorted(meta[key]))
        meta[key] = dict(meta[key]) | {sub: rng.choice((None, -1, 1e300, "x", []))}
    else:
        meta[key] = rng.choice(_BAD_NUMBERS)
    return f"meta {key}"


def graph_section(args: argparse.Namespace) -> list[Tally]:
    if args.graph_cases <= 0:
        return []
    import numpy as np

    from motiongraph.build.cache import default_graph
    from motiongraph.core.graphfile import read_graph_file, write_graph_file

    base = read_graph_file(default_graph(), mmap=False)
    base_meta = {k: v for k, v in base.meta.items() if k != "format_version"}
    rng = random.Random(args.seed + 2)
    tally = Tally("graph files (CRC valid)", "MotionGraph.load + 2 s of play")
    worker = Worker(args.timeout, "--graph-worker")
    with tempfile.TemporaryDirectory(prefix="mgfuzz_graph_") as tmp:
        for k in range(args.graph_cases):
            arrays = {n: np.array(a) for n, a in base.arrays.items()}
            meta = json.loads(json.dumps(base_meta))
            what = "; ".join(tamper(rng, arrays, meta) for _ in range(rng.randint(1, 3)))
            path = Path(tmp) / f"case{k % 4}.bin"
            try:
                write_graph_file(path, arrays, meta)
            except (ValueError, TypeError) as exc:  # the writer itself refused the content
                tally.add("clean", f"case {k}: writer refused: {exc}")
                continue
            worker.send(k, "graph", path)
            assert worker.proc is not None and worker.proc.stdout is not None
            select.select([worker.proc.stdout], [], [], args.timeout)
            outcome, detail = worker.receive()
            tally.add(outcome, f"case {k} ({what}): {detail}", (path,))
            if args.progress and (k + 1) % 50 == 0:
                print(f"  graph cases: {k + 1}/{args.graph_cases}", file=sys.stderr,
                      flush=True)
    worker.stop()
    return [tally]


#: The benchmark's sections, run in order; append a function to add one.
SECTIONS: list[Callable[[argparse.Namespace], list[Tally]]] = [reader_section, cli_section,
                                                                graph_section]


def report(tallies: list[Tally], seconds: float, args: argparse.Namespace) -> str:
    tried = {"reader": f"{args.cases} reader API cases", "cli": f"{args.cli_cases} CLI cases",
             "graph": f"{args.graph_cases} tampered graphs"}
    run = [tried[s] for s in (args.sections or tried)]
    lines = [f"seed {args.seed}, {', '.join(run)}, {seconds / 60:.1f} min", "",
             "| section | group | tried | " + " | ".join(OUTCOMES) + " |",
             "|---|---|---:|" + "---:|" * len(OUTCOMES)]
    for t in tallies:
        lines.append(f"| {t.section} | {t.group} | {sum(t.counts.values())} | "
                     + " | ".join(str(t.counts[o]) for o in OUTCOMES) + " |")
    for section in dict.fromkeys(t.section for t in tallies):
        total: Counter = Counter()
        for t in tallies:
            if t.section == section:
                total.update(t.counts)
        lines.append(f"| {section} | all | {sum(total.values())} | "
                     + " | ".join(str(total[o]) for o in OUTCOMES) + " |")
    for t in tallies:
        for outcome, example in t.examples.items():
            lines.append(f"first {outcome} ({t.section}, {t.group}): {example}")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--cases", type=int, default=30000, help="reader API cases")
    p.add_argument("--cli-cases", type=int, default=500, help="mgconvert cases")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds a case may take before it counts as a hang")
    p.add_argument("--cli-timeout", type=float, default=60.0,
                   help="seconds after which an mgconvert run is killed")
    p.add_argument("--jobs", type=int, default=2, help="reader API worker processes")
    p.add_argument("--progress", action="store_true", help="progress lines on stderr")
    p.add_argument("--graph-cases", type=int, default=500, help="tampered graph files")
    p.add_argument("--sections", nargs="+", choices=[f.__name__.removesuffix("_section")
                                                      for f in SECTIONS],
                   help="run only these sections (default: all)")
    p.add_argument("--keep", type=Path, metavar="DIR",
                   help="copy the input files of every failed case (internal, hang, memory) "
                   "into DIR, one folder a case with its detail")
    p.add_argument("--list-failures", action="store_true",
                   help="list every failed case after the table, not only the first of each "
                   "kind")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--graph-worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        worker()
        return
    if args.graph_worker:
        graph_worker()
        return
    global KEEP
    KEEP = args.keep
    sections = [f for f in SECTIONS if args.sections is None
                or f.__name__.removesuffix("_section") in args.sections]
    start = time.perf_counter()
    tallies = [t for section in sections for t in section(args)]
    print(report(tallies, time.perf_counter() - start, args))
    if args.list_failures:
        for t in tallies:
            for failure in t.failures:
                print(f"{t.section}, {t.group}: {failure}")


if __name__ == "__main__":
    main()
