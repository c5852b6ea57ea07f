"""`python -m tools results`: rerun the chapters' reference runs into results/.

Each declared run is the learner's own command, `python SCRIPT FLAGS --out TEMP`,
started from the repo root. Each run that succeeds lands as soon as it ends: its folder
results/<slug>/<run>/ is replaced (metrics.json, provenance.json and the files the run's
`keep:` lists) and, with --tier, its row of results/wallclock.csv (tools/landing.py). A
failed run writes nothing, and nothing new starts after it; the runs that landed before
it stay, so `--stale` resumes a regeneration that failed or was interrupted.

This module selects the runs and runs them in the local pool (`--cluster`:
tools/cluster.py). Which code a run used is its closure (tools/provenance.py): static
import analysis of the script, followed through every repo module it reaches, and the
data files those modules name.
"""

import math
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from tqdm import tqdm

from tools import provenance, results
from tools.chapter import load_chapters, run_script, run_uses
from tools.errors import UserError, UserErrors
from tools.front_matter import SLUG
from tools.landing import Run, commit
from tools.tangle import check_tangled

LOG_TAIL_LINES = 20
# Each run is started by its keeper, which ends everything the run started when the run
# ends, when it is told to stop, and when this process dies (however it dies).
SUPERVISE = Path(__file__).with_name("supervise.py")
# On every run's PYTHONPATH: its sitecustomize reports which file each module came from.
RUN_SITE = Path(__file__).with_name("run_site")
# What stops `tools results` as Ctrl-C does (its runs stopped, what landed kept): a
# closed terminal (SIGHUP) and SIGTERM would otherwise end it at once.
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
# One run per core. A run may itself use several threads (torch starts one per core), so
# runs in parallel compete for the CPU: fine for regenerating metrics, wrong for timing.
# Hence --tier (which records wall-clock) runs one at a time.
THREADS_PER_RUN = 1


