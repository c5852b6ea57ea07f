"""Speed of the literate toolchain against its targets (issue 4), measured here and
printed.

    python benchmarks/bench_tools.py
    python benchmarks/bench_tools.py --tiny    # each figure once (one cold build, one rebuild)

Targets: `tangle --check` + the drift checker over the whole book < 1 s; a cold book
build < 60 s; a rebuild with no change < 10 s; `notebooks --check` (jupytext, every
chapter) < 2 s; `results --cluster` at an address where no Ray cluster answers (a port
nobody listens on, and one that answers but is not Ray) refused in its one line < 30 s,
where Ray alone would retry for minutes (tools/cluster.py's CONNECT_TIMEOUT_S and
INIT_DEADLINE_S; tests/tools/test_cluster.py asserts the line, not how soon). Each
figure is the median of several runs of the real command line (interpreter start-up
included; the refusals: one run each), next to its target as a ratio. The book builds
go to a temp dir, so the checkout's own _build is left alone.
"""

import argparse
import shutil
import socket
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


def refused(command: list[str], cwd: Path) -> float:
    """Seconds for COMMAND to fail as it should: exit 1 with one `error:` line."""
    start = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    lines = [x for x in done.stderr.splitlines() if x.startswith("error:")]
    if done.returncode != 1 or len(lines) != 1:
        sys.exit(
            f"not one refusal line (exit {done.returncode}): {' '.join(command)}\n"
            f"{done.stdout[-2000:]}{done.stderr[-2000:]}"
        )
    return elapsed


def unreachable_cluster(repo: Path, listening: bool) -> float:
    """Seconds for `results --cluster` to refuse a port on 127.0.0.1 where nobody
    listens (LISTENING false) or where something that is not Ray does."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        port = server.getsockname()[1]
        if listening:
            server.listen()
        else:
            server.close()
        command = [PY, "-m", "tools", "--root", str(repo), "results"]
        command += ["--chapter", "ch0-demo", "--run", "default"]
        return refused([*command, "--cluster", f"127.0.0.1:{port}"], ROOT)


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
    with tempfile.TemporaryDirectory(prefix="bench-cluster-") as scratch:
        repo = Path(scratch) / "repo"  # a copy: a run must never land in the fixture
        shutil.copytree(ROOT / "tests" / "fixtures" / "minirepo", repo)
        for listening, who in ((False, "nobody listens"), (True, "not Ray listens")):
            report(
                f"results --cluster refused where {who}",
                unreachable_cluster(repo, listening),
                30,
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
