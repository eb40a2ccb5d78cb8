"""The layout's rules: which folder may import which, and what the facade offers."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from tests.paths import ROOT

LIB = ROOT / "motiongraph"


def _imports(path) -> list[tuple[int, str, bool]]:
    """(line, imported module, run at import) for every import in a source file."""
    tree = ast.parse(path.read_text(), str(path))
    top = {id(n) for n in tree.body}  # run on import (a TYPE_CHECKING block never runs)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, id(node) in top) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module, id(node) in top))
    return out


def _offences(folder: str, forbidden: tuple[str, ...]) -> list[str]:
    bad = []
    for path in sorted((LIB / folder).rglob("*.py")):
        for line, mod, _ in _imports(path):
            if mod.startswith(forbidden):
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {mod}")
    return bad


@pytest.mark.parametrize("folder", ["core", "runtime"])
def test_core_and_runtime_never_import_the_build_side_or_the_mocap_readers(folder):
    assert _offences(folder, ("motiongraph.build", "motiongraph.mocap", "motiongraph.sim",
                              "motiongraph.cli")) == []


def test_core_imports_nothing_above_it():
    assert _offences("core", ("motiongraph.runtime", "motiongraph.scene")) == []


def test_scenes_are_core_level_so_the_runtime_may_use_them():
    assert _offences("scene", ("motiongraph.build", "motiongraph.runtime", "motiongraph.sim",
                               "motiongraph.mocap", "motiongraph.retarget",
                               "motiongraph.cli")) == []
    for path in sorted((LIB / "scene").rglob("*.py")):
        for line, mod, _ in _imports(path):
            if mod.split(".")[0] not in ("numpy", "scipy", "motiongraph", "__future__", "math",
                                         "json", "os", "stat", "sys", "dataclasses", "pathlib",
                                         "typing"):
                raise AssertionError(f"{path.relative_to(ROOT)}:{line} imports {mod}")


def test_mocap_and_build_never_import_the_runtime():
    assert _offences("mocap", ("motiongraph.runtime", "motiongraph.build", "motiongraph.sim")) \
        == []
    assert _offences("build", ("motiongraph.runtime", "motiongraph.sim", "motiongraph.cli")) == []


@pytest.mark.parametrize("folder", ["core", "mocap", "runtime"])
def test_retargeting_is_above_core_mocap_and_runtime(folder):
    assert _offences(folder, ("motiongraph.retarget",)) == []


def test_retargeting_needs_only_core_and_mocap():
    assert _offences("retarget", ("motiongraph.runtime", "motiongraph.build", "motiongraph.sim",
                                  "motiongraph.cli")) == []


def test_sim_drives_the_runtime_without_the_build_side():
    assert _offences("sim", ("motiongraph.build", "motiongraph.mocap", "motiongraph.cli")) == []


def test_the_library_never_imports_pygame_opengl_or_game():
    assert _offences(".", ("pygame", "OpenGL", "game")) == []


def test_the_library_imports_no_plotting_or_progress_bars_at_module_level():
    bad = []
    for path in sorted(LIB.rglob("*.py")):
        for line, mod, top in _imports(path):
            if top and mod.startswith(("matplotlib", "tqdm", "networkx", "dask")):
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {mod}")
    assert bad == []


def test_importing_the_controller_loads_no_reader_or_build_module():
    code = (
        "import sys\n"
        "import motiongraph.runtime.controller\n"
        "print(sorted(m for m in sys.modules if m.startswith(('motiongraph.mocap', "
        "'motiongraph.build', 'motiongraph.sim', 'motiongraph.cli', 'pygame', 'OpenGL'))))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=ROOT, check=True)
    assert proc.stdout.strip() == "[]"


def test_the_facade_offers_the_main_names_from_their_modules():
    import motiongraph
    from motiongraph.build.pipeline import build
    from motiongraph.runtime.controller import Controller
    from motiongraph.runtime.graph import MotionGraph

    assert motiongraph.Controller is Controller
    assert motiongraph.MotionGraph is MotionGraph
    assert motiongraph.build_graph is build
    assert set(motiongraph.__all__) <= set(dir(motiongraph))
    for name in motiongraph.__all__:
        assert getattr(motiongraph, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        motiongraph.nothing  # noqa: B018