def default_jobs() -> int:
    return max(1, provenance.available_cores() // THREADS_PER_RUN)


def rerun(
    root: Path,
    chapter_slug: str | None = None,
    run_names: list[str] | None = None,
    jobs: int | None = None,
    tier: str | None = None,
    cluster: Callable[[Path, list[Run], Path], int] | None = None,
    stale_only: bool = False,
) -> int:
    """CLUSTER, when given, runs and lands the selected runs instead of the local pool
    (tools/cluster.py's rerun_on_cluster, bound to its address by the command line).
    STALE_ONLY keeps only the selected runs whose results are missing or out of date
    (`provenance.rerun_reason`), so an interrupted `make results` resumes where it
    stopped."""
    if cluster is not None and (tier is not None or jobs is not None):
        raise UserError(
            "--tier" if tier is not None else "--jobs",
            None,
            "not with --cluster: the cluster runs as many at once as its CPUs allow"
            " (each run asks for its `cpus:`), and its wall-clock times are not this"
            " machine's",
        )
    if tier is not None and not SLUG.match(tier):
        raise UserError(
            "--tier", None, f"{tier!r} is not a tier name (e.g. cpu-laptop, t4)"
        )
    if tier is not None and jobs not in (None, 1):
        raise UserError(
            "--jobs",
            None,
            "--tier records each run's wall-clock time, and runs in parallel slow each "
            "other down; use --jobs 1 (the default with --tier)",
        )
    jobs = 1 if tier is not None else (default_jobs() if jobs is None else jobs)
    if jobs < 1:
        raise UserError("--jobs", None, f"must be at least 1, not {jobs}")
    runs = select_runs(root, chapter_slug, run_names)
    if not runs:
        print("results: no chapter declares a run (zero2robot.runs)")
        return 0
    if stale_only:
        runs = only_stale(root, runs)
        if not runs:
            return 0
    refuse_foreign(root, runs)
    if tier is not None:
        # a damaged wallclock.csv is refused now, not after the runs
        results.read_wallclock(root)
    for run in runs:
        run.code, run.data = run.fingerprints(root)
        run.inputs = run.input_fingerprints(root)
        run.expected_s = provenance.recorded_wall_time(root, run.chapter.slug, run.name)
    workdir = Path(tempfile.mkdtemp(prefix="zero2robot-results-"))
    # SIGTERM and SIGHUP stop the runs as Ctrl-C does; a SIGKILL, which nothing can
    # catch, is seen by each run's keeper (tools/supervise.py), which ends the run
    previous = {s: signal.signal(s, signal.default_int_handler) for s in STOP_SIGNALS}
    try:
        if cluster is not None:
            return cluster(root, runs, workdir)
        failed, landed = execute(root, runs, workdir, jobs, tier)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if failed:
        for run, message, crashed in failed:
            if crashed:  # its log says why; an unusable output is said in one line
                print_log_tail(run)
            print(
                f"error: {run.label}: {message} (full log: {run.log}); not written",
                file=sys.stderr,
            )
        if landed:
            print(resume_line(runs, landed), file=sys.stderr)
        return 1
    shutil.rmtree(workdir, ignore_errors=True)
    return 0


def select_runs(
    root: Path, chapter_slug: str | None, run_names: list[str] | None
) -> list[Run]:
    """The declared runs to do; an unknown slug or run name, or a tangled script out of
    date, is an error."""
    every = load_chapters(root)
    chapters = [c for c in every if c.slug and c.runs]
    if chapter_slug is not None:
        known = {c.slug for c in every if c.slug}
        if chapter_slug not in known:
            raise UserError(
                "--chapter",
                None,
                f"no chapter has slug {chapter_slug!r} (slugs: "
                f"{', '.join(sorted(known)) or 'none'})",
            )
        chapters = [c for c in chapters if c.slug == chapter_slug]
        if not chapters:
            raise UserError(
                "--chapter",
                None,
                f"chapter {chapter_slug} declares no runs (zero2robot.runs)",
            )
    declared = {name for c in chapters for name in c.runs}
    for name in run_names or []:
        if name not in declared:
            raise UserError(
                "--run",
                None,
                f"no run named {name!r} in {chapter_slug or 'any chapter'} (declared: "
                f"{', '.join(sorted(declared)) or 'none'})",
            )
    runs, errors = [], []
    for chapter in chapters:
        for name, spec in chapter.runs.items():
            if run_names and name not in run_names:
                continue
            try:
                flags = shlex.split(spec.get("flags", ""))
            except ValueError as error:
                raise UserError(
                    chapter.rel,
                    None,
                    f"run {name}: flags {spec['flags']!r} do not parse ({error})",
                ) from None
            if any(flag == "--out" or flag.startswith("--out=") for flag in flags):
                raise UserError(
                    chapter.rel,
                    None,
                    f"run {name}: flags must not give --out (the results command"
                    " sets it)",
                )
            runs.append(
                Run(
                    chapter,
                    name,
                    run_script(chapter, name),
                    flags,
                    list(spec.get("keep", [])),
                    run_uses(chapter, name),
                    cpus=spec.get("cpus", 1),
                )
            )
        if any(r.chapter is chapter for r in runs):
            errors += [
                UserError(
                    chapter.rel,
                    None,
                    "its code and its tangled files differ, so a run would not "
                    f"use the chapter's code: {failure}",
                )
                for failure in check_tangled(root, chapter)
            ]
    if errors:
        raise UserErrors(errors)
    return runs


def only_stale(root: Path, runs: list[Run]) -> list[Run]:
    """The runs among RUNS that must run again, each said with why; the fresh ones
    counted in one line."""
    closures, stale = {}, []
    for run in runs:
        reason = provenance.rerun_reason(root, run.chapter, run.name, closures)
        if reason is not None:
            print(f"results: {run.label}: {reason}")
            stale.append(run)
    fresh = len(runs) - len(stale)
    print(
        f"results: {fresh} of {len(runs)} selected run(s) fresh, skipped; "
        + (f"{len(stale)} to rerun" if stale else "nothing to rerun")
    )
    return stale


def refuse_foreign(root: Path, runs: list[Run]) -> None:
    """Replace only what we made: an existing results folder without our provenance.json
    is refused."""
    for run in runs:
        target = root / run.folder
        if target.exists() and not (
            target.is_dir() and provenance.written_by_us(target)
        ):
            raise UserError(
                run.folder,
                None,
                "exists and was not written by `python -m tools results` (no "
                "provenance.json of ours); move it away, nothing was run",
            )


def execute(
    root: Path, runs: list[Run], workdir: Path, jobs: int, tier: str | None = None
) -> tuple[list[tuple[Run, str, bool]], int]:
    """Run up to `jobs` at once, longest first (`longest_first`), one line per start and
    finish (with an estimate of the time left), and a progress bar on a terminal. Each
    run that succeeds lands at once (`commit`), so an interruption loses only the runs
    still going. After a failure nothing new starts and the runs still going are
    stopped. Returns (run, message, whether it crashed) for each failed run, and how
    many landed."""
    say(
        f"results: {len(runs)} run(s), {min(jobs, len(runs))} at a time; logs under"
        f" {workdir}"
    )
    waiting, going, failed, done, landed = longest_first(runs), {}, [], 0, 0
    # disable=None: a bar only on a terminal; logs and tests get the lines alone
    with tqdm(
        total=len(runs), unit="run", file=sys.stdout, disable=None, dynamic_ncols=True
    ) as bar:
        try:
            while waiting or going:
                while waiting and len(going) < jobs and not failed:
                    run = waiting.pop(0)
                    going[run.label] = (
                        run,
                        start(root, run, workdir),
                        time.monotonic(),
                    )
                    say(f"[start] {run.label}: {shlex.join(run.argv())}", bar)
                if failed and not going:
                    break
                time.sleep(0.05)
                for label, (run, process, started) in list(going.items()):
                    if process.poll() is None:
                        continue
                    process.stdin.close()
                    del going[label]
                    run.wall_s = time.monotonic() - started
                    done += 1
                    bar.update(1)
                    if process.returncode != 0:
                        failed.append(
                            (
                                run,
                                (
                                    f"`{shlex.join(run.argv())}` exited with status"
                                    f" {process.returncode}"
                                ),
                                True,
                            )
                        )
                        say(
                            f"[FAILED {done}/{len(runs)}] {run.label} after"
                            f" {run.wall_s:.1f} s",
                            bar,
                        )
                    elif not (run.out / "metrics.json").is_file():
                        failed.append(
                            (
                                run,
                                (
                                    f"`{shlex.join(run.argv())}` wrote no metrics.json to"
                                    " its --out"
                                ),
                                True,
                            )
                        )
                        say(
                            f"[FAILED {done}/{len(runs)}] {run.label}: no metrics.json",
                            bar,
                        )
                    else:
                        try:
                            with tqdm.external_write_mode(file=sys.stdout):
                                commit(root, [run], tier)
                        except UserError as error:  # an unusable output: not written
                            failed.append((run, unusable(run, error), False))
                            say(f"[FAILED {done}/{len(runs)}] {run.label}", bar)
                            continue
                        landed += 1
                        left = (
                            time_left(runs, waiting, going, jobs)
                            if waiting or going
                            else None
                        )
                        say(
                            f"[done {done}/{len(runs)}] {run.label} in"
                            f" {run.wall_s:.1f} s"
                            + (f"; about {left} left" if left else ""),
                            bar,
                        )
                if going or waiting:
                    bar.set_postfix_str(
                        f"~{time_left(runs, waiting, going, jobs) or '?'} left",
                        refresh=False,
                    )
                if failed:
                    stop(going)
        except KeyboardInterrupt:
            stop(going)
            raise UserError(
                "results", None, f"interrupted; {resume_line(runs, landed)}"
            ) from None
    return failed, landed


def longest_first(runs: list[Run]) -> list[Run]:
    """RUNS in the order to start them: longest first by each run's last recorded wall
    time, so that no long run starts alone at the end while the other jobs sit idle
    (replayed on one measured `make results`, two at a time: 99.5 min became 96.3). A
    run never timed goes first, since it may be the longest; equals keep the declared
    order."""
    return sorted(runs, key=lambda run: -(run.expected_s or math.inf))


def unusable(run: Run, error: UserError) -> str:
    """The landing's refusal, said once: without the run's label, or the "nothing
    written" the caller says itself."""
    message = error.message if error.path == run.label else str(error)
    return message.removesuffix("; nothing written")


def resume_line(runs: list[Run], landed: int) -> str:
    """What an unfinished regeneration left, and how to finish it."""
    if not landed:
        return "nothing written"
    return (
        f"{landed} of {len(runs)} run(s) landed; `python -m tools results --stale` (with"
        " the same selection) runs the rest"
    )


def say(line: str, bar=None) -> None:
    """One line of the command's log; above the progress bar when there is one."""
    if bar is not None and not bar.disable:
        bar.write(line, file=sys.stdout)
    else:
        print(line, flush=True)


def time_left(
    runs: list[Run], waiting: list[Run], going: dict, jobs: int
) -> str | None:
    """About how long the remaining runs take: each run's last recorded wall time (or,
    for a run never timed, the mean of those known and of the runs done now), spread
    over the jobs."""
    known = [r.wall_s for r in runs if r.wall_s] + [
        r.expected_s for r in runs if r.expected_s and not r.wall_s
    ]
    if not known:
        return None
    typical = sum(known) / len(known)
    now = time.monotonic()
    work = sum(r.expected_s or typical for r in waiting)
    work += sum(
        max((r.expected_s or typical) - (now - started), 0.0)
        for r, _, started in going.values()
    )
    seconds = work / max(1, min(jobs, len(waiting) + len(going)))
    return f"{seconds / 60:.1f} min" if seconds >= 90 else f"{seconds:.0f} s"


def start(root: Path, run: Run, workdir: Path) -> subprocess.Popen:
    """The run's command under its keeper (tools/supervise.py), which exits as the run
    does once nothing the run started is left. The keeper's stdin is a pipe this
    process holds open: when this process dies, the keeper reads its end and ends the
    run."""
    base = workdir / run.chapter.slug / run.name
    run.out, run.log, run.imports = base / "out", base / "run.log", base / "imports"
    run.out.mkdir(parents=True)
    run.imports.mkdir()
    # the child keeps its own copy of the file descriptor
    with run.log.open("wb") as log:
        # its own session, so a signal to this process's group (Ctrl-C) reaches the
        # run only through stop()
        return subprocess.Popen(
            [sys.executable, "-I", str(SUPERVISE), sys.executable, *run.argv()[1:]],
            cwd=root,  # `python` is this venv's
            stdin=subprocess.PIPE,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env=run_environment(root, run.imports),
        )


def run_environment(root: Path, imports: Path) -> dict[str, str]:
    """The environment of a run started from checkout ROOT: this one's, but PYTHONPATH
    is ROOT (and RUN_SITE, whose sitecustomize reports each process's modules into
    IMPORTS). So `import curriculum` is ROOT's even where an editable install, or a
    PYTHONPATH of the caller's, points at another checkout; a caller's PYTHONPATH is
    not the run's."""
    environment = {
        name: value
        for name, value in os.environ.items()
        # which process is the run's own is the run's to say (tools/run_site), not a
        # caller's that is itself a run
        if name != "ZERO2ROBOT_IMPORTS_MAIN"
    }
    environment["PYTHONPATH"] = os.pathsep.join([str(root.resolve()), str(RUN_SITE)])
    environment["ZERO2ROBOT_IMPORTS"] = str(imports)
    return environment


def stop(going: dict) -> None:
    """SIGTERM to each run's keeper, which ends the run and whatever it started."""
    for _run, process, _ in going.values():
        try:
            os.kill(process.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    for run, process, _ in going.values():
        process.wait()
        process.stdin.close()
        print(f"[stopped] {run.label}", flush=True)
    going.clear()


def print_log_tail(run: Run) -> None:
    lines = run.log.read_text(encoding="utf-8", errors="replace").splitlines()[
        -LOG_TAIL_LINES:
    ]
    print(
        f"--- last {len(lines)} line(s) of the log of {run.label} ---", file=sys.stderr
    )
    for line in lines:
        print(f"    {line}", file=sys.stderr)
