"""Speed of `python -m tools check` on the committed tree against its target (issue 18):
< 1 s.

    python benchmarks/bench_check.py

The real command line (interpreter start-up included), median of 3 runs, with every
check it makes: tangled files, results against code, data, declarations and import
closures, every reference and claim, plots (compared by their seals, not drawn),
notebooks, wallclock.csv and orphans. A check that finds drift is still timed, and says
so next to the figure.
"""

import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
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


def main() -> None:
    runs = [timed([sys.executable, "-m", "tools", "check"]) for _ in range(RUNS)]
    seconds = statistics.median(t for t, _ in runs)
    verdict = (
        "" if all(rc == 0 for _, rc in runs) else "   (check found drift in this tree)"
    )
    print(
        f"{'python -m tools check, median of ' + str(RUNS):<56} {seconds:8.2f} s   "
        f"target < {TARGET_S:>4.0f} s   ratio {seconds / TARGET_S:5.2f}{verdict}"
    )


if __name__ == "__main__":
    main()
