"""Every benchmark under benchmarks/ runs end to end in its tiny mode and prints its
figures: a refactor of the code it times cannot break it silently.

Each runs as `make bench` runs it (`python benchmarks/bench_X.py`), with --tiny: the
same code path on small inputs, in seconds to a minute. A test asserts what the
benchmark prints, never how fast: the machine line, and each ratio line it owes, as
`NAME: ..., ratio R (PASS|over)...` with R a finite positive number. The full
benchmarks stay out of the suite (`make bench`).
"""

import math
import os
import re
import shutil
import subprocess
import sys

import pytest
from helpers import REPO_ROOT

# name: ratio line NAME: ... ratio R (PASS|over); the verdict is the benchmark's own
RATIO = re.compile(r"^(?P<name>[^:\n]+): .*?\bratio (?P<ratio>\S+) \((PASS|over)\)")

# benchmark -> (its tiny argv, the start of each ratio line's name it must print)
EXPECTED = {
    "bench_check.py": ([], ["python -m tools check (fixture)"]),
    "bench_pusht.py": ([], ["env.step", "gen_demos --episodes 3 --no-video"]),
    "bench_eval.py": ([], ["batched eval, 10 starts"]),
    "bench_bc.py": (
        [],
        ["smoke (with rerun) wall", "peak RSS over all runs above"],
    ),
    "bench_floors.py": (
        [],
        [
            "bc.py train step",
            "bc.py eval env-step",
            "chunking.py train step",
            "chunking.py eval env-step",
        ],
    ),
    "bench_tools.py": (
        [],
        [
            "tangle --check + check (no build)",
            "same over the test fixture",
            "notebooks --check over the test fixture",
            "notebooks --check over the repo",
            "results --cluster refused where nobody listens",
            "results --cluster refused where not Ray listens",
            "cold book build",
            "no-change rebuild",
            "tangle --check + check --html",
        ],
    ),
}
PLAYGROUND = [
    f"{page} {what}"
    for page in ("ch1.1_bc", "ch1.2_chunking", "ch1.3_diffusion")
    for what in (
        "transferred before the reader interacts",
        "poster painted after navigation start",
        "first live frame after Start",
        "control tick",
    )
] + ["ch1.3_diffusion one plan"]  # the denoiser's sampling, in the page


def run_tiny(name: str, *argv: str) -> str:
    """`python benchmarks/NAME --tiny ARGV` from the repo root; its stdout, which must
    end in exit 0."""
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "PYTHONDONTWRITEBYTECODE": "1"}
    done = subprocess.run(
        [sys.executable, str(REPO_ROOT / "benchmarks" / name), "--tiny", *argv],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,  # bounds a hang only
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done.stdout


def ratios(stdout: str) -> dict[str, float]:
    """Each ratio line's name -> its ratio, which must parse as a finite positive
    number."""
    found = {}
    for line in stdout.splitlines():
        match = RATIO.match(line)
        if match:
            ratio = float(match["ratio"])
            assert math.isfinite(ratio) and ratio > 0, line
            found[match["name"]] = ratio
    return found


def assert_prints(stdout: str, owed: list[str]) -> None:
    assert re.search(r"^machine: \S+, \d+ cpus", stdout, re.M), stdout
    names = ratios(stdout)
    missing = [o for o in owed if not any(n.startswith(o) for n in names)]
    assert not missing, f"no ratio line for {missing} in:\n{stdout}"


def test_the_check_benchmark_prints_its_ratio_in_tiny_mode():
    argv, owed = EXPECTED["bench_check.py"]
    assert_prints(run_tiny("bench_check.py", *argv), owed)


@pytest.mark.slow  # each starts chapter scripts, trainings or a book build
@pytest.mark.parametrize(
    "name", [n for n in EXPECTED if n != "bench_check.py"], ids=lambda n: n[:-3]
)
def test_each_benchmark_prints_its_ratios_in_tiny_mode(name):
    argv, owed = EXPECTED[name]
    assert_prints(run_tiny(name, *argv), owed)


@pytest.mark.slow  # headless Chromium over the session's built site
def test_the_playground_benchmark_prints_its_ratios_in_tiny_mode(built_site):
    assert shutil.which("node") and shutil.which("chromium"), "needs node and chromium"
    stdout = run_tiny("bench_playground.py", "--site", str(built_site))
    assert_prints(stdout, PLAYGROUND)


def test_a_ratio_line_is_read_as_its_name_and_ratio():
    line = "bc.py train step (batch 128): measured 3.3 ms, floor 2.1 ms, ratio 1.57"
    assert ratios(line + " (over), target <= 1.3x") == {
        "bc.py train step (batch 128)": 1.57
    }
    assert ratios("no ratio here: 3 ms") == {}
    with pytest.raises(AssertionError):
        ratios("x: 1 s, target 0 s, ratio inf (over)")
