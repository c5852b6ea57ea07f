"""`python -m tools results`: rerun the chapters' reference runs into results/ (SPEC §7).

Each declared run is the learner's own command, `python SCRIPT FLAGS --out TEMP`, started from
the repo root. Only when every selected run succeeded are their folders
results/<slug>/<run>/ replaced (metrics.json, provenance.json and the files the run's `keep:`
lists) and, with --tier, their rows of results/wallclock.csv. A failure writes nothing.

Which code a run used is found by static import analysis of the script, followed through every
repo module it reaches (`tools.results_imports`); see there for why.
"""

import csv
import io
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from tools import results_store
from tools.chapter import SLUG, Chapter
from tools.check import check_tangled
from tools.errors import UserError, UserErrors
from tools.results_imports import local_modules
from tools.tangle import load_chapters
from tools.writer import Transaction

PACKAGES = ["torch", "numpy", "mujoco", "lerobot", "onnxruntime"]
LOG_TAIL_LINES = 20
# One run per core. A run may itself use several threads (torch starts one per core), so runs in
# parallel compete for the CPU: fine for regenerating metrics, wrong for timing. Hence --tier
# (which records wall-clock) runs one at a time.
THREADS_PER_RUN = 1


@dataclass
class Run:
    chapter: Chapter
    name: str
    script: str  # repo-relative path of the tangled script
    flags: list[str]
    keep: list[str]
    out: Path = None  # the run's --out (a temp dir)
    log: Path = None
    code: dict = field(default_factory=dict)  # fingerprints taken before the run started
    wall_s: float = 0.0

    @property
    def label(self) -> str:
        return f"{self.chapter.slug}/{self.name}"

    @property
    def folder(self) -> str:
        return f"results/{self.chapter.slug}/{self.name}"

    def argv(self) -> list[str]:
        return ["python", self.script, *self.flags, "--out", str(self.out)]

    def learner_command(self) -> str:
        """The command as a learner types it from the repo root (its --out names the results folder)."""
        return shlex.join(["python", self.script, *self.flags, "--out", self.folder])


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))  # the cores this process may use (containers limit this)
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def default_jobs() -> int:
    return max(1, available_cores() // THREADS_PER_RUN)


def results(root: Path, chapter_slug: str | None = None, run_names: list[str] | None = None,
            jobs: int | None = None, tier: str | None = None) -> int:
    if tier is not None and not SLUG.match(tier):
        raise UserError("--tier", None, f"{tier!r} is not a tier name (e.g. cpu-laptop, t4)")
    if tier is not None and jobs not in (None, 1):
        raise UserError("--jobs", None, "--tier records each run's wall-clock time, and runs in parallel slow each "
                        "other down; use --jobs 1 (the default with --tier)")
    jobs = 1 if tier is not None else (default_jobs() if jobs is None else jobs)
    if jobs < 1:
        raise UserError("--jobs", None, f"must be at least 1, not {jobs}")
    runs = select_runs(root, chapter_slug, run_names)
    if not runs:
        print("results: no chapter declares a run (zero2robot.runs)")
        return 0
    for run in runs:
        run.code = fingerprints(root, run)
    workdir = Path(tempfile.mkdtemp(prefix="zero2robot-results-"))
    failed = execute(root, runs, workdir, jobs)
    if failed:
        for run, message in failed:
            print_log_tail(run)
            print(f"error: {run.label}: {message} (full log: {run.log}); nothing written", file=sys.stderr)
        return 1
    commit(root, runs, tier)  # raises UserError (nothing written) if a run's output is unusable
    shutil.rmtree(workdir, ignore_errors=True)
    return 0


def select_runs(root: Path, chapter_slug: str | None, run_names: list[str] | None) -> list[Run]:
    """The declared runs to do; an unknown slug or run name, or a tangled script out of date, is an error."""
    every = load_chapters(root)
    chapters = [c for c in every if c.slug and c.runs]
    if chapter_slug is not None:
        known = {c.slug for c in every if c.slug}
        if chapter_slug not in known:
            raise UserError("--chapter", None, f"no chapter has slug {chapter_slug!r} (slugs: "
                            f"{', '.join(sorted(known)) or 'none'})")
        chapters = [c for c in chapters if c.slug == chapter_slug]
        if not chapters:
            raise UserError("--chapter", None, f"chapter {chapter_slug} declares no runs (zero2robot.runs)")
    declared = {name for c in chapters for name in c.runs}
    for name in run_names or []:
        if name not in declared:
            raise UserError("--run", None, f"no run named {name!r} in {chapter_slug or 'any chapter'} (declared: "
                            f"{', '.join(sorted(declared)) or 'none'})")
    runs, errors = [], []
    for chapter in chapters:
        for name, spec in chapter.runs.items():
            if run_names and name not in run_names:
                continue
            try:
                flags = shlex.split(spec.get("flags", ""))
            except ValueError as error:
                raise UserError(chapter.rel, None, f"run {name}: flags {spec['flags']!r} do not parse ({error})")
            if any(flag == "--out" or flag.startswith("--out=") for flag in flags):
                raise UserError(chapter.rel, None, f"run {name}: flags must not give --out (the results command "
                                "sets it)")
            runs.append(Run(chapter, name, chapter.run_script(name), flags, list(spec.get("keep", []))))
        if any(r.chapter is chapter for r in runs):
            errors += [UserError(chapter.rel, None, f"its code and its tangled files differ, so a run would not "
                                 f"use the chapter's code: {failure}") for failure in check_tangled(root, chapter)]
    if errors:
        raise UserErrors(errors)
    return runs


def fingerprints(root: Path, run: Run) -> dict[str, str]:
    try:
        return results_store.code_fingerprints(root, local_modules(root, run.script))
    except SyntaxError as error:
        raise UserError(error.filename or run.script, error.lineno, f"not valid Python ({error.msg})")


def execute(root: Path, runs: list[Run], workdir: Path, jobs: int) -> list[tuple[Run, str]]:
    """Run up to `jobs` at once, one line per start and finish. After a failure nothing new starts
    and the runs still going are stopped. Returns (run, message) for each failed run."""
    print(f"results: {len(runs)} run(s), {min(jobs, len(runs))} at a time; logs under {workdir}", flush=True)
    waiting, going, failed, done = list(runs), {}, [], 0
    try:
        while waiting or going:
            while waiting and len(going) < jobs and not failed:
                run = waiting.pop(0)
                going[run.label] = (run, start(root, run, workdir), time.monotonic())
                print(f"[start] {run.label}: {shlex.join(run.argv())}", flush=True)
            if failed and not going:
                break
            time.sleep(0.05)
            for label, (run, process, started) in list(going.items()):
                if process.poll() is None:
                    continue
                del going[label]
                run.wall_s = time.monotonic() - started
                done += 1
                if process.returncode != 0:
                    failed.append((run, f"`{shlex.join(run.argv())}` exited with status {process.returncode}"))
                    print(f"[FAILED {done}/{len(runs)}] {run.label} after {run.wall_s:.1f} s", flush=True)
                elif not (run.out / "metrics.json").is_file():
                    failed.append((run, f"`{shlex.join(run.argv())}` wrote no metrics.json to its --out"))
                    print(f"[FAILED {done}/{len(runs)}] {run.label}: no metrics.json", flush=True)
                else:
                    print(f"[done {done}/{len(runs)}] {run.label} in {run.wall_s:.1f} s", flush=True)
            if failed:
                stop(going)
    except KeyboardInterrupt:
        stop(going)
        raise UserError("results", None, "interrupted; nothing written")
    return failed


def start(root: Path, run: Run, workdir: Path) -> subprocess.Popen:
    base = workdir / run.chapter.slug / run.name
    run.out, run.log = base / "out", base / "run.log"
    run.out.mkdir(parents=True)
    with run.log.open("wb") as log:  # the child keeps its own copy of the file descriptor
        return subprocess.Popen([sys.executable, *run.argv()[1:]], cwd=root,  # `python` is this venv's
                                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)  # its own process group, so stop() reaches its children


def stop(going: dict) -> None:
    for run, process, _ in going.values():
        try:
            os.killpg(process.pid, 15)  # SIGTERM to the run and whatever it started
        except (ProcessLookupError, PermissionError):
            pass
    for run, process, _ in going.values():
        process.wait()
        print(f"[stopped] {run.label}", flush=True)
    going.clear()


def print_log_tail(run: Run) -> None:
    lines = run.log.read_text(encoding="utf-8", errors="replace").splitlines()[-LOG_TAIL_LINES:]
    print(f"--- last {len(lines)} line(s) of the log of {run.label} ---", file=sys.stderr)
    for line in lines:
        print(f"    {line}", file=sys.stderr)


def commit(root: Path, runs: list[Run], tier: str | None) -> None:
    """Check every run's output, stage every folder, then swap them in and update wallclock.csv."""
    staged = []
    try:
        for run in runs:
            staged.append(stage(root, run))  # raises UserError on output that cannot be committed
        wallclock = updated_wallclock(root, runs, tier) if tier else None
    except BaseException:
        for folder in staged:
            shutil.rmtree(folder, ignore_errors=True)
        raise
    for run, folder in zip(runs, staged):
        swap_in(folder, root / run.folder)
        print(f"wrote: {run.folder}/ ({', '.join(sorted(p.name for p in (root / run.folder).iterdir()))})")
    if wallclock is not None:
        transaction = Transaction(root)
        transaction.write(Path("results/wallclock.csv"), wallclock)
        transaction.commit()
        print(f"wrote: results/wallclock.csv ({len(runs)} measured row(s) for tier {tier})")


def stage(root: Path, run: Run) -> Path:
    """results/<slug>/.<run>.staging-*/ holding what the run's folder will hold; the caller swaps it in."""
    metrics_text = (run.out / "metrics.json").read_text(encoding="utf-8")
    try:
        if not isinstance(json.loads(metrics_text), dict):
            raise ValueError("not a JSON object")
    except ValueError as error:
        raise UserError(f"{run.label}", None, f"the run's metrics.json is not a JSON object ({error}); nothing written")
    for kept in run.keep:
        if not (run.out / kept).is_file():
            raise UserError(run.chapter.rel, None, f"run {run.name} declares keep: {kept}, but the run wrote no "
                            "such file to its --out; nothing written")
    now = fingerprints(root, run)
    if now != run.code:
        changed = sorted(set(now.items()) ^ set(run.code.items()))
        raise UserError(changed[0][0], None, f"changed while {run.label} was running, so its results would not "
                        "match any one version of the code; rerun; nothing written")
    provenance = provenance_of(run)
    assert not results_store.stale_code(root, provenance)  # what the checker will read, fresh by construction
    parent = root / "results" / run.chapter.slug
    parent.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix=f".{run.name}.staging-", dir=parent))  # same filesystem: renames work
    (folder / "metrics.json").write_text(metrics_text, encoding="utf-8")
    (folder / "provenance.json").write_text(json.dumps(provenance, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    for kept in run.keep:
        (folder / kept).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(run.out / kept, folder / kept)
    os.chmod(folder, 0o755)  # mkdtemp makes it private
    return folder


def swap_in(staged: Path, target: Path) -> None:
    """Replace the folder `target` by `staged` with two renames (hand-written: the standard library has
    no atomic directory exchange). The results are at any moment either the old or the new ones."""
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.old-{os.getpid()}-{time.time_ns()}")
        os.replace(target, old)
    os.replace(staged, target)
    if old is not None:
        shutil.rmtree(old)


def provenance_of(run: Run) -> dict:
    return {
        "command": run.learner_command(),
        "flags": run.flags,
        "code": run.code,
        "packages": package_versions(),
        "machine": machine(),
        "wall_time_s": round(run.wall_s, 2),
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        **({"kept": run.keep} if run.keep else {}),
    }


def package_versions() -> dict:
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def machine() -> dict:
    """What the run ran on, without naming the host."""
    return {"system": platform.system(), "arch": platform.machine(), "processor": processor(),
            "cpus": available_cores(), "torch_threads_default": torch_threads()}


def processor() -> str:
    name = platform.processor()
    if name and name != platform.machine():
        return name
    try:  # on Linux platform.processor() is often empty; the CPU model is in /proc/cpuinfo
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return name


def torch_threads() -> int | None:
    """torch's default intra-op thread count here (a script that sets its own is not seen)."""
    try:
        import torch
    except ImportError:
        return None
    return torch.get_num_threads()


def short_machine() -> str:
    return f"{platform.machine()}, {available_cores()} cpus"


def updated_wallclock(root: Path, runs: list[Run], tier: str) -> str:
    """wallclock.csv's text with one measured row per run for `tier`; every other row kept as it is."""
    rows = results_store.read_wallclock(root)  # validates the file as it is
    date = datetime.now(timezone.utc).strftime("%Y-%m-%d")
    for run in runs:
        # Rounded to 0.01 min, but never 0.00: a measured row needs minutes > 0.
        minutes = max(0.01, round(run.wall_s / 60, 2))
        row = {"chapter": run.chapter.slug, "run": run.name, "tier": tier, "status": "measured",
               "minutes": f"{minutes:.2f}", "machine": short_machine(), "date": date}
        key = (row["chapter"], row["run"], row["tier"])
        at = next((i for i, r in enumerate(rows) if (r["chapter"], r["run"], r["tier"]) == key), None)
        if at is None:
            rows.append(row)
        else:
            rows[at] = row
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=results_store.WALLCLOCK_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return text.getvalue()
