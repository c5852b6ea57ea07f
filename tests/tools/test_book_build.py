"""`python -m tools book`: the one place the jupyter-book command line is written; `make
book` runs it (the Makefile is not parsed)."""

import subprocess
import sys
from pathlib import Path

from helpers import REPO_ROOT

from tools.book_build import book_command


def test_the_command_builds_with_warnings_as_errors_into_the_given_folder(tmp_path):
    command = book_command(tmp_path / "out")
    assert command[0] == str(Path(sys.executable).parent / "jupyter-book")
    assert command[1:3] == ["build", "."]
    assert {"-W", "-n", "--keep-going"} <= set(command)
    assert command[command.index("--path-output") + 1] == str(tmp_path / "out")


def test_make_book_runs_the_tools_command_and_spells_no_build_line():
    plan = subprocess.run(
        ["make", "-n", "-B", "book"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    steps = plan.stdout.splitlines()
    assert any(line.endswith("-m tools book") for line in steps), steps
    assert not any("jupyter-book build" in line for line in steps), steps


def test_an_output_that_is_a_file_is_one_error_line_and_nothing_is_built(tmp_path):
    target = tmp_path / "site"
    target.write_text("mine\n")
    done = subprocess.run(
        [sys.executable, "-m", "tools", "book", "--output", str(target)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 1
    assert done.stderr.splitlines() == [
        f"error: {target}: is a file; give --output a folder (the site goes under it)"
    ]
    assert target.read_text() == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["site"]
