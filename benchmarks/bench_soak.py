"""Simulated soak: the controller driven by a long random script at the 60 Hz tick.

A deterministic headless run (as ``mgplay --headless``) with a per-tick log and a recording,
for a given simulated duration (default 60 minutes = 216,000 ticks). The process's resident
memory is sampled every simulated minute; the figure that matters is its growth after the
first minute (target: under 20 MB), when the graph's derived tables and the search's caches
have been built and only the run itself could still grow. The recording is written at the end
and the time and memory that takes are reported apart.

Usage::

    python benchmarks/bench_soak.py                     # 60 simulated minutes
    python benchmarks/bench_soak.py --minutes 5 --out /some/folder

Outputs (``soak.jsonl``, ``soak.bvh``) go to ``--out``, by default the ``soak`` folder of the
project cache (:func:`motiongraph.build.cache.cache_dir`).
"""

from __future__ import annotations

import argparse
import json
import random
import resource
import sys
import time
from pathlib import Path

from motiongraph.build.cache import cache_dir
from motiongraph.cli.policies import default_graph_with_policies as default_graph
from motiongraph.mocap.save import save_motion
from motiongraph.runtime.graph import MotionGraph
from motiongraph.sim.commands import ScriptPlayer
from motiongraph.sim.loop import TICK_HZ, Simulation
from motiongraph.sim.script import Event, Script

#: Ticks in one simulated minute.
MINUTE_TICKS = int(60 * TICK_HZ)


def rss_mb() -> float:
    """Resident set size of this process, MB (Linux ``/proc/self/statm``)."""
    import os

    with open("/proc/self/statm", encoding="ascii") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def random_script(seconds: float, seed: int) -> Script:
    """Random play: arrow keys held and changed every 0.5 to 4 s, Shift now and then,
    Space taps, and floor clicks within 15 m of the origin."""
    rng = random.Random(seed)
    events: list[Event] = []
    held: set[str] = set()
    t = 0.0
    while t < seconds:
        roll = rng.random()
        if roll < 0.55:
            key = rng.choice(["up", "down", "left", "right", "shift"])
            down = key not in held
            (held.add if down else held.discard)(key)
            events.append(Event(round(t, 6), key=key, down=down))
        elif roll < 0.7:
            events.append(Event(round(t, 6), key="space", down=True))
            events.append(Event(round(t + 0.1, 6), key="space", down=False))
        elif roll < 0.85:
            events.append(Event(round(t, 6), click=(round(rng.uniform(-15, 15), 3),
                                                    round(rng.uniform(-15, 15), 3))))
        else:
            events.append(Event(round(t, 6), camera=round(rng.uniform(-180, 180), 3)))
        t += rng.uniform(0.5, 4.0)
    events.sort(key=lambda e: e.t)
    return Script(seconds, 0.0, tuple(events))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=60.0, help="simulated minutes (default 60)")
    p.add_argument("--graph", help="graph file (default: the cached default graph)")
    p.add_argument("--out", help="folder for soak.jsonl and soak.bvh "
                                 "(default: <project cache>/soak)")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    out = Path(args.out) if args.out else cache_dir() / "soak"
    out.mkdir(parents=True, exist_ok=True)
    graph = MotionGraph.load(args.graph or default_graph())
    seconds = args.minutes * 60.0
    script = random_script(seconds, args.seed)
    ticks = round(seconds * TICK_HZ)
    print(f"soak: {ticks} ticks ({args.minutes:g} simulated minutes), "
          f"{len(script.events)} events, outputs in {out}", flush=True)
    samples: list[tuple[int, float]] = [(0, rss_mb())]
    start = time.perf_counter()
    with Simulation(graph, ScriptPlayer(script), log_path=out / "soak.jsonl",
                    record=True) as sim:
        for i in range(1, ticks + 1):
            sim.tick(0.0)
            if i % MINUTE_TICKS == 0:
                samples.append((i, rss_mb()))
                rate = i / (time.perf_counter() - start)
                print(f"  minute {i // MINUTE_TICKS:3d}: RSS {samples[-1][1]:7.1f} MB, "
                      f"{rate:6.0f} ticks/s", flush=True)
    run_s = time.perf_counter() - start
    before_write = rss_mb()
    t0 = time.perf_counter()
    save_motion(out / "soak.bvh", sim.motion("soak"))
    write_s = time.perf_counter() - t0
    after_first = [mb for i, mb in samples if i >= MINUTE_TICKS]
    growth = (max(after_first) - after_first[0]) if after_first else 0.0
    summary = {
        "ticks": ticks,
        "ticks_per_s": round(ticks / run_s, 1),
        "rss_start_mb": round(samples[0][1], 1),
        "rss_after_first_minute_mb": round(after_first[0], 1) if after_first else None,
        "rss_max_mb": round(max(mb for _, mb in samples), 1),
        "rss_growth_after_first_minute_mb": round(growth, 1),
        "rss_before_write_mb": round(before_write, 1),
        "rss_peak_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3, 1),
        "record_write_s": round(write_s, 1),
        "log_bytes": (out / "soak.jsonl").stat().st_size,
        "bvh_bytes": (out / "soak.bvh").stat().st_size,
        "target_met": growth < 20.0,
    }
    print(json.dumps(summary, indent=1))
    return 0 if growth < 20.0 else 1


if __name__ == "__main__":
    sys.exit(main())
