"""Benchmark: the default ``mgbuild`` (policies baked) and the policy solves, this checkout
against another in the same run (issue 13's "under 10 s at 30 Hz").

Two cases, each in a fresh process whose ``PYTHONPATH`` puts the measured checkout first:

- ``mgbuild`` with no clip arguments (the bundled set, policies on by default), end to end
  as a user runs it: the wall time of ``python -m motiongraph.cli.build -q -o FILE``,
  interpreter start and imports included, and the build's own stage times from its summary;
- the solves alone on a graph file: the steering policy of each weight set the build bakes
  (:func:`motiongraph.build.policy.solve_steering`) and the go-to policy
  (:func:`motiongraph.build.gotopolicy.solve_goto`, whether or not that checkout's
  ``mgbuild`` bakes it by default), and the go-to problem (its stop routes and tracks,
  :func:`motiongraph.cli.policies.goto_problem`), on the default graph built by this
  checkout's first run, and ``--graph FILE`` as well if given (e.g. a nine-subject graph);
  wall and CPU time, best of ``--solves``.

The go-to tables of the checkouts are then compared by their walks
(:meth:`motiongraph.runtime.gotopolicy.GotoTable.walk`, this checkout's runtime for both)
from ``--goto-walks`` seeded starts (a random node, a target 1–8 m away at a random bearing):
how many stand, their mean cost and arrival, and per start the cost against the
baseline's.

Runs alternate between the checkouts (``--reps`` rounds), so that both see the same load on
a shared machine; the table gives the best and the median of the rounds and the ratio
baseline / this. It also says whether both checkouts wrote the same graph bytes and solved
the same tables (SHA-256 of q and act per weight set).

``--code FOLDER`` is the baseline checkout (for example ``git worktree add --detach
../fastbuild_base main``); without it only this checkout is measured.

Usage::

    python benchmarks/bench_policy_build.py [--code FOLDER] [--reps 3] [--solves 3]
        [--graph FILE]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def child_solve(graph: Path, solves: int, save_goto: Path | None = None) -> dict:
    """In this process (the measured checkout first on the path): solve each weight set's
    steering policy and the go-to policy on ``graph``, and time the go-to problem; best
    wall and CPU seconds and the tables' digest (the go-to table saved to ``save_goto``,
    ``.npy``)."""
    import numpy as np

    from motiongraph.build.gotopolicy import GotoProblem, solve_goto
    from motiongraph.build.policy import solve_steering
    from motiongraph.cli.policies import goto_problem, policy_request
    from motiongraph.runtime.graph import MotionGraph

    g = MotionGraph.load(graph)
    arrays = {k: np.asarray(v) for k, v in g.arrays.items()}  # the solve reads edge_* only
    weight_sets = policy_request(goto=True)(arrays, g.meta)
    out: dict = {"nodes": len(arrays["node_edge_ptr"]) - 1, "edges": len(arrays["edge_src"]),
                 "sets": {}}

    def best(solve) -> tuple[float, float, object]:
        wall = cpu = float("inf")
        for _ in range(solves):
            t0, c0 = time.perf_counter(), time.process_time()
            result = solve()
            wall = min(wall, time.perf_counter() - t0)
            cpu = min(cpu, time.process_time() - c0)
        return wall, cpu, result

    for name, costs in sorted(weight_sets.items()):
        if isinstance(costs, GotoProblem):
            wall, cpu, pol = best(lambda c=costs: solve_goto(arrays, c))
            digest = hashlib.sha256(pol.value.tobytes()).hexdigest()[:16]
            out["sets"]["go-to"] = {"wall": wall, "cpu": cpu, "digest": digest,
                                    "sweeps": pol.sweeps}
            if save_goto is not None:
                np.save(save_goto, pol.value)
            wall, cpu, _ = best(lambda: goto_problem(MotionGraph.from_arrays(arrays, g.meta)))
            out["sets"]["go-to problem"] = {"wall": wall, "cpu": cpu, "digest": "-"}
            continue
        wall, cpu, pol = best(lambda c=costs: solve_steering(arrays, g.fps, c))
        digest = hashlib.sha256(pol.q.tobytes() + pol.act.tobytes()).hexdigest()[:16]
        out["sets"][name] = {"wall": wall, "cpu": cpu, "digest": digest}
    return out


def goto_walks(graph: Path, tables: dict[str, Path], starts: int) -> dict[str, list]:
    """Walks of each go-to table (``.npy`` files by checkout) on ``graph``, from the same
    seeded starts, with this checkout's runtime: per start (stands, cost s, arrival s)."""
    import math

    import numpy as np

    from motiongraph.build.gotopolicy import GotoPolicy, goto_arrays
    from motiongraph.cli.policies import goto_problem
    from motiongraph.runtime.gotopolicy import GotoTable
    from motiongraph.runtime.graph import MotionGraph
    from motiongraph.runtime.idle import idle_routes

    g = MotionGraph.load(graph)
    idle = idle_routes(g, g.labels)
    problem = goto_problem(g)
    if idle is None or problem is None:
        return {}
    rng = np.random.default_rng(2026)
    trials = []
    for _ in range(starts):
        node, r, th = int(rng.integers(g.num_nodes)), rng.uniform(1, 8), rng.uniform(-math.pi,
                                                                                   math.pi)
        trials.append((node, (r * math.sin(th), r * math.cos(th))))
    out = {}
    for code, path in tables.items():
        arr, meta = goto_arrays(GotoPolicy(np.load(path), problem.costs, 0, 0.0, 0.0))
        pol = dict(g.meta.get("policies") or {"steer": {}, "bytes": 0}) | {"goto": meta}
        table = GotoTable(MotionGraph.from_arrays({**g.arrays, **arr},
                                                  {**g.meta, "policies": pol}), idle)
        walks = [table.walk(n, (0.0, 0.0, 0.0), p) for n, p in trials]
        out[code] = [(w.stands, w.cost, w.arrive_time_s) for w in walks]
    return out


