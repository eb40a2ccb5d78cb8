"""Benchmark rooms: building a room's maps, look-ups, the heuristic per click, frames drawn.

1. Build: the 5 cm distance field, the free regions and the 10 cm heuristic grid of the room
   (``FloorMap``), median of several builds.
2. Look-ups per second over a million random floor points: the grid field (bilinear), the exact
   signed distance, and ``collides``.
3. The heuristic per click: one ``path_distance(target)`` (a Dijkstra over the heuristic grid)
   for random free targets, in ms (p50, p95, max).
4. Frames: the animated walker of ``bench_render.py`` drawn with and without the room in the
   same child process, in interleaved blocks (so that other programs' load falls on both
   alike), offscreen (EGL) and in an Xvfb window; wall-clock fps and process CPU ms per frame
   (which barely changes with other programs' load), and their ratio.

Usage::

    python benchmarks/bench_scene.py                       # the default room, both backends
    python benchmarks/bench_scene.py --scene tests/data/scenes/corridor.json --backend none
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def time_build(room, repeats: int = 5) -> dict:
    """Median seconds of each part of a FloorMap build."""
    from scipy import ndimage

    from motiongraph.scene.field import DistanceField
    from motiongraph.scene.floormap import FloorMap
    from motiongraph.scene.pathdistance import GridGraph
    from motiongraph.scene.shapes import pack

    parts: dict[str, list[float]] = {"field_5cm": [], "regions": [], "heuristic_grid": [],
                                     "floor_map": []}
    for _ in range(repeats):
        t0 = time.perf_counter()
        field = DistanceField(pack(room))
        t1 = time.perf_counter()
        ndimage.label(field.values >= 0.3)
        t2 = time.perf_counter()
        GridGraph(DistanceField(field.shapes, 0.1, 0.1), 0.3)
        t3 = time.perf_counter()
        FloorMap(room)
        t4 = time.perf_counter()
        for key, dt in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            parts[key].append(dt)
    out = {k: statistics.median(v) * 1e3 for k, v in parts.items()}
    out["nodes"] = int(field.values.size)
    return out


def time_lookups(floor, n: int = 1_000_000, seed: int = 0) -> dict:
    """Points per second (best of 3) of the grid field, the exact distance and collides."""
    xmin, zmin, xmax, zmax = floor.room.bounds
    pts = np.random.default_rng(seed).uniform([xmin, zmin], [xmax, zmax], (n, 2))
    out = {}
    for name, fn in (("grid_field", floor.distance), ("exact", floor.clearance),
                     ("collides", floor.collides)):
        best = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            fn(pts)
            best = min(best, time.perf_counter() - t0)
        out[name] = n / best
    err = np.abs(floor.distance(pts[:200_000]) - floor.clearance(pts[:200_000]))
    out["grid_max_error_m"] = float(err.max())
    return out


def time_clicks(floor, clicks: int, seed: int = 1) -> dict:
    """ms of one path_distance per random free target, and of 10,000 look-ups in it."""
    xmin, zmin, xmax, zmax = floor.room.bounds
    rng = np.random.default_rng(seed)
    cand = rng.uniform([xmin, zmin], [xmax, zmax], (clicks * 20, 2))
    targets = cand[floor.clearance(cand) >= floor.radius][:clicks]
    probe = rng.uniform([xmin, zmin], [xmax, zmax], (10_000, 2))
    build, look = [], []
    for t in targets:
        t0 = time.perf_counter()
        pd = floor.path_distance(t)
        t1 = time.perf_counter()
        pd(probe)
        t2 = time.perf_counter()
        build.append((t1 - t0) * 1e3)
        look.append((t2 - t1) * 1e3)
    b = np.array(build)
    return {"clicks": len(b), "p50_ms": float(np.percentile(b, 50)),
            "p95_ms": float(np.percentile(b, 95)), "max_ms": float(b.max()),
            "lookups_10k_ms": float(np.median(look))}


def run_child(scene: str, frames: int, size: tuple[int, int], offscreen: bool,
              block: int = 60, warmup: int = 30) -> dict:
    """Frames with and without the room, alternating blocks; statistics for each."""
    from game.window import Window, configure_platform

    configure_platform(offscreen)
    from bench_render import PARENTS, RADII, circle_points, walking_pose

    from game.render.camera import FollowCamera
    from game.render.glsl import gl
    from game.render.hud import Hud
    from game.render.renderer import Renderer, Scene
    from game.render.room import room_drawing
    from motiongraph.scene import load_scene

    drawing = room_drawing(load_scene(scene))
    win = Window(size=size, title="bench_scene", offscreen=offscreen, resizable=False)
    renderer = Renderer()
    renderer.init_gl()
    renderer.resize(*win.size)
    hud = Hud()
    hud.init_gl()
    cam = FollowCamera()
    dt = 1.0 / 60.0
    pose, heading = walking_pose(0.0)
    cam.snap(pose[0], heading)
    trail = np.repeat(pose[:1], 240, axis=0)
    g = gl()
    wall = {True: [], False: []}
    cpu = {True: 0.0, False: 0.0}
    total = 2 * frames + warmup
    for i in range(total):
        with_room = ((i - warmup) // block) % 2 == 0 if i >= warmup else True
        if i < warmup or i % block == 0 or (i == warmup):
            renderer.set_room(drawing if with_room else None)
        c0, t0 = time.process_time(), time.perf_counter()
        t = i * dt
        pose, heading = walking_pose(t)
        win.poll_events()
        trail = np.concatenate([trail[1:], pose[:1]])
        cam.update(dt, pose[0], heading)
        a = 1.3 * t / 4.0
        renderer.render(cam, Scene(positions=pose, parents=PARENTS, bone_radius=0.05,
                                   bone_radii=RADII, joint_radius=0.045, trail=trail,
                                   path=circle_points(a, a + 1.2), time=t))
        hud.set_lines([f"frame {i}", f"room {'on' if with_room else 'off'}"])
        hud.draw(*win.size)
        win.swap()
        g.glFinish()
        if i >= warmup:
            wall[with_room].append(time.perf_counter() - t0)
            cpu[with_room] += time.process_time() - c0
    info = dict(renderer.gl_info)
    win.close()
    out = {"renderer": info["renderer"], "samples": int(info["samples"])}
    for key, name in ((True, "room"), (False, "plain")):
        ft = np.array(wall[key]) * 1e3
        out[name] = {"frames": len(ft), "mean_fps": 1e3 / ft.mean(),
                     "p50_ms": float(np.percentile(ft, 50)),
                     "p99_ms": float(np.percentile(ft, 99)),
                     "cpu_ms": cpu[key] / max(1, len(ft)) * 1e3}
    return out


def run_backend(backend: str, args: argparse.Namespace) -> dict:
    """One backend's frames in a child process (PyOpenGL fixes its platform at import)."""
    from bench_render import start_xvfb

    env = dict(os.environ, SDL_AUDIODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1")
    xvfb = None
    if backend == "egl":
        env.update(SDL_VIDEODRIVER="offscreen", PYOPENGL_PLATFORM="egl")
        env.pop("DISPLAY", None)
    else:
        for k in ("SDL_VIDEODRIVER", "PYOPENGL_PLATFORM", "SDL_VIDEO_X11_FORCE_EGL"):
            env.pop(k, None)
        xvfb, env["DISPLAY"] = start_xvfb(args.size)
    cmd = [sys.executable, __file__, "--child", backend, "--scene", args.scene,
           "--frames", str(args.frames), "--size", f"{args.size[0]}x{args.size[1]}"]
    try:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1200)
    finally:
        if xvfb is not None:
            xvfb.terminate()
            xvfb.wait(timeout=10)
    if out.returncode != 0:
        raise RuntimeError(f"{backend} run failed: {out.stderr.strip()[-800:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def build_parser() -> argparse.ArgumentParser:
    """Command-line parser."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="default", help="scene file, or default (the bundled "
                                                        "room)")
    ap.add_argument("--frames", type=int, default=600, help="timed frames with the room, and "
                                                            "as many without, per backend")
    ap.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT (default 1280x720)")
    ap.add_argument("--backend", choices=("egl", "xvfb", "both", "none"), default="both")
    ap.add_argument("--clicks", type=int, default=100, help="random targets for the heuristic")
    ap.add_argument("--child", choices=("egl", "xvfb"), help=argparse.SUPPRESS)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print markdown tables."""
    from motiongraph.cli.common import window_size
    from motiongraph.scene import FloorMap, load_scene

    args = build_parser().parse_args(argv)
    args.size = window_size(args.size)
    if args.child:
        print(json.dumps(run_child(args.scene, args.frames, args.size, args.child == "egl")))
        return 0
    room = load_scene(args.scene)
    floor = FloorMap(room)
    load0 = os.getloadavg()[0]
    b = time_build(room)
    print(f"room: {args.scene} ({room.size[0]:g} x {room.size[1]:g} m, {len(room.obstacles)} "
          f"obstacles, {b['nodes']} field nodes); load {load0:.1f}\n")
    print("| build part | ms (median of 5) |\n| --- | --- |")
    for k in ("field_5cm", "regions", "heuristic_grid", "floor_map"):
        print(f"| {k.replace('_', ' ')} | {b[k]:.1f} |")
    lk = time_lookups(floor)
    print("\n| look-up | points per second |\n| --- | --- |")
    for k in ("grid_field", "exact", "collides"):
        print(f"| {k.replace('_', ' ')} | {lk[k]:,.0f} |")
    print(f"\ngrid field max error against exact: {lk['grid_max_error_m'] * 100:.2f} cm "
          f"(half a cell diagonal: {math.sqrt(0.5) * 5:.2f} cm)")
    c = time_clicks(floor, args.clicks)
    print(f"\nheuristic per click ({c['clicks']} random free targets): p50 {c['p50_ms']:.1f} ms, "
          f"p95 {c['p95_ms']:.1f} ms, max {c['max_ms']:.1f} ms; 10,000 look-ups in it "
          f"{c['lookups_10k_ms']:.2f} ms")
    backends = {"both": ["egl", "xvfb"], "none": []}.get(args.backend, [args.backend])
    if "xvfb" in backends and shutil.which("Xvfb") is None:
        print("Xvfb not found: skipping the Xvfb run", file=sys.stderr)
        backends.remove("xvfb")
    if backends:
        w, h = args.size
        print(f"\n| backend ({w}x{h}) | room | frames | mean fps | p50 ms | p99 ms | "
              "CPU ms/frame | load before/after |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for be in backends:
        l0 = os.getloadavg()[0]
        s = run_backend(be, args)
        l1 = os.getloadavg()[0]
        name = "offscreen EGL" if be == "egl" else "Xvfb window (GLX)"
        for key in ("plain", "room"):
            r = s[key]
            print(f"| {name} | {'drawn' if key == 'room' else 'none'} | {r['frames']} | "
                  f"{r['mean_fps']:.0f} | {r['p50_ms']:.2f} | {r['p99_ms']:.2f} | "
                  f"{r['cpu_ms']:.2f} | {l0:.1f}/{l1:.1f} |")
        print(f"| {name} | ratio room/none | | {s['room']['mean_fps'] / s['plain']['mean_fps']:.2f}"
              f" | | | {s['room']['cpu_ms'] / s['plain']['cpu_ms']:.2f} | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
