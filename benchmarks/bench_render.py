"""Benchmark the game renderer: N frames of an animated synthetic walker, offscreen and in Xvfb.

Each backend runs in its own child process, because PyOpenGL fixes its platform (EGL or GLX)
at first import. The offscreen run uses SDL's offscreen driver with EGL; the Xvfb run starts
``Xvfb -displayfd`` on a free display number, opens a real window there and stops the server by
its PID afterwards. Each frame does the full game work: pose, camera update, scene render, a
HUD text change (so the texture re-uploads every frame) and the buffer swap. ``glFinish`` after
the swap makes the time include llvmpipe's rasterisation rather than just queueing it.

Usage::

    python benchmarks/bench_render.py --frames 600
    python benchmarks/bench_render.py --backend egl --screenshot out/walk.png
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
log = logging.getLogger(__name__)

# A 31-joint CMU-like stick human, 1.73 m tall. (name, parent). Offsets are built in
# walking_pose, which is analytic (no FK module needed).
JOINTS = (
    ("hips", -1), ("lhip", 0), ("lknee", 1), ("lankle", 2), ("ltoe", 3), ("ltoe_end", 4),
    ("rhip", 0), ("rknee", 6), ("rankle", 7), ("rtoe", 8), ("rtoe_end", 9),
    ("lowerback", 0), ("upperback", 11), ("thorax", 12), ("lowerneck", 13), ("upperneck", 14),
    ("head", 15), ("head_end", 16),
    ("lclavicle", 13), ("lshoulder", 18), ("lelbow", 19), ("lwrist", 20), ("lhand", 21),
    ("lhand_end", 22),
    ("rclavicle", 13), ("rshoulder", 24), ("relbow", 25), ("rwrist", 26), ("rhand", 27),
    ("rhand_end", 28), ("lthumb", 21),
)
PARENTS = np.array([p for _, p in JOINTS])
#: Bone radius per joint (the bone ending there), metres: a chunky game-style figure.
RADII = np.array([
    0.07, 0.07, 0.065, 0.05, 0.04, 0.03,
    0.07, 0.065, 0.05, 0.04, 0.03,
    0.09, 0.10, 0.11, 0.05, 0.045, 0.05, 0.10,
    0.05, 0.05, 0.045, 0.04, 0.035, 0.03,
    0.05, 0.05, 0.045, 0.04, 0.035, 0.03, 0.02,
])


def walking_pose(t: float, radius: float = 4.0, speed: float = 1.3,
                 cycle: float = 1.08) -> tuple[np.ndarray, float]:
    """Pose of a stick human walking a circle at time ``t``.

    Parameters
    ----------
    t : float
        Seconds.
    radius : float
        Radius of the circle walked, metres; it starts at the origin heading +Z.
    speed : float
        Walking speed, metres per second.
    cycle : float
        Gait cycle (two steps), seconds.

    Returns
    -------
    positions : (31, 3) float64
        World joint positions, metres, the lowest foot joint on the floor.
    heading : float
        Facing, radians (0 = +Z).
    """
    phi = 2.0 * math.pi * t / cycle
    local = np.zeros((len(JOINTS), 3))

    def leg(side: float, phase: float, first: int) -> None:
        thigh = 0.42 * math.sin(phase)
        knee = 0.08 + 0.7 * max(0.0, math.cos(phase)) ** 1.5  # flexes in swing
        hip = np.array([0.09 * side, -0.06, 0.0])
        knee_p = hip + 0.42 * np.array([0.0, -math.cos(thigh), math.sin(thigh)])
        shin = thigh - knee
        ankle = knee_p + 0.42 * np.array([0.0, -math.cos(shin), math.sin(shin)])
        toe = ankle + np.array([0.0, -0.06, 0.12])
        local[first:first + 5] = (hip, knee_p, ankle, toe, toe + np.array([0.0, 0.0, 0.05]))

    def arm(side: float, phase: float, first: int) -> None:
        swing = -0.3 * math.sin(phase)
        elbow_flex = 0.25 + 0.15 * (1.0 + math.sin(phase)) * 0.5
        clav = local[13]
        shoulder = clav + np.array([0.17 * side, 0.04, 0.0])
        elbow = shoulder + 0.28 * np.array([0.0, -math.cos(swing), math.sin(swing)])
        fa = swing + elbow_flex
        wrist = elbow + 0.26 * np.array([0.0, -math.cos(fa), math.sin(fa)])
        hand = wrist + 0.08 * np.array([0.0, -math.cos(fa), math.sin(fa)])
        local[first:first + 6] = (clav, shoulder, elbow, wrist, hand,
                                  hand + 0.05 * np.array([0.0, -math.cos(fa), math.sin(fa)]))

    leg(+1.0, phi, 1)
    leg(-1.0, phi + math.pi, 6)
    lean = 0.05
    spine = np.cumsum([[0, 0.10, 0.01], [0, 0.15, lean * 0.15], [0, 0.15, lean * 0.15],
                       [0, 0.10, 0.01], [0, 0.06, 0.0], [0, 0.10, 0.01], [0, 0.13, 0.0]], axis=0)
    local[11:18] = spine
    arm(+1.0, phi, 18)  # left arm swings with the right leg: opposite phase to the left leg
    arm(-1.0, phi + math.pi, 24)
    local[30] = local[21] + np.array([0.02, -0.04, 0.03])
    local[:, 1] -= local[[3, 4, 5, 8, 9, 10], 1].min()  # plant the lowest foot joint at y = 0
    a = speed * t / radius
    heading = a
    c, s = math.cos(heading), math.sin(heading)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # +Z -> (sin h, 0, cos h)
    root_xz = np.array([radius * (1.0 - math.cos(a)), 0.0, radius * math.sin(a)])
    return local @ rot.T + root_xz, heading


def circle_points(a0: float, a1: float, radius: float = 4.0, n: int = 24) -> np.ndarray:
    """(n, 3) points on the walked circle between angles a0 and a1 (radians), metres."""
    a = np.linspace(a0, a1, n)
    return np.stack([radius * (1.0 - np.cos(a)), np.zeros(n), radius * np.sin(a)], axis=-1)


def run_child(frames: int, size: tuple[int, int], offscreen: bool, screenshot: str | None,
              shot_frame: int, samples: int | str, warmup: int = 30) -> dict:
    """Render ``frames`` frames in this process and return timing statistics."""
    sys.path.insert(0, str(ROOT))
    from game.window import Window, configure_platform

    configure_platform(offscreen)
    from game.render.camera import FollowCamera
    from game.render.glsl import gl
    from game.render.hud import Hud
    from game.render.renderer import Renderer, Scene

    win = Window(size=size, title="bench_render", offscreen=offscreen, resizable=False,
                 samples=samples)
    renderer = Renderer()
    renderer.init_gl()
    renderer.resize(*win.size)
    hud = Hud()
    hud.init_gl()
    hud.set_help([("arrows", "steer"), ("h", "help")])
    cam = FollowCamera()
    dt = 1.0 / 60.0
    pose, heading = walking_pose(0.0)
    cam.snap(pose[0], heading)
    trail = np.repeat(pose[:1], 240, axis=0)
    g = gl()
    times = []
    last = 0.0
    cpu0 = 0.0
    for i in range(frames + warmup):
        if i == warmup:
            cpu0 = time.process_time()
        t0 = time.perf_counter()
        t = i * dt
        pose, heading = walking_pose(t)
        win.poll_events()
        trail = np.concatenate([trail[1:], pose[:1]])
        cam.update(dt, pose[0], heading)
        a = 1.3 * t / 4.0
        scene = Scene(positions=pose, parents=PARENTS, bone_radius=0.05, bone_radii=RADII,
                      joint_radius=0.045, trail=trail, path=circle_points(a, a + 1.2),
                      target=tuple(circle_points(a + 1.2, a + 1.2, n=1)[0, [0, 2]]), time=t,
                      in_transition=(i // 90) % 4 == 3)
        renderer.render(cam, scene)
        hud.set_lines([f"frame {i}", f"t = {t:6.2f} s", f"last frame {last * 1e3:5.2f} ms",
                       f"heading {math.degrees(heading) % 360:5.1f} deg"])
        hud.draw(*win.size)
        if screenshot and i == shot_frame:
            win.save_screenshot(screenshot)
        win.swap()
        g.glFinish()
        last = time.perf_counter() - t0
        if i >= warmup:
            times.append(last)
    # Process CPU time covers the main thread and llvmpipe's rasteriser threads: the work per
    # frame, which (unlike wall time) barely changes when other programs compete for the CPU.
    cpu_ms = (time.process_time() - cpu0) / max(1, frames) * 1e3
    info = dict(renderer.gl_info)
    win.close()
    ft = np.array(times) * 1e3
    return {"frames": len(ft), "mean_fps": 1e3 / ft.mean(), "p50_ms": float(np.percentile(ft, 50)),
            "p99_ms": float(np.percentile(ft, 99)), "max_ms": float(ft.max()), "cpu_ms": cpu_ms,
            "samples": int(info["samples"]), "renderer": info["renderer"]}


def start_xvfb(size: tuple[int, int]) -> tuple[subprocess.Popen, str]:
    """Start Xvfb on a free display (``-displayfd``); return the process and ``:N``."""
    r, w = os.pipe()
    proc = subprocess.Popen(
        ["Xvfb", "-displayfd", str(w), "-screen", "0", f"{size[0]}x{size[1]}x24",
         "-nolisten", "tcp"], pass_fds=(w,), stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        number = f.readline().strip()
    if not number:
        proc.kill()
        raise RuntimeError("Xvfb did not report a display number")
    return proc, f":{number}"


def run_backend(backend: str, args: argparse.Namespace) -> dict:
    """Run one backend in a child process; returns its statistics."""
    env = dict(os.environ)
    env.setdefault("SDL_AUDIODRIVER", "dummy")
    env["PYGAME_HIDE_SUPPORT_PROMPT"] = "1"
    xvfb = None
    if backend == "egl":
        env["SDL_VIDEODRIVER"] = "offscreen"
        env["PYOPENGL_PLATFORM"] = "egl"
    else:
        for k in ("SDL_VIDEODRIVER", "PYOPENGL_PLATFORM", "SDL_VIDEO_X11_FORCE_EGL"):
            env.pop(k, None)
        xvfb, display = start_xvfb(args.size)
        env["DISPLAY"] = display
    cmd = [sys.executable, __file__, "--child", backend, "--frames", str(args.frames),
           "--size", f"{args.size[0]}x{args.size[1]}", "--samples", str(args.samples),
           "--screenshot-frame", str(args.screenshot_frame)]
    if args.screenshot:
        stem = Path(args.screenshot)
        cmd += ["--screenshot", str(stem.with_name(f"{stem.stem}_{backend}{stem.suffix}"))]
    try:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    finally:
        if xvfb is not None:
            xvfb.terminate()
            xvfb.wait(timeout=10)
    if out.returncode != 0:
        raise RuntimeError(f"{backend} run failed: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def build_parser() -> argparse.ArgumentParser:
    """Command-line parser."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=600, help="timed frames per backend")
    ap.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT (default 1280x720)")
    ap.add_argument("--backend", choices=("egl", "xvfb", "both"), default="both")
    ap.add_argument("--samples", type=lambda s: s if s == "auto" else int(s), default="auto",
                    help="MSAA samples to request, or 'auto' (the Window default: none on "
                         "CPU rasterisers such as llvmpipe)")
    ap.add_argument("--screenshot", help="save one frame per backend (suffixed _egl/_xvfb)")
    ap.add_argument("--screenshot-frame", type=int, default=150)
    ap.add_argument("--child", choices=("egl", "xvfb"), help=argparse.SUPPRESS)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a markdown table."""
    sys.path.insert(0, str(ROOT))
    from motiongraph.cli.common import window_size
    from motiongraph.core.errors import MotionGraphError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.size = window_size(args.size)
    except MotionGraphError as exc:
        parser.error(str(exc))
    if args.child:
        stats = run_child(args.frames, args.size, args.child == "egl", args.screenshot,
                          args.screenshot_frame, args.samples)
        print(json.dumps(stats))
        return 0
    backends = ["egl", "xvfb"] if args.backend == "both" else [args.backend]
    if "xvfb" in backends and shutil.which("Xvfb") is None:
        print("Xvfb not found: skipping the Xvfb run", file=sys.stderr)
        backends.remove("xvfb")
    rows = []
    for b in backends:
        load = os.getloadavg()[0]
        s = run_backend(b, args)
        rows.append((b, s, load, os.getloadavg()[0]))
    w, h = args.size
    print("| backend | size | MSAA | frames | mean fps | p50 ms | p99 ms | max ms "
          "| CPU ms/frame | load before/after |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for b, s, load0, load1 in rows:
        name = "offscreen EGL" if b == "egl" else "Xvfb window (GLX)"
        print(f"| {name} | {w}x{h} | {s['samples']}x | {s['frames']} | {s['mean_fps']:.0f} | "
              f"{s['p50_ms']:.2f} | {s['p99_ms']:.2f} | {s['max_ms']:.2f} | {s['cpu_ms']:.2f} | "
              f"{load0:.1f}/{load1:.1f} |")
    if rows:
        print(f"\nrenderer: {rows[0][1]['renderer']}, {os.cpu_count()} CPUs; load = 1-min load "
              "average (other programs competing for the CPU inflate wall times)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
