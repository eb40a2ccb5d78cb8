"""Tests of mgconvert: conversions, options, and one-line errors on bad input."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motiongraph.cli.convert import build_parser, main, scale_motion
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.asf import read_asf
from motiongraph.mocap.bvh import read_bvh
from tests.paths import DATA, ROOT

CMU = ROOT / "assets" / "mocap" / "cmu16"
BVH = ROOT / "assets" / "mocap" / "bvh" / "16_15.bvh"
DATA = DATA


def run(*args: str | Path) -> subprocess.CompletedProcess:
    """mgconvert in a fresh interpreter, as users run it."""
    return subprocess.run([sys.executable, "-m", "motiongraph.cli.convert", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def max_error_cm(a, b) -> float:
    names = [n for n in a.skeleton.names if n in b.skeleton.names]
    pa = a.positions()[:, [a.skeleton.index(n) for n in names]]
    pb = b.positions()[:, [b.skeleton.index(n) for n in names]]
    return float(np.max(np.abs(pa - pb))) * 100


@pytest.fixture()
def take(tmp_path) -> Path:
    """A folder with spaces holding 16.asf and a copy of 16_15.amc (first 60 frames)."""
    folder = tmp_path / "my takes"
    folder.mkdir()
    shutil.copy(CMU / "16.asf", folder / "16.asf")
    lines = (CMU / "16_15.amc").read_text().split("\n")
    (folder / "walk 15.amc").write_text("\n".join(lines[: 3 + 30 * 60]) + "\n")
    return folder


def test_parser_needs_an_output():
    with pytest.raises(SystemExit):
        build_parser().parse_args(["in.bvh"])
    args = build_parser().parse_args(["a.asf", "b.amc", "-o", "c.bvh", "--fps", "30"])
    assert args.inputs == ["a.asf", "b.amc"] and args.fps == 30.0 and args.amc_fps is None


def test_asf_and_amc_to_bvh(tmp_path, capsys, take):
    out = tmp_path / "out.bvh"
    assert main([str(take / "16.asf"), str(take / "walk 15.amc"), "-o", str(out)]) == 0
    summary = capsys.readouterr().out.strip()
    assert summary == (f"mgconvert: wrote {out}: 60 frames at 120 fps (0.492 s), 38 joints")
    src = read_amc(take / "walk 15.amc", take / "16.asf")
    assert max_error_cm(read_bvh(out), src) < 1e-3


def test_amc_alone_finds_the_asf_beside_it_and_paths_with_spaces_work(take, capsys):
    out = take / "out file.bvh"
    assert main([str(take / "walk 15.amc"), "-o", str(out)]) == 0
    assert out.exists()
    assert "out file.bvh" in capsys.readouterr().out


def test_bvh_to_amc_writes_the_asf_beside_it(tmp_path, capsys):
    out = tmp_path / "walk.amc"
    assert main([str(BVH), "-o", str(out)]) == 0
    assert (tmp_path / "walk.asf").exists()
    assert "walk.asf" in capsys.readouterr().out
    again = read_amc(out, tmp_path / "walk.asf")
    assert max_error_cm(again, read_bvh(BVH)) < 1e-3


def test_amc_to_amc_keeps_the_numbers(tmp_path, take):
    out = tmp_path / "copy.amc"
    assert main([str(take / "walk 15.amc"), "-o", str(out)]) == 0
    src = read_amc(take / "walk 15.amc", take / "16.asf")
    again = read_amc(out, tmp_path / "copy.asf")
    big = np.abs(src.raw.values) >= 1e-9
    np.testing.assert_array_equal(again.raw.values[big], src.raw.values[big])
    assert read_asf(tmp_path / "copy.asf").length_scale == pytest.approx(0.45)


def test_amc_output_beside_its_own_skeleton_keeps_that_skeleton(take, capsys):
    before = (take / "16.asf").read_bytes()
    assert main([str(take / "walk 15.amc"), "-o", str(take / "16.amc")]) == 0
    assert (take / "16.asf").read_bytes() == before
    assert "16.asf" not in capsys.readouterr().out
    again = read_amc(take / "16.amc", take / "16.asf")
    assert again.num_frames == 60
    assert main([str(take / "walk 15.amc"), "-o", str(take / "16.amc"), "--scale", "2"]) == 2
    assert (take / "16.asf").read_bytes() == before


def test_bvh_to_bvh_with_resampling(tmp_path, capsys):
    out = tmp_path / "b30.bvh"
    assert main([str(BVH), "-o", str(out), "--fps", "30"]) == 0
    assert "118 frames at 30 fps" in capsys.readouterr().out
    b = read_bvh(out)
    assert b.fps == 30 and b.num_frames == 118
    src = read_bvh(BVH)
    np.testing.assert_allclose(b.positions(), src.positions()[::4][:118], atol=1e-5)


def test_amc_fps_sets_the_input_rate(tmp_path, take, capsys):
    out = tmp_path / "slow.bvh"
    assert main([str(take / "walk 15.amc"), "-o", str(out), "--amc-fps", "60"]) == 0
    assert "60 frames at 60 fps" in capsys.readouterr().out
    assert read_bvh(out).fps == 60


def test_scale_multiplies_lengths_and_positions(tmp_path):
    out = tmp_path / "m.bvh"
    assert main([str(BVH), "-o", str(out), "--scale", "0.01"]) == 0
    # numbers now read as metres-in-centimetre-file: positions are 100 times smaller
    src = read_bvh(BVH)
    np.testing.assert_allclose(read_bvh(out).positions(), src.positions() * 0.01, atol=1e-8)


def test_scale_keeps_raw_angles_and_scales_raw_lengths(amc_16_15):
    big = scale_motion(amc_16_15, 2.0)
    np.testing.assert_array_equal(big.raw.values[:, :3], amc_16_15.raw.values[:, :3] * 2)
    np.testing.assert_array_equal(big.raw.values[:, 3:], amc_16_15.raw.values[:, 3:])
    np.testing.assert_allclose(big.positions(), amc_16_15.positions() * 2)


def test_bad_output_extension_is_one_line_and_writes_nothing(tmp_path, capsys):
    assert main([str(BVH), "-o", str(tmp_path / "x.txt")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected an output ending in .bvh or .amc" in err
    assert list(tmp_path.iterdir()) == []


def test_missing_output_folder_is_one_line(tmp_path, capsys):
    assert main([str(BVH), "-o", str(tmp_path / "nope" / "x.bvh")]) == 2
    assert "expected an existing folder" in capsys.readouterr().err


def test_amc_without_a_skeleton_is_one_line(tmp_path, capsys):
    shutil.copy(DATA / "turn.amc", tmp_path / "turn.amc")
    assert main([str(tmp_path / "turn.amc"), "-o", str(tmp_path / "t.bvh")]) == 2
    assert "no single .asf file beside it" in capsys.readouterr().err
    assert not (tmp_path / "t.bvh").exists()


def test_asf_option_gives_the_skeleton(tmp_path):
    shutil.copy(DATA / "turn.amc", tmp_path / "turn.amc")
    out = tmp_path / "t.bvh"
    assert main([str(tmp_path / "turn.amc"), "--asf", str(DATA / "turn.asf"), "-o", str(out)]) == 0
    assert read_bvh(out).num_frames == 10


def test_console_script_runs(tmp_path):
    exe = shutil.which("mgconvert")
    if exe is None:
        pytest.skip("mgconvert is not on PATH")
    r = subprocess.run([exe, str(BVH), "-o", str(tmp_path / "o.bvh")], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("mgconvert: wrote ")


def _bad_inputs() -> dict[str, tuple[str, str, str]]:
    """name: (file name, content, out suffix) of malformed inputs."""
    asf = (DATA / "slide.asf").read_text()
    amc = (DATA / "slide.amc").read_text()
    bvh = (DATA / "odd_channels.bvh").read_text()
    return {
        "truncated bvh": ("x.bvh", bvh[: bvh.rindex("0 0 0 90 90")], ".amc"),
        "bvh with NaN": ("x.bvh", bvh.replace("90 0 0 0 20", "nan 0 0 0 20"), ".bvh"),
        "bvh binary junk": ("x.bvh", "\x00\x01\x02junk", ".bvh"),
        "empty bvh": ("x.bvh", "", ".bvh"),
        "amc wrong value count": ("x.amc", amc.replace("lower 0 90 0.5", "lower 0 90"), ".bvh"),
        "amc unknown bone": ("x.amc", amc.replace("lower 0 90", "elbow 0 90"), ".bvh"),
        "amc non-numeric": ("x.amc", amc.replace("lower 0 90", "lower 0 ninety"), ".amc"),
        "asf cyclic": ("x.asf", asf.replace("    root upper\n    upper lower",
                                            "    upper lower\n    lower upper"), ".bvh"),
        "asf missing hierarchy": ("x.asf", asf[: asf.index(":hierarchy")], ".bvh"),
        "missing file": ("absent.bvh", None, ".bvh"),
        "unknown input type": ("x.c3d", "binary-ish", ".bvh"),
    }


def _setup_bad(tmp_path: Path, case: str) -> tuple[list[Path], Path]:
    """Write the malformed input of ``case`` (in a folder with a space); return args, out."""
    name, content, suffix = _bad_inputs()[case]
    folder = tmp_path / "in put"
    folder.mkdir()
    path = folder / name
    if content is not None:
        path.write_text(content, newline="")
    args = [path]
    if path.suffix == ".asf":
        shutil.copy(DATA / "slide.amc", folder / "x.amc")
        args = [path, folder / "x.amc"]
    elif path.suffix == ".amc":
        shutil.copy(DATA / "slide.asf", folder / "x.asf")
    return args, tmp_path / f"out{suffix}"


def _assert_nothing_written(tmp_path: Path, out: Path) -> None:
    assert not out.exists() and not out.with_suffix(".asf").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["in put"]


@pytest.mark.parametrize("case", sorted(_bad_inputs()))
def test_malformed_input_returns_2_with_one_line_and_no_output(tmp_path, capsys, case):
    args, out = _setup_bad(tmp_path, case)
    assert main([*map(str, args), "-o", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("mgconvert: error: ")
    assert _bad_inputs()[case][0] in lines[0]
    _assert_nothing_written(tmp_path, out)


@pytest.mark.parametrize("case", ["truncated bvh", "amc wrong value count", "asf cyclic",
                                  "missing file"])
def test_malformed_input_in_a_fresh_process_prints_one_line_no_traceback(tmp_path, case):
    args, out = _setup_bad(tmp_path, case)
    r = run(*args, "-o", out)
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("mgconvert: error: ")
    assert "Traceback" not in r.stderr
    _assert_nothing_written(tmp_path, out)


BAD_OPTIONS = [
    ("--fps", "1e300"), ("--fps", "inf"), ("--fps", "nan"), ("--fps", "0"), ("--fps", "-30"),
    ("--fps", "1001"),
    ("--bvh-unit-m", "1e300"), ("--bvh-unit-m", "nan"), ("--bvh-unit-m", "0"),
    ("--bvh-unit-m", "-0.01"), ("--bvh-unit-m", "1e-300"),
    ("--scale", "1e300"), ("--scale", "nan"), ("--scale", "0"), ("--scale", "-1"),
    ("--scale", "1e-300"), ("--scale", "inf"),
    ("--amc-fps", "-1"), ("--amc-fps", "nan"), ("--amc-fps", "inf"), ("--amc-fps", "1e6"),
    ("--precision", "-1"), ("--precision", "16"), ("--precision", "1.5"),
    ("--precision", "9" * 5000),
]


@pytest.mark.parametrize(("option", "value"), BAD_OPTIONS)
def test_bad_numeric_option_is_refused_at_parse_time_in_one_line(tmp_path, capsys, option,
                                                                 value):
    out = tmp_path / "o.amc"
    with pytest.raises(SystemExit) as exc:
        main([str(BVH), "-o", str(out), f"{option}={value}"])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mgconvert: error: argument ")
    assert option in lines[0] and len(lines[0]) < 200
    assert list(tmp_path.iterdir()) == []


def test_the_ends_of_the_option_ranges_convert_and_read_back(tmp_path, capsys):
    out = tmp_path / "big.amc"
    assert main([str(BVH), "-o", str(out), "--bvh-unit-m", "10", "--scale", "1000",
                 "--fps", "1", "--precision", "15"]) == 0
    asf = read_asf(out.with_suffix(".asf"))
    assert read_amc(out, asf).num_frames >= 1


@pytest.mark.parametrize("output", ["walk.bvh", "walk.amc"])
def test_a_write_error_names_the_output_not_its_temp_file(capsys, output):
    # /proc refuses new files (also to root), so the atomic writer's mkstemp fails there
    # (of an .amc and its .asf, the .amc's temporary file is made first)
    assert main([str(BVH), "-o", f"/proc/{output}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mgconvert: error: /proc/{output}: cannot write")
    assert ".tmp" not in err


def test_a_full_disk_names_the_output(tmp_path, capsys, monkeypatch):
    import errno

    from motiongraph.cli import convert

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(convert, "write_bvh", full)
    out = tmp_path / "w.bvh"
    assert main([str(BVH), "-o", str(out)]) == 2
    expected = f"mgconvert: error: {out}: cannot write: No space left on device\n"
    assert capsys.readouterr().err == expected
