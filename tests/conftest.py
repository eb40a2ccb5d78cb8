"""Shared test fixtures."""


import os as _os
import shutil as _shutil
import signal as _signal
import subprocess as _subprocess
import sys as _sys
from pathlib import Path as _Path

import pytest as _pytest

# -- the bundled graph, built once per test session ------------------------------------------

@_pytest.fixture(scope="session")
def default_graph_path(tmp_path_factory):
    """The bundled set built with mgbuild's defaults (30 Hz), once per session."""
    out = tmp_path_factory.mktemp("graph") / "graph.bin"
    r = _subprocess.run([_sys.executable, "-m", "motiongraph.cli.build", "-q", "-o", str(out)],
                        capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out


@_pytest.fixture(scope="session")
def goto_graph_path(tmp_path_factory):
    """The bundled set built with ``mgbuild --goto-policy`` (the go-to policy baked too)."""
    out = tmp_path_factory.mktemp("goto_graph") / "graph.bin"
    r = _subprocess.run([_sys.executable, "-m", "motiongraph.cli.build", "-q", "--goto-policy",
                         "-o", str(out)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return out


@_pytest.fixture(scope="session")
def goto_graph(goto_graph_path):
    """The bundled graph with the go-to policy, loaded."""
    from motiongraph.runtime.graph import MotionGraph

    return MotionGraph.load(goto_graph_path)


@_pytest.fixture(scope="session")
def default_graph(default_graph_path):
    """The bundled graph, loaded."""
    from motiongraph.runtime.graph import MotionGraph

    return MotionGraph.load(default_graph_path)


@_pytest.fixture(scope="session")
def bare_graph(default_graph):
    """The bundled graph without the steering policies mgbuild bakes by default."""
    from motiongraph.runtime.graph import MotionGraph

    meta = {k: v for k, v in default_graph.meta.items() if k != "policies"}
    arrays = {k: v for k, v in default_graph.arrays.items() if not k.startswith("policy_")}
    return MotionGraph.from_arrays(arrays, meta)


# -- bundled mocap files, read once per session ----------------------------------------------
#: The repository's bundled mocap (16.asf, 58 AMC at 120 Hz, one BVH of take 16_15).
MOCAP_DIR = _Path(__file__).parent.parent / "assets" / "mocap"
CMU_DIR = MOCAP_DIR / "cmu16"
CMU_ASF = CMU_DIR / "16.asf"
BVH_16_15 = MOCAP_DIR / "bvh" / "16_15.bvh"


@_pytest.fixture(scope="session")
def cmu_asf():
    """The parsed CMU subject-16 skeleton file."""
    from motiongraph.mocap.asf import read_asf

    return read_asf(CMU_ASF)


@_pytest.fixture(scope="session")
def amc_16_15(cmu_asf):
    """Take 16_15 (walk, 471 frames at 120 Hz) from its AMC file."""
    from motiongraph.mocap.amc import read_amc

    return read_amc(CMU_DIR / "16_15.amc", cmu_asf)


@_pytest.fixture(scope="session")
def bvh_16_15():
    """Take 16_15 from the MotionBuilder BVH conversion (cm, 120 Hz)."""
    from motiongraph.mocap.bvh import read_bvh

    return read_bvh(BVH_16_15)


# -- a virtual X server for the real-window tests ------------------------------------------
#: Tools the real-window tests drive the game with.
X_TOOLS = ("Xvfb", "xdotool", "import")


@_pytest.fixture(scope="session")
def xvfb():
    """An Xvfb server on a free display (-displayfd), stopped by its PID. Missing tools skip
    the window tests on a developer's machine and fail them under CI (see .ci/run)."""
    missing = [t for t in X_TOOLS if _shutil.which(t) is None]
    if missing:
        if _os.environ.get("CI"):
            _pytest.fail(f"CI must install {', '.join(missing)} (see .ci/run)")
        _pytest.skip(f"needs {', '.join(missing)}")
    r, w = _os.pipe()
    proc = _subprocess.Popen(
        ["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x720x24", "-nolisten", "tcp"],
        pass_fds=(w,), stdout=_subprocess.DEVNULL, stderr=_subprocess.DEVNULL,
    )
    _os.close(w)
    with _os.fdopen(r) as f:
        display = ":" + f.readline().strip()
    yield display
    proc.send_signal(_signal.SIGTERM)
    proc.wait(timeout=10)
