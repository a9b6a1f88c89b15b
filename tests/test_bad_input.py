"""Every bad input gives one line on stderr, exit code 2, no traceback, and leaves nothing behind.

The table holds the cases a review tried as a new user would (huge, tiny and non-finite numbers,
paths that are folders, unreachable schedulers) and the other mistakes a user makes; each row names a
phrase the message must contain, so a case that fails for the wrong reason is caught too.
"""

from __future__ import annotations

import pytest

from simthrow.cli import main

BAD = [
    # limits that cannot give a meaningful answer
    (["validate", "--arm", "rr", "--accel", "1e-300"], "below 1e-06"),
    (["rsop", "--arm", "rr", "--velocity", "1e308"], "above 10000"),
    (["ktop", "--arm", "rr", "--accel", "1e308"], "above 1e+06"),
    (["validate", "--arm", "rr", "--jerk", "1e308"], "above 1e+09"),
    (["ktop", "--arm", "rr", "--accel", "1", "--jerk", "1e-300"], "below 1e-06"),
    (["validate", "--arm", "rr", "--velocity", "1e-300"], "below 1e-06"),
    (["rsop", "--arm", "rr", "--velocity", "-1"], "finite and positive"),
    (["rsop", "--arm", "rr", "--velocity", "nan"], "finite and positive"),
    (["rsop", "--arm", "rr", "--velocity", "1,2,3"], "needs 1 or 2 values"),
    (["ktop", "--arm", "rr"], "needs an acceleration limit"),
    (["ktop", "--arm", "rr", "--accel", "0"], "finite and positive"),
    (["ktop", "--arm", "rr", "--accel", "1", "--jerk", "fast"], "not a number"),
    # simulation settings
    (["validate", "--arm", "rr", "--timestep", "0.5"], "above 0.005 s"),
    (["validate", "--arm", "rr", "--timestep", "1e-300"], "below 1e-05 s"),
    (["validate", "--arm", "rr", "--integrator", "foo"], "invalid choice"),
    (["validate", "--arm", "rr", "--tolerance", "0"], "finite and positive"),
    (["validate", "--arm", "rr", "--tolerance", "inf"], "finite and positive"),
    # video options, refused before any simulation
    (["validate", "--arm", "rr", "--video", "x.mp4", "--fps", "1e308"], "frame rate"),
    (["validate", "--arm", "rr", "--video", "x.mp4", "--slowmo", "1e308"], "slow-motion factor"),
    (["validate", "--arm", "rr", "--video", "x.avi"], ".avi"),
    (["validate", "--arm", "rr", "--video", "missing/x.mp4"], "does not exist"),
    (["validate", "--arm", "rr", "--video", "x.mp4", "--size", "0x0"], "[1, 4096]"),
    (["validate", "--arm", "rr", "--video", "x.mp4", "--size", "641x480"], "even"),
    (["validate", "--arm", "rr", "--video", "x.mp4", "--camera", "nosuch"], "no camera 'nosuch'"),
    (["validate", "--arm", "rr", "--video", "x.mp4", "--workers", "0"], ">= 1"),
    (["validate", "--arm", "rr", "--video", "x.mp4", "--workers", "100000"], "[1, 64]"),
    # models and arms
    (["rsop", "--arm", "nosuch"], "unknown arm 'nosuch'; choose one of rr, rrr, 6r"),
    (["rsop", "--model", "a_folder", "--site", "x"], "is a folder"),
    (["rsop", "--model", "missing.xml", "--site", "x"], "does not exist"),
    (["rsop", "--model", "broken.xml", "--site", "x"], "does not parse"),
    (["rsop", "--arm", "rr", "--model", "broken.xml"], "either --arm or --model"),
    (["rsop", "--arm", "rr", "--limits", "x.toml"], "go with --model"),
    (["rsop"], "give --arm"),
    (["rsop", "--arm", "rr", "--procedure", "opt99"], "unknown procedure"),
    (["rsop", "--arm", "rr", "--seed", "-1"], ">= 0"),
    # experiments: bounded work, every output path checked before any work
    (["experiment", "rsop", "--arm", "rr", "--trials", "99999999999999999999"], "<= 1,000,000"),
    (["experiment", "rsop", "--arm", "rr", "--trials", "1000000000"], "<= 1,000,000"),
    (["experiment", "rsop", "--arm", "rr", "--trials", "0"], ">= 1"),
    (["experiment", "rsop", "--arm", "rr", "--trials", "3", "--jobs", "99999999999"], "<= 1,024"),
    (["experiment", "rsop", "--arm", "rr", "--trials", "3", "--backend", "dask", "--scheduler", "notanaddress"],
     "cannot reach the dask scheduler"),
    (["experiment", "rsop", "--arm", "rr", "--trials", "3", "--scheduler", "tcp://h:1"], "goes with --backend dask"),
    (["experiment", "rsop", "--arm", "rr", "--trials", "3", "--out", "a_file"], "is a file"),
    (["experiment", "all", "--trials", "2", "--out", "out", "--page", "a_folder"], "is a folder"),
    (["experiment", "ktop", "--arm", "rr", "--trials", "3", "--accels", "0"], "finite and positive"),
    (["design", "rr", "--points", "99999999999999999999"], "<= 100,001"),
    (["design", "rr", "--points", "2"], ">= 3"),
    (["design", "6r", "--step", "1e-300"], "[0.005, 0.2]"),
    (["design", "6r", "--step", "0.9"], "[0.005, 0.2]"),
    (["design", "rr", "--weights", "2"], "[0, 1]"),
    (["nosuchcommand"], "invalid choice"),
]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """An empty working folder with a folder, a file and a broken model in it."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_folder").mkdir()
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "broken.xml").write_text("<mujoco><worldbody><body></mujoco>")
    return tmp_path


@pytest.mark.parametrize("argv, phrase", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(argv, phrase, workdir, capsys):
    before = sorted(p.name for p in workdir.rglob("*"))
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and phrase in lines[0], lines[0]
    assert captured.out == ""
    assert sorted(p.name for p in workdir.rglob("*")) == before


def test_version_prints_the_package_version(capsys):
    import simthrow

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"simthrow {simthrow.__version__}"
