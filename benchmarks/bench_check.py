"""Speed of `python -m tools check` on the committed tree against its target (issue 18):
< 1 s.

    python benchmarks/bench_check.py
    python benchmarks/bench_check.py --tiny    # once, over tests/fixtures/minirepo

The real command line (interpreter start-up included), median of 3 runs, with every
check it makes: tangled files, results against code, data, declarations and import
closures, every reference and claim, plots (compared by their seals, not drawn),
notebooks, wallclock.csv and orphans. A check that finds drift is still timed, and says
so next to the figure.
"""

import argparse
import statistics
import subprocess
import sys
import time

from chapter_code import REPO_ROOT, machine_line, ratio_line

ROOT = REPO_ROOT
TARGET_S = 1.0
RUNS = 3


def timed(command: list[str]) -> tuple[float, int]:
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode not in (0, 1):  # 1: drift found; anything else: it crashed
        sys.exit(
            f"failed: {' '.join(command)}\n{done.stdout[-2000:]}{done.stderr[-2000:]}"
        )
    return elapsed, done.returncode


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--tiny", action="store_true", help="one run over the test fixture: seconds"
    )
    args = parser.parse_args(argv)
    runs, command = RUNS, [sys.executable, "-m", "tools"]
    if args.tiny:
        runs, command = 1, [*command, "--root", "tests/fixtures/minirepo"]
    print(machine_line())
    timings = [timed([*command, "check"]) for _ in range(runs)]
    seconds = statistics.median(t for t, _ in timings)
    drift = not all(rc == 0 for _, rc in timings)
    print(
        ratio_line(
            f"python -m tools check{' (fixture)' * args.tiny}, median of {runs}",
            seconds,
            TARGET_S,
            "s",
            "check found drift in this tree" if drift else "",
        )
    )


if __name__ == "__main__":
    main()