def _env(code: Path) -> dict:
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        filter(None, [str(code), os.environ.get("PYTHONPATH")])))


def _run(cmd: list[str], code: Path) -> str:
    """Run ``cmd`` with ``code`` first on the path; its stdout (its stderr if it fails)."""
    done = subprocess.run(cmd, env=_env(code), capture_output=True, text=True, cwd=code)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed with {code} first on the path:\n"
                           f"{done.stderr[-2000:]}")
    return done.stdout


def run_build(code: Path, out: Path) -> dict:
    """``mgbuild -q -o out`` with ``code`` first on the path: wall seconds, stage times."""
    t0 = time.perf_counter()
    stdout = _run([sys.executable, "-m", "motiongraph.cli.build", "-q", "-o", str(out)], code)
    wall = time.perf_counter() - t0
    line = next((ln for ln in stdout.splitlines() if ln.strip().startswith("time:")), None)
    if line is None:
        raise RuntimeError(f"no 'time:' line in mgbuild's summary:\n{stdout}")
    stages = {k: float(v) for k, v in re.findall(r"(\w+) ([0-9.]+) s", line)}
    return {"wall": wall, "stages": stages,
            "sha256": hashlib.sha256(out.read_bytes()).hexdigest()[:16]}


def run_solve(code: Path, graph: Path, solves: int, save_goto: Path) -> dict:
    stdout = _run([sys.executable, __file__, "--child-solve", str(graph), "--solves",
                   str(solves), "--save-goto", str(save_goto)], code)
    return json.loads(stdout.strip().splitlines()[-1])


def _cell(values: list[float]) -> str:
    return f"{min(values):.2f} / {statistics.median(values):.2f}"


