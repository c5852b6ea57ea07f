"""Every command the book shows a reader runs as shown: from the repo root, with the
venv activated (PATH starts with the venv's bin/, as `source .venv/bin/activate` leaves
it).

Each command is run the cheapest way that still proves it: a `make` target as `make -n`,
a script with `--smoke` as the command shown plus `--smoke` (and `--no-rerun`, and
`--out` in a temp dir), a script whose real run takes seconds as shown, any other script
with `--help`, and a pytest check with `--collect-only` (it must select a test). An
exercise as shipped is meant to fail until the reader solves it, so its command runs on
its solution, which takes the same flags. A command this test has no rule for fails: a
new kind of command needs one here.

Slow: the smoke runs of bc.py and of the exercises take about 4 min on 2 busy CPU cores.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT

from tools import page_commands

pytestmark = pytest.mark.slow  # runs every command the pages show

VENV_BIN = Path(sys.executable).parent
EXERCISES = "curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/"
# A shown exercise runs as its solution: 1.1's exercise 2 has one in solutions/;
# exercise 1's solution is bc.py itself, and 1.2's exercise 1's is chunking.py's own
# region (0.4's exercise 1's is habits.py's, 1.3's diffusion.py's, 1.4's dagger.py's),
# so the script it was made from, which takes the same flags, stands in. 1.1's exercises
# 3 and 4 (and 0.4's, 1.3's and 1.4's exercise 2) differ from their solutions only in a
# prediction and run as shipped.
SOLVED_BY = {
    EXERCISES + "ex1_bughunt_normalize_twice.py": (
        "curriculum/phase1_imitation/ch1.1_bc/bc.py"
    ),
    EXERCISES + "ex2_completion_rollout.py": (
        EXERCISES + "solutions/ex2_completion_rollout.py"
    ),
    "curriculum/phase1_imitation/ch1.2_chunking/exercises/suggested/ex1_completion_ensemble.py": (
        "curriculum/phase1_imitation/ch1.2_chunking/chunking.py"
    ),
    "curriculum/phase0_foundations/ch0.4_teleop/exercises/suggested/ex1_completion_lag.py": (
        "curriculum/phase0_foundations/ch0.4_teleop/habits.py"
    ),
    "curriculum/phase1_imitation/ch1.3_diffusion/exercises/suggested/ex1_completion_sampler.py": (
        "curriculum/phase1_imitation/ch1.3_diffusion/diffusion.py"
    ),
    "curriculum/phase1_imitation/ch1.4_dagger/exercises/suggested/ex1_completion_aggregation.py": (
        "curriculum/phase1_imitation/ch1.4_dagger/dagger.py"
    ),
}
# Scripts without --smoke whose real run takes seconds: these run exactly as shown, and
# print what the page says they print.
REAL_IS_CHEAP = {
    EXERCISES + "solutions/ex2_completion_rollout.py": (
        r"scripted expert through your rollout\(\): \d+/20 solved"
    ),
}
COMMANDS = [
    c
    for page in page_commands.pages(REPO_ROOT)
    for c in page_commands.commands(page, REPO_ROOT)
]


def activated_env() -> dict:
    """The environment `source .venv/bin/activate` gives a shell."""
    return {
        **os.environ,
        "PATH": f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}",
        "VIRTUAL_ENV": str(VENV_BIN.parent),
    }


def help_text(argv: list[str]) -> str:
    done = subprocess.run(
        [*argv, "--help"],
        cwd=REPO_ROOT,
        env=activated_env(),
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, (
        f"{' '.join(argv)} --help: {done.stderr.strip()[-400:]}"
    )
    return done.stdout


def cheap(argv: list[str], tmp: Path) -> tuple[list[str], str]:
    """(the command line to run, what it proves) for a command as a page shows it."""
    program, *args = argv
    if program == "make":
        return [
            "make",
            "-n",
            *args,
        ], "make -n (the target exists and its recipe expands)"
    if program == "source":
        return [
            "bash",
            "-c",
            f"source {shlex.join(args)} && command -v python",
        ], "as shown"
    if program == "python" and args and args[0].endswith(".py"):
        script, flags = args[0], args[1:]
        script = SOLVED_BY.get(script, script)
        assert (REPO_ROOT / script).is_file(), f"{script} does not exist"
        shown = ["python", script, *flags]
        usage = help_text(shown[:2])
        if "--smoke" in usage:
            extra = [
                f for f in ("--smoke", "--no-rerun") if f in usage and f not in flags
            ]
            out = ["--out", str(tmp / "out")] if "--out" in usage else []
            return [*shown, *extra, *out], "--smoke"
        if script in REAL_IS_CHEAP:
            return shown, "as shown"
        return shown[:2] + ["--help"], "--help"
    if program == "pytest":
        return [
            "pytest",
            "--collect-only",
            "-q",
            "-p",
            "no:cacheprovider",
            *args,
        ], "collect"
    if program in ("rerun", "lerobot-train"):
        return [program, "--help"], "--help"
    raise AssertionError(
        f"no rule to run `{program}` cheaply: add one to {Path(__file__).name}"
    )


def run(argv: list[str], tmp: Path) -> tuple[subprocess.CompletedProcess, str]:
    line, proves = cheap(argv, tmp)
    env = activated_env()
    env["MPLBACKEND"] = "Agg"
    done = subprocess.run(
        line, cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=900
    )
    return done, proves


@pytest.mark.parametrize("command", COMMANDS, ids=[c.where for c in COMMANDS])
def test_every_command_on_every_page_runs_as_shown(command, tmp_path):
    done, proves = run(command.argv, tmp_path)
    assert done.returncode == 0, (
        f"{command.where}: `{' '.join(command.argv)}` ({proves}) exited"
        f" {done.returncode}: {(done.stderr or done.stdout).strip()[-600:]}"
    )
    shown = command.argv[1] if len(command.argv) > 1 else ""
    script = SOLVED_BY.get(shown, shown)
    if proves == "as shown" and script in REAL_IS_CHEAP:
        assert re.search(REAL_IS_CHEAP[script], done.stdout), (
            f"{command.where}: `{' '.join(command.argv)}` printed {done.stdout[-400:]!r}"
        )
    if command.argv[0] == "source":  # after it, `python` is the venv's
        assert done.stdout.strip().endswith(".venv/bin/python"), done.stdout
    if command.argv[0] == "pytest":
        assert " selected" in done.stdout or "test" in done.stdout.splitlines()[-1], (
            done.stdout
        )
        assert "no tests ran" not in done.stdout, f"{command.where}: selects no test"


def test_the_pages_show_the_commands_a_reader_needs():
    shown = {" ".join(c.argv[:2]) for c in COMMANDS}
    assert "make demos" in shown
    assert "source .venv/bin/activate" in shown
    assert any(
        c.argv[:2] == ["python", "curriculum/phase1_imitation/ch1.1_bc/bc.py"]
        for c in COMMANDS
    )
    joined = [c for c in COMMANDS if len(c.lines) > 1]
    assert joined, "continuation lines are joined into one command"
    assert all("\\" not in " ".join(c.argv) for c in joined)


def test_a_command_with_a_wrong_flag_fails(tmp_path):
    done, proves = run(
        ["python", "curriculum/phase1_imitation/ch1.1_bc/bc.py", "--seeed", "0"],
        tmp_path,
    )
    assert proves == "--smoke" and done.returncode != 0
    assert "--seeed" in done.stderr


def test_a_check_that_selects_no_test_fails(tmp_path):
    done, _ = run(["pytest", EXERCISES + "checks.py", "-k", "ex99"], tmp_path)
    assert done.returncode != 0  # pytest: 5, no tests collected


def test_a_make_target_that_does_not_exist_fails(tmp_path):
    done, _ = run(["make", "no-such-target"], tmp_path)
    assert done.returncode != 0


def test_a_program_without_a_rule_fails(tmp_path):
    with pytest.raises(AssertionError, match="no rule to run `curl` cheaply"):
        cheap(["curl", "https://example.com"], tmp_path)


def test_a_command_block_is_read_as_the_shell_reads_it(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "```bash\nmake demos   # 500 demos\n\npython a.py \\\n    --seed 0\n```\n",
        encoding="utf-8",
    )
    found = page_commands.commands(page, tmp_path)
    assert [c.argv for c in found] == [
        ["make", "demos"],
        ["python", "a.py", "--seed", "0"],
    ]
    assert [c.where for c in found] == ["page.md:2", "page.md:4"]
    assert shutil.which("make")
