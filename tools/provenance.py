"""Provenance: what produced a results folder, written once and judged against the code
now.

The one home of:
- where a run's files live: `run_folder(slug, run)` is results/<slug>/<run>;
- what a run used: `closure` and `run_fingerprints` (the import walk of tools/imports.py
  over the run's scripts, and the fingerprints of tools/fingerprint.py; the datasets it
  reads are tools/inputs.py's);
- the writer: `provenance_of` (the record) and `provenance_file` (its bytes, checked
  fresh);
- the reader and the judge: `read_provenance`, `problems` (code, data and artifacts) and
  `declaration_problems` (the record against the chapter's declaration now);
- staleness: `stale(root, slug, run)`, the files behind it (`stale_files`) and the mark
  the page and the notebook put after a stale value (`STALE_NOTE`);
- what must run again: `rerun_reason`, the first thing the drift check would hold
  against a run's results (or that there are none yet), for `tools results --stale`.

The format of provenance.json is tools/README.md's "Results provenance".
"""

import json
import os
import platform
import shlex
import stat
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

from tools import consistency
from tools.chapter import Chapter, run_script, run_uses
from tools.errors import UserError, read_text
from tools.fingerprint import (
    artifact_fingerprint,
    code_fingerprints,
    data_fingerprints,
    file_fingerprint,
    semantic_fingerprint,
)
from tools.imports import data_files, local_modules
from tools.inputs import input_fingerprint

RESULTS = "results"
WALLCLOCK = f"{RESULTS}/wallclock.csv"
PACKAGES = ["torch", "numpy", "mujoco", "lerobot", "onnxruntime"]
# The page and the notebook mark a stale value with this.
STALE_NOTE = "stale: the code changed since this run"


def slug_folder(slug: str) -> str:
    """results/<slug>: a chapter's (or result set's) runs, repo-relative."""
    return f"{RESULTS}/{slug}"


def run_folder(slug: str, run: str) -> str:
    """results/<slug>/<run>: one run's metrics.json, provenance.json and kept files,
    repo-relative."""
    return f"{slug_folder(slug)}/{run}"


def learner_command(script: str, flags: list[str], slug: str, run: str) -> str:
    """A run's command as a learner types it from the repo root, as provenance.json
    records it (its --out names the run's folder, so it reproduces the folder)."""
    return shlex.join(["python", script, *flags, "--out", run_folder(slug, run)])


# --- what a run used ------------------------------------------------------------------


def closure(
    root: Path, scripts: list[str], memo: dict | None = None
) -> tuple[list, list]:
    """(code files, data files) of scripts run together: each script, every repo module
    it imports, and the data files those modules name (tools/imports.py). Raises
    SyntaxError.
    """
    modules = sorted(
        {m for script in scripts for m in local_modules(root, script, memo)}
    )
    return modules, data_files(root, modules)


def run_fingerprints(root: Path, scripts: list[str], label: str) -> tuple[dict, dict]:
    """(code, data files) fingerprints of a run's closure, as provenance.json records
    them."""
    for script in scripts:
        if not (root / script).is_file():
            raise UserError(
                script,
                None,
                f"the script of run {label} does not exist; fix: its chapter's "
                "zero2robot.runs, or `python -m tools tangle`",
            )
    try:
        code, data = closure(root, scripts)
        return code_fingerprints(root, code), data_fingerprints(root, data)
    except SyntaxError as error:
        raise UserError(
            error.filename or scripts[0],
            error.lineno,
            f"not valid Python ({error.msg})",
        ) from None


# --- the writer -----------------------------------------------------------------------


