"""Landing a results run: check every run's output, then replace its folder
results/<slug>/<run>/ (and, with --tier, its rows of results/wallclock.csv) in one
Transaction.

The one landing for both pools: the local one (tools/runs.py) and the cluster
(tools/cluster.py) fill in a `Run`, leave its --out on this machine and call `commit`.
The provenance it writes is tools/provenance.py's.
"""

import csv
import io
import json
import os
import sys
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path, PurePath

from tools import inputs, provenance, results
from tools.chapter import Chapter
from tools.errors import UserError
from tools.fingerprint import bytes_fingerprint
from tools.writer import Transaction, clean_leftovers, leftover


@dataclass
class Run:
    """One declared run as a pool does it (tools/runs.py locally, tools/cluster.py on
    Ray) and `commit` lands it."""

    chapter: Chapter
    name: str
    # repo path of the script (tangled, or a module the chapter names by path)
    script: str
    flags: list[str]
    keep: list[str]
    # repo paths of scripts the run starts itself
    uses: list[str] = field(default_factory=list)
    out: Path = None  # the run's --out (a temp dir)
    log: Path = None
    # where each of the run's processes reported the files of its modules
    # (tools/run_site); `foreign_imports` judges them
    imports: Path = None
    # the checkout the run ran in, if not this one (a cluster's shipped copy), as the
    # reports name it
    ran_in: str | None = None
    # fingerprints taken before the run started
    code: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)  # data files the code reads, likewise
    inputs: dict = field(default_factory=dict)  # datasets it reads, likewise
    expected_s: float = 0.0  # last recorded wall time, for the progress estimate
    wall_s: float = 0.0
    cpus: int = 1  # what the run asks a cluster for (its declaration's `cpus:`)
    # A run made on a cluster (tools/cluster.py): the worker's packages and machine, and
    # ran_on.
    remote: dict | None = None

    @property
    def label(self) -> str:
        return f"{self.chapter.slug}/{self.name}"

    @property
    def folder(self) -> str:
        return provenance.run_folder(self.chapter.slug, self.name)

    def argv(self) -> list[str]:
        return ["python", self.script, *self.flags, "--out", str(self.out)]

    def fingerprints(self, root: Path) -> tuple[dict, dict]:
        """(code, data files) fingerprints of the run's script, `uses:` and what they
        import."""
        return provenance.run_fingerprints(root, [self.script, *self.uses], self.label)

    def input_fingerprints(self, root: Path) -> dict:
        """The fingerprints of the dataset folders the run reads (its --data)."""
        return inputs.input_fingerprints(
            root, inputs.run_inputs(root, self.script, self.flags)
        )


def commit(root: Path, runs: list[Run], tier: str | None) -> None:
    """Check every run's output, then replace every run's folder (and wallclock.csv) in
    one Transaction."""
    report_leftovers(root, runs)
    transaction = Transaction(root)
    for run in runs:
        # raises UserError: nothing written
        transaction.replace_folder(Path(run.folder), folder_files(root, run))
    if tier:
        transaction.write(
            Path(provenance.WALLCLOCK), updated_wallclock(root, runs, tier)
        )
    transaction.commit()
    for run in runs:
        print(
            f"wrote: {run.folder}/"
            f" ({', '.join(sorted(transaction.folders[(root / run.folder).resolve()]))})"
        )
    if tier:
        print(
            f"wrote: {provenance.WALLCLOCK} ({len(runs)} measured row(s) for tier"
            f" {tier})"
        )


def report_leftovers(root: Path, runs: list[Run]) -> None:
    """Remove the staging folders an earlier, killed `tools results` left in the runs'
    results/<slug>/."""
    for parent in sorted({(root / run.folder).parent for run in runs}):
        removed, kept = clean_leftovers(parent)
        for path in removed:
            print(
                f"removed: {path.relative_to(root).as_posix()}/ (left by an interrupted"
                " `tools results`)"
            )
        for path in kept:
            print(
                f"note: {path.relative_to(root).as_posix()}/ holds the previous results"
                f" of {leftover(path)['target']!r} in its `old` folder (an interrupted"
                " `tools results` left it); move it back, or remove it",
                file=sys.stderr,
            )


