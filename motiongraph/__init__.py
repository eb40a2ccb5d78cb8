"""motiongraph: character control on motion graphs (Kovar, Gleicher and Pighin 2002).

The library's main names, from the folders that hold them::

    from motiongraph import (BuildParams, Command, Controller, MotionGraph, build_graph,
                             load_motion, read_manifest)

    motion = load_motion("16_15.amc")             # mocap: ASF/AMC or BVH in, Motion out
    build_graph(read_manifest("set.toml"), BuildParams(), "graph.bin")  # build: a graph file
    graph = MotionGraph.load("graph.bin")         # runtime: the loaded graph
    ctl = Controller(graph)
    pose = ctl.step(1 / 60, Command(keys=frozenset({"up"})))

The names are loaded on first use, so ``import motiongraph.runtime.controller`` (which imports
this package first) loads nothing of the build side or the mocap readers. Conventions (units,
axes, quaternion order) are in :mod:`motiongraph.core.conventions`.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: Public name -> the module that defines it (``module:name`` where the name differs:
#: ``build`` is also the name of the build package).
_EXPORTS = {
    "Skeleton": "motiongraph.core.skeleton",
    "Motion": "motiongraph.core.motion",
    "forward_kinematics": "motiongraph.core.fk",
    "resample": "motiongraph.core.resample",
    "MotionGraphError": "motiongraph.core.errors",
    "FormatError": "motiongraph.core.errors",
    "GraphFileError": "motiongraph.core.errors",
    "load_motion": "motiongraph.mocap.load",
    "save_motion": "motiongraph.mocap.save",
    "ClipSpec": "motiongraph.build.manifest",
    "read_manifest": "motiongraph.build.manifest",
    "BuildParams": "motiongraph.build.pipeline",
    "build_graph": "motiongraph.build.pipeline:build",
    "MotionGraph": "motiongraph.runtime.graph",
    "Controller": "motiongraph.runtime.controller",
    "ControllerParams": "motiongraph.runtime.controller",
    "Command": "motiongraph.runtime.controller",
    "Pose": "motiongraph.runtime.controller",
    "Script": "motiongraph.sim.script",
    "load_script": "motiongraph.sim.script",
    "run_script": "motiongraph.sim.headless",
    "follow_path": "motiongraph.sim.pathfollow",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'motiongraph' has no attribute {name!r}")
    module, _, attr = module.partition(":")
    value = getattr(importlib.import_module(module), attr or name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(__all__)