def provenance_of(
    *,
    script: str,
    flags: list[str],
    slug: str,
    run: str,
    code: dict,
    data: dict,
    artifacts: dict,
    uses: list[str],
    keep: list[str],
    wall_s: float,
    remote: dict | None = None,
    inputs: dict | None = None,
) -> dict:
    """The one provenance record: what produced a results folder, and the sha256 of each
    file in it. REMOTE: a cluster run's worker `packages`, `machine` and `ran_on` (no
    check reads ran_on); without it, this process's."""
    return {
        "command": learner_command(script, flags, slug, run),
        "flags": flags,
        "code": code,
        "data_files": data,
        **({"inputs": inputs} if inputs else {}),
        "artifacts": artifacts,
        **({"uses": uses} if uses else {}),
        **(remote or {"packages": package_versions(), "machine": machine()}),
        "wall_time_s": round(wall_s, 2),
        "date": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        **({"kept": keep} if keep else {}),
    }


def provenance_file(root: Path, provenance: dict) -> bytes:
    """provenance.json's bytes, refused (UserError, nothing written) unless every code
    and data file it records is as it is on disk now, so the checker reads it as
    fresh."""
    changed = stale_files(root, provenance)
    if changed:
        rel, recorded, now = changed[0]
        raise UserError(
            rel,
            None,
            f"recorded as {recorded[:22]} but it is now {now[:22]} (changed while the"
            " results were being written?); rerun; nothing written",
        )
    return (json.dumps(provenance, indent=2, sort_keys=True) + "\n").encode("utf-8")


def available_cores() -> int:
    try:
        # the cores this process may use (containers limit this)
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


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
    return {
        "system": platform.system(),
        "arch": platform.machine(),
        "processor": processor(),
        "cpus": available_cores(),
        "torch_threads_default": torch_threads(),
    }


def short_machine() -> str:
    """The machine in one line, for wallclock.csv's `machine` column and the page beside
    each measured time: architecture, cores and the processor's model (two 2-core
    machines can differ by a factor of two or more in how fast they train)."""
    return consistency.machine_line(
        {
            "arch": platform.machine(),
            "cpus": available_cores(),
            "processor": processor(),
        }
    )


def processor() -> str:
    name = platform.processor()
    if name and name != platform.machine():
        return name
    # on Linux platform.processor() is often empty; the CPU model is in /proc/cpuinfo
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return name


def torch_threads() -> int | None:
    """torch's default intra-op thread count here (a script that sets its own is not
    seen)."""
    try:
        import torch
    except ImportError:
        return None
    return torch.get_num_threads()


# --- the reader -----------------------------------------------------------------------


def read_provenance(folder: Path, rel: str) -> dict:
    """A results folder's provenance.json as a dict; raises UserError naming what is
    wrong."""
    path = folder / "provenance.json"
    if not path.is_file():
        raise UserError(
            f"{rel}/provenance.json",
            None,
            "missing, so nothing says what produced these results",
        )
    try:
        provenance = json.loads(read_text(path, f"{rel}/provenance.json"))
    except json.JSONDecodeError as error:
        raise UserError(
            f"{rel}/provenance.json", error.lineno, f"not valid JSON ({error.msg})"
        ) from None
    except ValueError as error:  # an integer of more than 4300 digits
        raise UserError(
            f"{rel}/provenance.json", None, f"not readable ({error})"
        ) from None
    if not isinstance(provenance, dict):
        raise UserError(f"{rel}/provenance.json", 1, "must be a JSON object")
    return provenance


def written_by_us(folder: Path) -> bool:
    """A results folder `tools results` wrote: its provenance.json names a command and
    code."""
    try:
        provenance = json.loads(
            (folder / "provenance.json").read_text(encoding="utf-8")
        )
    except (OSError, ValueError):
        return False
    return (
        isinstance(provenance, dict)
        and isinstance(provenance.get("command"), str)
        and "code" in provenance
    )


def recorded_wall_time(root: Path, slug: str, run: str) -> float:
    """The wall time the run's provenance.json records; 0.0 when there is none."""
    path = root / run_folder(slug, run) / "provenance.json"
    try:
        seconds = float(json.loads(path.read_text(encoding="utf-8"))["wall_time_s"])
        return seconds if seconds > 0 else 0.0
    except (OSError, ValueError, KeyError, TypeError):
        return 0.0