def folder_files(root: Path, run: Run) -> dict[str, bytes]:
    """What results/<slug>/<run>/ will hold: metrics.json, the `keep:` files and
    provenance.json."""
    metrics = output_file(run, "metrics.json")
    try:
        if not isinstance(json.loads(metrics), dict):
            raise ValueError("not a JSON object")
    except ValueError as error:
        raise UserError(
            f"{run.label}",
            None,
            f"the run's metrics.json is not a JSON object ({error}); nothing written",
        ) from None
    # Imported here, in the caller only: a cluster worker imports this module inside the
    # shipped checkout, whose curriculum/ need not be this one.
    from curriculum.common.outputs import nonfinite

    bad = nonfinite(json.loads(metrics))
    if bad:
        raise UserError(
            run.label,
            None,
            f"metrics.json: {bad[0]} is {bad[1]} (not a finite number); nothing"
            " written",
        )
    kept_files = {kept: output_file(run, kept) for kept in run.keep}
    foreign = foreign_imports(run, root)
    if foreign:
        module, path = foreign[0]
        raise UserError(
            run.label,
            None,
            f"imported {module} from {path}, which is not in this checkout"
            f" ({run.ran_in or root.resolve()}): its results would be another"
            " checkout's code under this one's fingerprints (a sys.path edit, a .pth"
            " or editable install that goes first?); nothing written",
        )
    code, data = run.fingerprints(root)
    if (code, data) != (run.code, run.data):
        changed = sorted(
            set({**code, **data}.items()) ^ set({**run.code, **run.data}.items())
        )
        raise UserError(
            changed[0][0],
            None,
            f"changed while {run.label} was running, so its results would not "
            "match any one version of the code; rerun; nothing written",
        )
    read = run.input_fingerprints(root)
    if read != run.inputs:
        changed = sorted(set(read.items()) ^ set(run.inputs.items()))
        raise UserError(
            changed[0][0],
            None,
            f"changed while {run.label} was running, so its results would not rest on"
            " any one version of that data; rerun; nothing written",
        )
    files = {
        "metrics.json": metrics,
        **kept_files,
    }
    record = provenance.provenance_of(
        script=run.script,
        flags=run.flags,
        slug=run.chapter.slug,
        run=run.name,
        code=run.code,
        data=run.data,
        artifacts={name: bytes_fingerprint(data) for name, data in files.items()},
        uses=run.uses,
        keep=run.keep,
        wall_s=run.wall_s,
        remote=run.remote,
        inputs=run.inputs,
    )
    # what the checker will read: refused unless it reads as fresh
    files["provenance.json"] = provenance.provenance_file(root, record)
    return files


def foreign_imports(run: Run, root: Path) -> list[tuple[str, str]]:
    """(module, file) for each module of the checkout's packages (the top folders of
    the run's code: curriculum/, ...) that a process of the run imported from outside
    the checkout it ran in, from the reports of tools/run_site. A run whose own process
    reported nothing (it ended by os._exit or a signal) is refused: what it ran is not
    known."""
    if run.imports is None:
        raise UserError(
            run.label,
            None,
            "the run was started without its import"
            " report (tools/run_site); nothing written",
        )
    main = run.imports / "main.json"
    if not main.is_file():
        raise UserError(
            run.label,
            None,
            "the run's Python reported no imports (tools/run_site), as when it ends"
            " by os._exit, so which code it ran is not known; nothing written",
        )
    checkout = PurePath(run.ran_in or root.resolve())
    packages = {path.split("/")[0] for path in run.code if "/" in path}
    foreign = []
    for report in sorted(run.imports.glob("*.json")):
        try:
            modules = json.loads(report.read_text(encoding="utf-8"))["modules"]
        except (OSError, ValueError, KeyError, TypeError):
            raise UserError(
                run.label,
                None,
                f"a process of the run left a damaged import report ({report.name});"
                " nothing written",
            ) from None
        for module, file in sorted(modules.items()):
            if module.split(".")[0] in packages and not PurePath(file).is_relative_to(
                checkout
            ):
                foreign.append((module, file))
    return foreign


def output_file(run: Run, name: str) -> bytes:
    """The bytes of NAME (metrics.json or a `keep:` file) in the run's --out, a file the
    run wrote there. A symbolic link, the file itself or a folder on the way, is refused
    in one line: its bytes would be another file's, copied into committed results. (The
    run has ended whole, its keeper saw to that, so nothing swaps a file in meanwhile.)
    """
    kind = "metrics.json" if name == "metrics.json" else f"keep file {name}"
    path = run.out
    for part in Path(name).parts:
        path = path / part
        if path.is_symlink():
            raise UserError(
                run.label,
                None,
                f"{kind}: {path.relative_to(run.out).as_posix()} in its --out is a"
                f" symbolic link (to {os.readlink(path)}), not a file the run wrote;"
                " nothing written",
            )
    if not path.is_file():
        raise UserError(
            run.chapter.rel,
            None,
            f"run {run.name} declares keep: {name}, but the run wrote no such file to"
            " its --out; nothing written",
        )
    return path.read_bytes()


def updated_wallclock(root: Path, runs: list[Run], tier: str) -> str:
    """wallclock.csv's text with one measured row per run for `tier`; every other row
    kept as it is."""
    rows = results.read_wallclock(root)  # validates the file as it is
    date = datetime.now(UTC).strftime("%Y-%m-%d")
    for run in runs:
        # Rounded to 0.01 min, but never 0.00: a measured row needs minutes > 0.
        minutes = max(0.01, round(run.wall_s / 60, 2))
        row = {
            "chapter": run.chapter.slug,
            "run": run.name,
            "tier": tier,
            "status": "measured",
            "minutes": f"{minutes:.2f}",
            "machine": provenance.short_machine(),
            "date": date,
        }
        key = (row["chapter"], row["run"], row["tier"])
        at = next(
            (
                i
                for i, r in enumerate(rows)
                if (r["chapter"], r["run"], r["tier"]) == key
            ),
            None,
        )
        if at is None:
            rows.append(row)
        else:
            rows[at] = row
    text = io.StringIO()
    writer = csv.DictWriter(
        text, fieldnames=results.WALLCLOCK_COLUMNS, lineterminator="\n"
    )
    writer.writeheader()
    writer.writerows(rows)
    return text.getvalue()
