"""mgplay's frame rate over a scripted 60 s run at 1280×720, offscreen (EGL) and in a real
window under Xvfb: mean fps and p50/p99 frame time, against the target of ≥ 60 fps with
p99 ≤ 20 ms on llvmpipe. The script walks, turns, runs and clicks, so the controller,
search and planning all run as in play. Usage: ``python benchmarks/bench_play.py [graph]``
(default: the bundled default graph).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

SCRIPT = {"duration": 60.0, "camera_heading": 0.0, "events": [
    {"t": 0.0, "key": "up", "down": True}, {"t": 8.0, "key": "left", "down": True},
    {"t": 11.0, "key": "left", "down": False}, {"t": 15.0, "key": "shift", "down": True},
    {"t": 25.0, "key": "shift", "down": False}, {"t": 25.0, "key": "up", "down": False},
    {"t": 26.0, "click": [4.0, 12.0]}, {"t": 40.0, "key": "right", "down": True},
    {"t": 45.0, "key": "right", "down": False}, {"t": 46.0, "key": "space", "down": True},
    {"t": 46.2, "key": "space", "down": False}]}


def run(graph: str, env: dict, tmp: Path, tag: str) -> dict:
    script = tmp / "bench.json"
    script.write_text(json.dumps(SCRIPT))
    stats = tmp / f"stats_{tag}.json"
    args = [sys.executable, "-m", "game.play.main", graph, "--script", str(script), "--stats",
            str(stats)]
    if tag == "offscreen":
        args.append("--offscreen")
    subprocess.run(args, env=env, check=True, timeout=600)
    return json.loads(stats.read_text())


def main() -> int:
    if len(sys.argv) > 1:
        graph = sys.argv[1]
    else:  # the default graph, built into the project's cache folder on first use
        from motiongraph.cli.policies import default_graph_with_policies as default_graph

        graph = str(default_graph())
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        env = dict(os.environ, SDL_VIDEODRIVER="offscreen", PYOPENGL_PLATFORM="egl",
                   SDL_AUDIODRIVER="dummy")
        env.pop("DISPLAY", None)
        rows.append(("offscreen EGL", run(graph, env, tmp, "offscreen")))
        if shutil.which("Xvfb"):
            r, w = os.pipe()
            x = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x720x24",
                                  "-nolisten", "tcp"], pass_fds=(w,),
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            os.close(w)
            display = ":" + os.fdopen(r).readline().strip()
            try:
                env = dict(os.environ, DISPLAY=display, SDL_AUDIODRIVER="dummy")
                for k in ("SDL_VIDEODRIVER", "PYOPENGL_PLATFORM"):
                    env.pop(k, None)
                rows.append(("Xvfb window", run(graph, env, tmp, "xvfb")))
            finally:
                x.send_signal(signal.SIGTERM)
                x.wait()
    print("| mode | frames | mean fps | p50 ms | p99 ms | max ms (at s) "
          "| verdict (≥ 60 fps, p99 ≤ 20 ms) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, s in rows:
        ok = s["fps_mean"] >= 60 and s["frame_ms_p99"] <= 20
        print(f"| {name} | {s['frames']} | {s['fps_mean']:.1f} | {s['frame_ms_p50']:.1f} | "
              f"{s['frame_ms_p99']:.1f} | {s['frame_ms_max']:.1f} ({s['frame_max_at_s']:.1f}) "
              f"| {'met' if ok else 'MISSED'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
