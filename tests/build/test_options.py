"""Every numeric option of mgbuild, mgsynth and mginfo is checked at parse time: one line,
exit status 2, before any file is read or written; and the shared argparse types."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from motiongraph.cli import build, info, synth
from motiongraph.cli.common import bounded_float, bounded_int, os_error_text, positive_number

BAD_MGBUILD = [
    ("--fps", "inf"), ("--fps", "nan"), ("--fps", "1e6"), ("--fps", "0"), ("--fps", "-30"),
    ("--fps", "241"), ("--fps", "thirty"),
    ("--amc-fps", "-1"), ("--amc-fps", "0"), ("--amc-fps", "inf"), ("--amc-fps", "1e300"),
    ("--window", "inf"), ("--window", "nan"), ("--window", "0"), ("--window", "-1"),
    ("--window", "1e9"),
    ("--threshold", "nan"), ("--threshold", "0"), ("--threshold", "-0.1"),
    ("--threshold", "inf"), ("--threshold", "1e300"),
    ("--threshold-percentile", "0"), ("--threshold-percentile", "100"),
    ("--threshold-percentile", "nan"), ("--threshold-percentile", "-5"),
    ("--low-weight", "nan"), ("--low-weight", "-1"), ("--low-weight", "inf"),
    ("--low-weight", "1e300"),
    ("--bridge-max", "nan"), ("--bridge-max", "0"), ("--bridge-max", "inf"),
    ("--bridges", "-1"), ("--bridges", "1.5"), ("--bridges", "1e3"), ("--bridges", "9" * 5000),
    ("--coarse", "0"), ("--coarse", "-2"), ("--coarse", "65"), ("--coarse", "nan"),
    ("--joint-weight", "lhand"), ("--joint-weight", "=1"), ("--joint-weight", "lhand=nan"),
    ("--joint-weight", "lhand=-1"), ("--joint-weight", "lhand=inf"),
]


@pytest.mark.parametrize(("option", "value"), BAD_MGBUILD)
def test_mgbuild_refuses_a_bad_number_at_parse_time_in_one_line(capsys, tmp_path, option, value):
    out = tmp_path / "g.bin"
    with pytest.raises(SystemExit) as exc:
        build.main(["-q", "-o", str(out), f"{option}={value}"])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("mgbuild: error: argument ") and option in lines[0]
    assert len(lines[0]) < 200
    assert not out.exists()


BAD_MGSYNTH = [
    ("--random", "nan"), ("--random", "inf"), ("--random", "0"), ("--random", "-5"),
    ("--random", "86401"), ("--random", "1e12"),
    ("--seed", "-1"), ("--seed", "1.5"), ("--seed", "9" * 5000), ("--seed", "x"),
    ("--turn-assist", "nan"), ("--turn-assist", "-1"), ("--turn-assist", "721"),
    ("--turn-assist", "inf"),
]


@pytest.mark.parametrize(("option", "value"), BAD_MGSYNTH)
def test_mgsynth_refuses_a_bad_number_at_parse_time_in_one_line(capsys, tmp_path, option, value):
    out = tmp_path / "o.bvh"
    mode = [] if option == "--random" else ["--random", "1"]
    with pytest.raises(SystemExit) as exc:
        synth.main(["missing.bin", *mode, f"{option}={value}", "-o", str(out)])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mgsynth: error: ") and option in lines[0]
    assert not out.exists()


def test_mginfo_usage_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        info.main(["--nonsense"])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mginfo: error: ")


def test_a_bad_option_in_a_fresh_process_exits_2_with_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "--fps", "inf", "-o",
                        str(tmp_path / "g.bin")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.splitlines() == [
        "mgbuild: error: argument --fps: expected a number from 1 to 240 Hz, found 'inf' "
        "(see --help)"
    ]


def test_mgbuild_accepts_the_ends_of_its_ranges():
    args = build.build_parser().parse_args(
        ["--fps", "240", "--amc-fps", "1000", "--window", "0.01", "--threshold", "10",
         "--low-weight", "0", "--bridges", "0", "--coarse", "64", "--joint-weight", "head=2"]
    )
    assert (args.fps, args.amc_fps, args.window, args.threshold) == (240.0, 1000.0, 0.01, 10.0)
    assert (args.low_weight, args.bridges, args.coarse) == (0.0, 0, 64)
    assert args.joint_weight == [("head", 2.0)]


def test_mgbuild_report_path_is_checked_before_the_build(capsys, tmp_path):
    code = build.main(["-q", "-o", str(tmp_path / "g.bin"), "--report",
                       str(tmp_path / "no" / "r.png")])
    assert code == 2
    err = capsys.readouterr().err
    assert "--report" in err and "does not exist" in err
    assert not (tmp_path / "g.bin").exists()


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", "0.5", "11", "1e400", "", "ten"])
def test_bounded_float_refuses_non_finite_and_out_of_range_values(text):
    parse = bounded_float(1.0, 10.0, "Hz")
    with pytest.raises(argparse.ArgumentTypeError, match=r"expected a number from 1 to 10 Hz"):
        parse(text)


def test_bounded_float_open_ends_exclude_the_bounds():
    parse = bounded_float(0.0, 100.0, lo_open=True, hi_open=True)
    assert parse("0.001") == 0.001 and parse("99.9") == 99.9
    for text in ("0", "100"):
        with pytest.raises(argparse.ArgumentTypeError, match="above 0 and below 100"):
            parse(text)


def test_positive_number_refuses_zero_nan_and_infinity():
    assert positive_number("2.5") == 2.5
    for text in ("0", "nan", "inf", "-1"):
        with pytest.raises(argparse.ArgumentTypeError, match="above 0"):
            positive_number(text)


def test_bounded_int_refuses_huge_digit_strings_without_parsing_them():
    parse = bounded_int(0, 1000)
    assert parse("1000") == 1000
    with pytest.raises(argparse.ArgumentTypeError, match="from 0 to 1000") as exc:
        parse("9" * 100_000)
    assert len(str(exc.value)) < 120


def test_os_errors_on_a_temp_file_name_the_target():
    exc = PermissionError(13, "Permission denied", "/out/.walk.bvh.x1y2z3w4.tmp")
    assert os_error_text(exc) == "/out/walk.bvh: cannot write: Permission denied"
    plain = FileNotFoundError(2, "No such file or directory", "/out/walk.bvh")
    assert os_error_text(plain) == "/out/walk.bvh: No such file or directory"


def test_an_interrupted_mgbuild_says_how_to_go_on(monkeypatch, capsys):
    from motiongraph.cli import build as cli_build

    def interrupted(argv):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_build, "_main", interrupted)
    assert cli_build.main([]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err and "--resume" in err
