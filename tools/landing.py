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
import sys
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from tools import provenance, results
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
    # fingerprints taken before the run started
    code: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)  # data files the code reads, likewise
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
    metrics = (run.out / "metrics.json").read_bytes()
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
    for kept in run.keep:
        if not (run.out / kept).is_file():
            raise UserError(
                run.chapter.rel,
                None,
                f"run {run.name} declares keep: {kept}, but the run wrote no "
                "such file to its --out; nothing written",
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
    files = {
        "metrics.json": metrics,
        **{kept: (run.out / kept).read_bytes() for kept in run.keep},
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
    )
    # what the checker will read: refused unless it reads as fresh
    files["provenance.json"] = provenance.provenance_file(root, record)
    return files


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