def _ratio(base: list[float], this: list[float]) -> str:
    best, median = min(base) / min(this), statistics.median(base) / statistics.median(this)
    return f"{best:.2f}× / {median:.2f}×"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--code", type=Path, default=None,
                   help="the baseline checkout (a folder holding the motiongraph package)")
    p.add_argument("--reps", type=int, default=3, help="rounds of both cases (default 3)")
    p.add_argument("--solves", type=int, default=3,
                   help="solves per weight set in one child, best kept (default 3)")
    p.add_argument("--graph", type=Path, default=None,
                   help="another graph file to time the solve on (its policies are ignored)")
    p.add_argument("--goto-walks", type=int, default=200,
                   help="seeded starts whose go-to walks compare the checkouts' tables")
    p.add_argument("--child-solve", type=Path, default=None, help=argparse.SUPPRESS)
    p.add_argument("--save-goto", type=Path, default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child_solve is not None:
        print(json.dumps(child_solve(args.child_solve, args.solves, args.save_goto)))
        return 0
    codes = {"this": ROOT}
    if args.code is not None:
        codes["base"] = args.code.resolve()
    print(f"checkouts: {', '.join(f'{k} = {v}' for k, v in codes.items())}; "
          f"{args.reps} rounds; cores = {os.cpu_count()}; load average at start "
          f"{os.getloadavg()[0]:.2f}")
    builds: dict[str, list[dict]] = {k: [] for k in codes}
    solves: dict[str, dict[str, list[dict]]] = {k: {} for k in codes}
    with tempfile.TemporaryDirectory(prefix="mgbench_policy_build_") as tmp:
        default_graph = Path(tmp) / "default.bin"
        graphs = {"default": default_graph}
        if args.graph is not None:
            graphs[args.graph.name] = args.graph.resolve()
        for rnd in range(args.reps):
            for name, code in codes.items():
                out = Path(tmp) / f"{name}.bin"
                builds[name].append(run_build(code, out))
                if name == "this" and rnd == 0:
                    default_graph.write_bytes(out.read_bytes())
            for gname, gpath in graphs.items():
                for name, code in codes.items():
                    table = Path(tmp) / f"goto-{name}-{gname}.npy"
                    solves[name].setdefault(gname, []).append(
                        run_solve(code, gpath, args.solves, table))
        load_end = os.getloadavg()[0]
        walks = {gname: goto_walks(gpath, {k: Path(tmp) / f"goto-{k}-{gname}.npy"
                                           for k in codes}, args.goto_walks)
                 for gname, gpath in graphs.items()} if args.goto_walks > 0 else {}
    print("\n| measure (s, best / median of rounds) | " + " | ".join(codes)
          + (" | base / this |" if "base" in codes else " |"))
    print("|---|" + "---:|" * (len(codes) + ("base" in codes)))

    def row(label: str, per_code: dict[str, list[float]]) -> None:
        cells = [_cell(per_code[k]) for k in codes]
        if "base" in codes:
            cells.append(_ratio(per_code["base"], per_code["this"]))
        print(f"| {label} | " + " | ".join(cells) + " |")

    row("mgbuild end to end (wall, imports included)",
        {k: [b["wall"] for b in v] for k, v in builds.items()})
    for stage in builds["this"][0]["stages"]:
        row(f"  stage: {stage}", {k: [b["stages"].get(stage, float('nan')) for b in v]
                                  for k, v in builds.items()})
    for gname in graphs:
        first = solves["this"][gname][0]
        for wset in first["sets"]:
            for clock in ("wall", "cpu"):
                row(f"solve {wset}, {gname} graph ({first['nodes']} nodes, {first['edges']} "
                    f"edges), {clock}",
                    {k: [s["sets"][wset][clock] for s in v[gname]] for k, v in solves.items()})
    for k, v in builds.items():
        same = len({b["sha256"] for b in v}) == 1
        print(f"\n{k}: graph files of its rounds identical: {'yes' if same else 'NO'}")
    if "base" in codes:
        same_file = {b["sha256"] for v in builds.values() for b in v}
        print(f"\ngraph files from both checkouts identical: "
              f"{'yes' if len(same_file) == 1 else 'NO ' + str(sorted(same_file))}")
        for gname in graphs:
            digests = {(w, s["sets"][w]["digest"]) for v in solves.values() for s in v[gname]
                       for w in s["sets"]}
            for w in sorted({w for w, _ in digests}):
                same = len({d for x, d in digests if x == w}) == 1
                print(f"{w} tables on the {gname} graph identical across checkouts and "
                      f"rounds: {'yes' if same else 'NO'}")
    for gname, by_code in walks.items():
        if not by_code:
            continue
        print(f"\ngo-to walks on the {gname} graph ({args.goto_walks} seeded starts, targets "
              f"1–8 m; this checkout's runtime):")
        for k, w in by_code.items():
            ok = [x for x in w if x[0]]
            print(f"  {k}: {len(ok)} stand; mean cost {statistics.fmean(x[1] for x in ok):.4f}"
                  f" s, mean arrival {statistics.fmean(x[2] for x in ok):.4f} s")
        if "base" in by_code:
            pairs = [(b[1], t[1]) for b, t in zip(by_code["base"], by_code["this"],
                                                  strict=True) if b[0] and t[0]]
            ratio = sorted(t / b for b, t in pairs if b > 0)
            print(f"  this / base cost per start: p50 {statistics.median(ratio):.4f}, max "
                  f"{ratio[-1]:.3f}, min {ratio[0]:.3f}; dearer on "
                  f"{sum(r > 1 + 1e-6 for r in ratio)}, cheaper on "
                  f"{sum(r < 1 - 1e-6 for r in ratio)} of {len(ratio)}")
    target = min(b["wall"] for b in builds["this"])
    print(f"\nissue 13 target, mgbuild under 10 s (this checkout, best round): "
          f"{'met' if target < 10 else 'MISSED'} ({target:.2f} s); load average at end "
          f"{load_end:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