def folder_entries(folder: Path) -> dict[str, str]:
    """Everything under FOLDER, without following links: {relative path: "file" | "link"
    | "special file"} (folders themselves are walked, not listed). A link is listed and never entered, so a
    linked folder cannot hide files from the artifact check."""
    found = {}
    for here, subfolders, files in os.walk(folder):
        for name in [*subfolders, *files]:
            path = Path(here) / name
            mode = path.lstat().st_mode
            rel = path.relative_to(folder).as_posix()
            if stat.S_ISLNK(mode):
                found[rel] = "link"
            elif stat.S_ISREG(mode):
                found[rel] = "file"
            elif not stat.S_ISDIR(mode):
                found[rel] = "special file"
    return found


# --- the judge ------------------------------------------------------------------------


def stale_files(root: Path, provenance: dict) -> list[tuple[str, str, str]]:
    """(file, recorded, now) for every recorded file that changed since the run.

    provenance["code"] holds Python files (semantic fingerprints: comments don't count);
    provenance["data_files"] the data files the code reads (text fingerprints);
    provenance["inputs"] the datasets and files the run read (tools/inputs.py),
    compared where each is here: a clone without outputs/ cannot say, and says nothing.
    """
    changed, root = [], root.resolve()
    for key, fingerprint_of in (
        ("code", lambda p: semantic_fingerprint(p.read_text(encoding="utf-8"))),
        ("data_files", file_fingerprint),
        ("inputs", None),
    ):
        recorded_files = provenance.get(key) or {}
        if not isinstance(recorded_files, dict):
            changed.append(
                (
                    "provenance.json",
                    str(recorded_files),
                    f"{key}: a mapping of repo path -> fingerprint",
                )
            )
            continue
        for rel, recorded in recorded_files.items():
            path = (root / str(rel)).resolve()
            if not path.is_relative_to(root):
                changed.append((str(rel), str(recorded), "outside the repo"))
                continue
            if fingerprint_of is None:  # an input: judged where it is here
                if path.exists() and input_fingerprint(path) != recorded:
                    changed.append((str(rel), str(recorded), input_fingerprint(path)))
                continue
            try:
                now = fingerprint_of(path) if path.is_file() else "missing"
            # ValueError: undecodable bytes or a NUL byte
            except (
                SyntaxError,
                ValueError,
            ):
                now = "unparseable"
            if now != recorded:
                changed.append((str(rel), str(recorded), now))
    return changed


def artifact_problems(folder: Path, provenance: dict) -> list[str]:
    """What does not match provenance["artifacts"] (file name -> sha256 of its bytes) in
    a results folder: a recorded file changed or missing, or a file in the folder that
    nothing recorded.
    """
    artifacts = provenance.get("artifacts")
    if not isinstance(artifacts, dict) or "metrics.json" not in artifacts:
        return [
            "records no artifact fingerprints (artifacts: {FILE: sha256}, metrics.json"
            " included)"
        ]
    problems = []
    for name, recorded in sorted(artifacts.items()):
        path = folder / str(name)
        if not path.is_file() or not path.resolve().is_relative_to(folder.resolve()):
            problems.append(f"{name} is recorded but missing")
        elif artifact_fingerprint(path) != recorded:
            problems.append(
                f"{name} is {artifact_fingerprint(path)[:17]}…, not the"
                f" {str(recorded)[:17]}… the run wrote (edited after the run?)"
            )
    for name, kind in sorted(folder_entries(folder).items()):
        if kind != "file":
            problems.append(
                f"{name} is a {kind}: results are plain files inside the repo"
            )
        elif name != "provenance.json" and name not in artifacts:
            problems.append(
                f"{name} is not an artifact of the run (not in provenance.json's"
                " artifacts)"
            )
    return problems


def problems(root: Path, folder: Path, provenance: dict) -> list[str]:
    """Every reason the results in FOLDER are not what its provenance says: stale code
    or data, edited files."""
    return [
        f"stale: {file} recorded {recorded[:22]} but it is now {now[:22]}"
        for file, recorded, now in stale_files(root, provenance)
    ] + artifact_problems(folder, provenance)


