"""Controller tick time, this checkout against another, in alternating rounds of one run.

Five scenarios, each a fresh controller warmed up for ``--warmup`` seconds and then timed
tick by tick (``Controller.step`` wall clock) for ``--seconds`` of simulated time at 60 Hz:

- ``walk``: arrow keys, forward with turns left and right every 4 s;
- ``run``: the same with Shift held;
- ``click``: a floor target 6 m away every 8 s, in a turning direction, and the walk to it
  (on ``--graph``, the bare default graph unless given: no go-to table, so A* plans);
- ``click-goto`` and ``click-hybrid``: the same clicks on ``--goto-graph`` (the game's
  default graph, with its policies and go-to table, unless given) with control="policy"
  (a click within the table's reach walked by look-ups, no A*) and control="hybrid".

Each round runs the baseline checkout (``--code FOLDER``) and this one, each in its own
process (so each imports its own ``motiongraph``), alternating which goes first. The table
gives p50, p90, p99 and max tick time in ms per scenario and code, and new/old ratios;
``own`` is the tick less the search and planning time the controller itself reports
(``Controller.search_ms``), i.e. the time of the stages around steering.

With ``--stages`` each child also reports, for the walk, the mean and p50 per tick of the
controller's stages (its stage objects' methods wrapped in a timer on that one controller:
``intent.read``, ``navigate.decide``, ``playhead.advance``, ``posing.pose`` and the foot
locker inside it, …), to see where a tick goes.

Usage::

    python benchmarks/bench_tick.py --code ../tick_base [--graph PATH] [--rounds 3] [--stages]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DT = 1.0 / 60.0
SCENARIOS = ("walk", "run", "click", "click-goto", "click-hybrid")
#: The controls of the scenarios on the go-to graph.
GOTO_CONTROLS = {"click-goto": "policy", "click-hybrid": "hybrid"}
TURNS = (frozenset(), frozenset({"left"}), frozenset({"right"}), frozenset())


def _keys(scenario: str, t: float) -> frozenset[str]:
    if scenario.startswith("click"):
        return frozenset()
    keys = frozenset({"up"}) | TURNS[int(t // 4.0) % 4]
    return keys | {"shift"} if scenario == "run" else keys


def _time_stages(ctl) -> dict[str, list[float]]:
    """Wrap the controller's stage methods in timers; returns {stage: [ms per call]}."""
    spent: dict[str, list[float]] = {}
    targets = [
        (ctl.intent, "read", "intent.read"), (ctl.intent, "smooth", "intent.smooth"),
        (ctl.mode, "on_input", "mode.on_input"), (ctl.navigator, "decide", "navigate.decide"),
        (ctl.takeoff, "step", "takeoff.step"), (ctl.playhead, "advance", "playhead.advance"),
        (ctl.posing, "assist", "posing.assist"), (ctl.posing, "pose", "posing.pose"),
        (ctl.playhead, "prefetch", "playhead.prefetch"),
    ]
    if ctl.posing.locker is not None:
        targets.append((ctl.posing.locker, "apply", "posing.pose: footlock.apply"))
    for obj, name, label in targets:
        f = getattr(obj, name)
        times = spent.setdefault(label, [])

        def timed(*args, _f=f, _times=times, **kwargs):
            t0 = time.perf_counter()
            out = _f(*args, **kwargs)
            _times.append((time.perf_counter() - t0) * 1e3)
            return out

        setattr(obj, name, timed)
    return spent


def time_scenario(graph, scenario: str, warmup_s: float, seconds: float,
                  stages: bool = False) -> tuple[list[float], list[float], dict]:
    """(tick ms, tick less search ms, {stage: (mean, p50) ms a tick}) of each timed tick of
    one scenario (stages only when ``stages``)."""
    from motiongraph.runtime.control.intent import Command
    from motiongraph.runtime.control.params import ControllerParams
    from motiongraph.runtime.controller import Controller

    ctl = Controller(graph, ControllerParams(control=GOTO_CONTROLS.get(scenario, "policy")),
                     (0.0, 0.0), 0.0)
    spent = _time_stages(ctl) if stages else {}
    n_warm, n = round(warmup_s / DT), round(seconds / DT)
    ticks, own = [], []
    clicks = 0
    for i in range(n_warm + n):
        t = i * DT
        click = None
        if scenario.startswith("click") and i % round(8.0 / DT) == 0:
            root = ctl.pose.root
            ang = 2.0 * clicks
            click = (float(root[0]) + 6.0 * math.sin(ang), float(root[2]) + 6.0 * math.cos(ang))
            clicks += 1
        cmd = Command(keys=_keys(scenario, t), click=click, camera_heading=0.0)
        t0 = time.perf_counter()
        ctl.step(DT, cmd)
        ms = (time.perf_counter() - t0) * 1e3
        if i == n_warm - 1:
            for v in spent.values():
                v.clear()
        if i >= n_warm:
            ticks.append(ms)
            own.append(ms - ctl.search_ms)
    per_tick = {k: (sum(v) / n, float(np.median(v)) if v else 0.0) for k, v in spent.items()}
    return ticks, own, per_tick


