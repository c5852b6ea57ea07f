"""What the suite costs: every test's time from pytest's own durations, summed by area
(the folder under tests/: tools, curriculum, book, web, setup, ...) and by chapter (a
test whose node id names one, as `ch1.1`, `ch1_2` or `ch1.2_chunking`), and the slowest
tests.

`pytest --cost-report=PATH` (tests/conftest.py) writes PATH, a JSON of each test's
setup, call and teardown seconds, and prints the summary; `make test` writes
_build/test-artifacts/test-cost.json and `make test-cost` prints it again:

    python tests/cost_report.py _build/test-artifacts/test-cost.json [--top 10]

A test's time includes the fixtures it set up first (a module's or session's shared
fixture counts once, for the test that built it). Under pytest-xdist the times of all
workers add up, so the total is more than the suite's wall time, which is printed too.
"""

import argparse
import json
import re
import sys
from collections import defaultdict
from pathlib import Path

PHASES = ("setup", "call", "teardown")
CHAPTER = re.compile(r"ch(\d+)[._](\d+)")
NO_CHAPTER = "(no one chapter)"


def area(nodeid: str) -> str:
    """The folder under tests/ (`tests/tools/test_x.py::t` -> tools); `(top)` for a file
    in tests/ itself."""
    parts = nodeid.split("::", 1)[0].split("/")
    return parts[1] if len(parts) > 2 else "(top)"


def chapter(nodeid: str) -> str:
    found = CHAPTER.search(nodeid)
    return f"ch{found[1]}.{found[2]}" if found else NO_CHAPTER


def seconds(phases: dict) -> float:
    return sum(phases.get(phase, 0.0) for phase in PHASES)


def summary(data: dict, top: int = 10) -> str:
    """The report: totals by area and by chapter (most expensive first), then the TOP
    slowest tests."""
    tests = {nodeid: seconds(phases) for nodeid, phases in data["tests"].items()}
    total = sum(tests.values())
    lines = [
        f"test cost: {len(tests)} tests, {total:.1f} s of test time"
        + (
            f" on {data['workers']} worker(s), {data['wall_s']:.1f} s wall"
            if data.get("wall_s") is not None
            else ""
        )
    ]
    for title, key in (("by area", area), ("by chapter", chapter)):
        sums, counts = defaultdict(float), defaultdict(int)
        for nodeid, spent in tests.items():
            sums[key(nodeid)] += spent
            counts[key(nodeid)] += 1
        lines.append(f"{title}:")
        for name, spent in sorted(sums.items(), key=lambda kv: (-kv[1], kv[0])):
            share = 100 * spent / total if total else 0.0
            lines.append(
                f"  {name:<18} {spent:8.1f} s {share:5.1f} %  {counts[name]:5d} tests"
            )
    lines.append(f"the {min(top, len(tests))} slowest tests (setup + call + teardown):")
    slowest = sorted(tests.items(), key=lambda kv: (-kv[1], kv[0]))[:top]
    lines += [f"  {spent:8.1f} s  {nodeid}" for nodeid, spent in slowest]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("path", type=Path, help="a JSON that --cost-report wrote")
    parser.add_argument("--top", type=int, default=10, help="how many slowest tests")
    args = parser.parse_args(argv)
    if not args.path.is_file():
        print(
            f"error: {args.path}: no such file; fix: make test (or pytest"
            f" --cost-report={args.path} ...) writes it",
            file=sys.stderr,
        )
        return 1
    print(summary(json.loads(args.path.read_text()), args.top))
    return 0


if __name__ == "__main__":
    sys.exit(main())
