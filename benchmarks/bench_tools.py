"""Speed of the literate toolchain against its targets (issue 4), measured here and
printed.

    python benchmarks/bench_tools.py
    python benchmarks/bench_tools.py --tiny    # each figure once (one cold build, one rebuild)

Targets: `tangle --check` + the drift checker over the whole book < 1 s; a cold book
build < 60 s; a rebuild with no change < 10 s; `notebooks --check` (jupytext, every
chapter) < 2 s. Each figure is the median of several runs of the real command line
(interpreter start-up included), next to its target as a ratio. The book builds go to a
temp dir, so the checkout's own _build is left alone.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from chapter_code import REPO_ROOT, machine_line, ratio_line

from tools.book_build import book_command

ROOT = REPO_ROOT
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
    print(ratio_line(name, seconds, target, "s"), flush=True)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tiny", action="store_true", help="each figure from one run")
    args = parser.parse_args(argv)
    five, three = (1, 1) if args.tiny else (5, 3)
    print(machine_line())
    tangle_check = [PY, "-m", "tools", "tangle", "--check"]
    check = [PY, "-m", "tools", "check"]
    report(
        f"tangle --check + check (no build), median of {five}",
        median_of(five, [tangle_check, check]),
        1,
    )
    fixture = ["--root", str(ROOT / "tests" / "fixtures" / "minirepo")]
    report(
        f"same over the test fixture (5 regions, results), median of {five}",
        median_of(
            five,
            [
                [PY, "-m", "tools", *fixture, "tangle", "--check"],
                [PY, "-m", "tools", *fixture, "check"],
            ],
        ),
        1,
    )
    report(
        f"notebooks --check over the test fixture, median of {five}",
        median_of(five, [[PY, "-m", "tools", *fixture, "notebooks", "--check"]]),
        2,
    )
    report(
        f"notebooks --check over the repo, median of {five}",
        median_of(five, [[PY, "-m", "tools", "notebooks", "--check"]]),
        2,
    )
    with tempfile.TemporaryDirectory(prefix="bench-book-") as out:
        build = book_command(Path(out))  # `tools book`'s own command line
        report("cold book build", timed(build), 60)
        report(f"no-change rebuild, median of {three}", median_of(three, [build]), 10)
        html = str(Path(out) / "_build" / "html")
        report(
            f"tangle --check + check --html, median of {five}",
            median_of(five, [tangle_check, check + ["--html", html]]),
            1,
        )


if __name__ == "__main__":
    main()