def child(graph_path: str, goto_path: str, warmup_s: float, seconds: float,
          stages: bool) -> None:
    """Time every scenario under the importable ``motiongraph``; print JSON."""
    from motiongraph.runtime.graph import MotionGraph

    graph, goto = MotionGraph.load(graph_path), MotionGraph.load(goto_path)
    out = {s: time_scenario(goto if s in GOTO_CONTROLS else graph, s, warmup_s, seconds)
           for s in SCENARIOS}
    if stages:
        out["stages"] = time_scenario(graph, "walk", warmup_s, seconds, stages=True)[2]
    print(json.dumps(out))


def run_child(code: Path, graph_path: str, goto_path: str, warmup_s: float, seconds: float,
              stages: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(code))
    res = subprocess.run([sys.executable, __file__, "--child", "--graph", graph_path,
                          "--goto-graph", goto_path,
                          "--warmup", str(warmup_s), "--seconds", str(seconds)]
                         + (["--stages"] if stages else []),
                         env=env, check=True, capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def _stats(x: list[float]) -> tuple[float, float, float, float]:
    a = np.asarray(x)
    return (float(np.percentile(a, 50)), float(np.percentile(a, 90)),
            float(np.percentile(a, 99)), float(a.max()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--code", type=Path, help="the baseline checkout (repository root)")
    ap.add_argument("--graph", help="graph file (default: the bundled default graph)")
    ap.add_argument("--goto-graph", help="graph file with a go-to table for click-goto and "
                    "click-hybrid (default: the game's default graph)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--warmup", type=float, default=5.0, help="seconds before timing")
    ap.add_argument("--seconds", type=float, default=20.0, help="timed seconds a scenario")
    ap.add_argument("--stages", action="store_true",
                    help="also time the controller's stages (walk; a separate run)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.graph is None:
        from motiongraph.build.cache import default_graph
        args.graph = str(default_graph())
    if args.goto_graph is None:
        from motiongraph.cli.policies import default_graph_with_policies
        args.goto_graph = str(default_graph_with_policies())
    if args.child:
        child(args.graph, args.goto_graph, args.warmup, args.seconds, args.stages)
        return
    codes = {"new": REPO}
    if args.code is not None:
        codes = {"old": args.code.resolve(), "new": REPO}
    got: dict[str, dict[str, tuple[list[float], list[float]]]] = {
        c: {s: ([], []) for s in SCENARIOS} for c in codes}
    stage_runs: dict[str, list[dict]] = {c: [] for c in codes}
    for r in range(args.rounds):
        order = list(codes) if r % 2 == 0 else list(codes)[::-1]
        for c in order:
            res = run_child(codes[c], args.graph, args.goto_graph, args.warmup, args.seconds,
                            args.stages)
            if args.stages:
                stage_runs[c].append(res["stages"])
            for s in SCENARIOS:
                got[c][s][0].extend(res[s][0])
                got[c][s][1].extend(res[s][1])
            print(f"round {r + 1}/{args.rounds}: {c} done", file=sys.stderr)
    print(f"graph {args.graph} (go-to graph {args.goto_graph}); {args.rounds} rounds x "
          f"{args.seconds:g} s a scenario (after {args.warmup:g} s warm-up); ms; load average "
          f"{os.getloadavg()[0]:.2f}")
    print(f"{'scenario':9s} {'code':4s} {'what':5s} {'p50':>7s} {'p90':>7s} {'p99':>7s} "
          f"{'max':>7s}")
    for s in SCENARIOS:
        for k, what in enumerate(("tick", "own")):
            for c in codes:
                st = _stats(got[c][s][k])
                print(f"{s:9s} {c:4s} {what:5s} " + " ".join(f"{v:7.3f}" for v in st))
            if "old" in codes:
                old, new = _stats(got["old"][s][k]), _stats(got["new"][s][k])
                print(f"{s:9s} {'new/old':>10s} " +
                      " ".join(f"{n / o:7.2f}" for n, o in zip(new, old, strict=True)))
    if args.stages:
        print("\nstages of the walk, ms a tick (mean over rounds of: mean, p50 a call)")
        print(f"{'stage':30s} " + " ".join(f"{c + ' mean':>9s} {c + ' p50':>9s}" for c in codes))
        for label in stage_runs["new"][0]:
            cells = []
            for c in codes:
                runs = [run[label] for run in stage_runs[c] if label in run]
                cells.append(f"{np.mean([m for m, _ in runs]):9.3f} "
                             f"{np.mean([p for _, p in runs]):9.3f}")
            print(f"{label:30s} " + " ".join(cells))


if __name__ == "__main__":
    main()
