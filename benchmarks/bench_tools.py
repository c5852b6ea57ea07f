"""Speed of the literate toolchain against its targets (issue 4), measured here and
printed.

    python benchmarks/bench_tools.py

Targets: `tangle --check` + the drift checker over the whole book < 1 s; a cold book
build < 60 s; a rebuild with no change < 10 s; `notebooks --check` (jupytext, every
chapter) < 2 s. Each figure is the median of several runs of the real command line
(interpreter start-up included), next to its target as a ratio. The book builds go to a
temp dir, so the checkout's own _build is left alone.
"""

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tools.book_build import book_command

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


def timed(command: list[str], cwd: Path = ROOT) -> float:
    start = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(
            f"failed: {' '.join(command)}\n{done.stdout[-2000:]}{done.stderr[-2000:]}"
        )
    return elapsed


def median_of(runs: int, command_list: list[list[str]]) -> float:
    return statistics.median(sum(timed(c) for c in command_list) for _ in range(runs))


def report(name: str, seconds: float, target: float) -> None:
    print(
        f"{name:<56} {seconds:8.2f} s   target < {target:>4.0f} s   ratio"
        f" {seconds / target:5.2f}"
    )


def main() -> None:
    tangle_check = [PY, "-m", "tools", "tangle", "--check"]
    check = [PY, "-m", "tools", "check"]
    report(
        "tangle --check + check (no build), median of 5",
        median_of(5, [tangle_check, check]),
        1,
    )
    fixture = ["--root", str(ROOT / "tests" / "fixtures" / "minirepo")]
    report(
        "same over the test fixture (5 regions, results)",
        median_of(
            5,
            [
                [PY, "-m", "tools", *fixture, "tangle", "--check"],
                [PY, "-m", "tools", *fixture, "check"],
            ],
        ),
        1,
    )
    report(
        "notebooks --check over the test fixture, median of 5",
        median_of(5, [[PY, "-m", "tools", *fixture, "notebooks", "--check"]]),
        2,
    )
    report(
        "notebooks --check over the repo, median of 5",
        median_of(5, [[PY, "-m", "tools", "notebooks", "--check"]]),
        2,
    )
    with tempfile.TemporaryDirectory(prefix="bench-book-") as out:
        build = book_command(Path(out))  # `tools book`'s own command line
        report("cold book build", timed(build), 60)
        report("no-change rebuild, median of 3", median_of(3, [build]), 10)
        html = str(Path(out) / "_build" / "html")
        report(
            "tangle --check + check --html, median of 5",
            median_of(5, [tangle_check, check + ["--html", html]]),
            1,
        )


if __name__ == "__main__":
    main()
