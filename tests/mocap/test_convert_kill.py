"""mgconvert killed (SIGKILL) at random moments never leaves an AMC without its ASF."""

from __future__ import annotations

import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.paths import ROOT

BVH = ROOT / "assets" / "mocap" / "bvh" / "16_15.bvh"


def convert(out: Path, *options: str) -> subprocess.Popen:
    """mgconvert of the bundled BVH take to ``out`` (an .amc, so with its .asf), started."""
    return subprocess.Popen([sys.executable, "-m", "motiongraph.cli.convert", str(BVH), "-o",
                             str(out), *options], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def state(path: Path, old: bytes, new: bytes) -> str:
    """'missing', 'old', 'new' or 'other' (a partial or foreign file under the name)."""
    if not path.exists():
        return "missing"
    data = path.read_bytes()
    return "old" if data == old else "new" if data == new else "other"


def test_a_killed_mgconvert_never_leaves_a_new_amc_beside_an_old_or_missing_asf(tmp_path):
    ref, stale = tmp_path / "ref", tmp_path / "stale"
    ref.mkdir()
    stale.mkdir()
    start = time.monotonic()
    assert convert(ref / "walk.amc").wait(timeout=120) == 0
    seconds = time.monotonic() - start
    # the old pair: the same take at another rate and scale (other bytes in both files)
    assert convert(stale / "walk.amc", "--fps", "30", "--scale", "0.5").wait(timeout=120) == 0
    new = {s: (ref / f"walk{s}").read_bytes() for s in (".asf", ".amc")}
    old = {s: (stale / f"walk{s}").read_bytes() for s in (".asf", ".amc")}
    assert all(new[s] != old[s] for s in new)
    rng = random.Random(12)
    seen = set()
    for run in range(6):
        out = tmp_path / f"run{run}"
        out.mkdir()
        if run % 2:  # odd runs replace an old pair, even ones write into an empty folder
            for s in (".asf", ".amc"):
                shutil.copy(stale / f"walk{s}", out / f"walk{s}")
        proc = convert(out / "walk.amc")
        time.sleep(rng.uniform(0.3, 1.05) * seconds)
        proc.send_signal(signal.SIGKILL)
        code = proc.wait(timeout=60)
        asf = state(out / "walk.asf", old[".asf"], new[".asf"])
        amc = state(out / "walk.amc", old[".amc"], new[".amc"])
        seen.add((code == -signal.SIGKILL, asf, amc))
        assert "other" not in (asf, amc), f"run {run}: a partial file under a target name"
        if amc == "new":
            assert asf == "new", f"run {run}: a new AMC beside a {asf} ASF"
        if run % 2 == 0:
            assert amc == "missing" or asf == "new", f"run {run}: an AMC without its ASF"
    # most kills land while the files are written (the renames take microseconds); the
    # order of the renames themselves is tested in tests/core/test_atomic.py
    assert any(killed for killed, _, _ in seen), "no run was killed"


KILL_AFTER_FIRST_RENAME = """
import os, signal, sys
from motiongraph.core import atomic
from motiongraph.cli.convert import main

real = os.replace
def replace(src, dst):
    real(src, dst)
    os.kill(os.getpid(), signal.SIGKILL)  # killed right after the first rename
atomic.os.replace = replace
sys.exit(main(sys.argv[1:]))
"""


def test_a_kill_between_the_two_renames_leaves_the_new_asf_beside_the_old_amc(tmp_path):
    old_asf, old_amc = b"old skeleton\n", b"old motion\n"
    (tmp_path / "walk.asf").write_bytes(old_asf)
    (tmp_path / "walk.amc").write_bytes(old_amc)
    proc = subprocess.run([sys.executable, "-c", KILL_AFTER_FIRST_RENAME, str(BVH), "-o",
                           str(tmp_path / "walk.amc")], capture_output=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL
    assert (tmp_path / "walk.asf").read_bytes().startswith(b"# ASF skeleton written by")
    assert (tmp_path / "walk.amc").read_bytes() == old_amc
    # left behind: the AMC's temporary file and the hard link that kept the old ASF
    left = sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".tmp")
    assert [n.split(".")[1] for n in left] == ["walk", "walk"]
    assert {n.split(".")[2] for n in left} == {"amc", "asf"}


def test_the_next_mgconvert_removes_the_temporary_files_a_killed_one_left(tmp_path):
    (tmp_path / "walk.asf").write_bytes(b"old skeleton\n")
    (tmp_path / "walk.amc").write_bytes(b"old motion\n")
    killed = subprocess.run([sys.executable, "-c", KILL_AFTER_FIRST_RENAME, str(BVH), "-o",
                             str(tmp_path / "walk.amc")], capture_output=True, timeout=120)
    assert killed.returncode == -signal.SIGKILL
    assert len([p for p in tmp_path.iterdir() if p.suffix == ".tmp"]) == 2
    again = subprocess.run([sys.executable, "-m", "motiongraph.cli.convert", str(BVH), "-o",
                            str(tmp_path / "walk.amc")], capture_output=True, text=True,
                           timeout=120)
    assert again.returncode == 0, again.stderr
    assert again.stderr.count("left by a run that was killed") == 2
    # only the new pair is left: no temporary file, no lock file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.amc", "walk.asf"]
    assert (tmp_path / "walk.amc").read_bytes().startswith(b"#")