def stale(root: Path, slug: str | None, run: str, cache: dict | None = None) -> bool:
    """True unless the run's provenance.json reads, all the code and data it records is
    unchanged, and its files are the ones the run wrote (`python -m tools check` says
    why). CACHE ({(slug, run): bool}, kept by the caller for one look at an unchanging
    tree) remembers it.
    """
    cache = {} if cache is None else cache
    if (slug, run) not in cache:
        folder = root / run_folder(slug, run)
        try:
            provenance = read_provenance(folder, run_folder(slug, run))
        except UserError:
            cache[slug, run] = True
        else:
            cache[slug, run] = bool(problems(root, folder, provenance))
    return cache[slug, run]


def rerun_reason(root: Path, chapter: Chapter, run: str, closures: dict) -> str | None:
    """Why CHAPTER's run RUN must run again before its results can be used (none yet,
    a provenance.json that does not read, or the first problem the drift check finds
    with them: `declaration_problems`, then `problems`), or None when they are fresh.
    CLOSURES as for `declaration_problems`."""
    rel = run_folder(chapter.slug, run)
    folder = root / rel
    if not folder.exists():
        return "not yet run"
    try:
        record = read_provenance(folder, rel)
    except UserError as error:
        return str(error)
    found = (
        declaration_problems(root, chapter, run, record, closures)
        + consistency.record_problems(record)
        + problems(root, folder, record)
    )
    return found[0] if found else None


def declaration_problems(
    root: Path, chapter: Chapter, run: str, provenance: dict, closures: dict
) -> list[str]:
    """How a run's provenance differs from what the chapter declares now and what its
    code uses: the command and flags, `uses:`, the files `keep:` lists, and the code and
    data files of the script's import closure (tools/imports.py), each in both
    directions. CLOSURES is a dict the caller keeps for one look at an unchanging tree
    (many runs share a script)."""
    script, uses = run_script(chapter, run), run_uses(chapter, run)
    spec = chapter.runs[run]
    try:
        flags = shlex.split(spec.get("flags", ""))
    except ValueError as error:  # an unbalanced quote: `tools results` refuses it too
        return [
            f"{chapter.rel} declares flags {spec.get('flags')!r} that do not parse"
            f" ({error})"
        ]
    command = learner_command(script, flags, chapter.slug, run)
    found = []
    if provenance.get("flags") != flags or provenance.get("command") != command:
        found.append(
            f"records the command {provenance.get('command')!r}, but {chapter.rel}"
            f" declares {command!r} (flags {spec.get('flags', '')!r})"
        )
    if provenance.get("uses", []) != uses:
        found.append(
            f"records uses {provenance.get('uses', [])} but the chapter declares {uses}"
        )
    artifacts = provenance.get("artifacts")
    if isinstance(artifacts, dict):
        kept, declared = set(artifacts) - {"metrics.json"}, set(spec.get("keep", []))
        found += [
            f"holds {name}, which the run's keep: no longer lists"
            for name in sorted(kept - declared)
        ]
        found += [
            f"does not hold {name}, which keep: lists"
            for name in sorted(declared - kept)
        ]
    key = (script, tuple(uses))
    if key not in closures:
        try:
            # where each imported name was found, for every run of this look
            closures[key] = closure(
                root, [script, *uses], closures.setdefault("names", {})
            )
        # unparseable code is stale code, reported elsewhere
        except (
            SyntaxError,
            UserError,
        ):
            closures[key] = None
    code = provenance.get("code")
    if not (isinstance(code, dict) and code):
        found.append("records no code fingerprints")
    elif closures[key] is not None:
        for field, wanted in zip(("code", "data_files"), closures[key], strict=True):
            recorded = provenance.get(field)
            recorded = set(recorded) if isinstance(recorded, dict) else set()
            found += [
                f"{field} does not record {rel}, which the run's script imports or"
                " reads"
                for rel in wanted
                if rel not in recorded
            ]
            found += [
                f"{field} records {rel}, which the run's script no longer imports or"
                " reads"
                for rel in sorted(recorded - set(wanted))
            ]
    return found
